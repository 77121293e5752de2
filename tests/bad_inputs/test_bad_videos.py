"""Bad input in the plain video layout and MIME: labels out of range or ambiguous, odd videos, frame rates.

Labels given by frame or by time that fall outside the video, or that could mean
two things (two rows for a demo, both columns filled in, a decimal comma), are
refused with one line naming labels.csv, the demo and the value, instead of being
read as "never succeeds" or as a guess.
"""

from __future__ import annotations

from pathlib import Path

from catalogue import Catalogue, show
from catalogue import shared  # noqa: F401 (the fixture)
from helpers.files import write_csv
from helpers.images import smooth_frames
from helpers.videos import clip_folder, write_mime_demo, write_turned_video

catalogue = Catalogue()
case = catalogue.case


def labelled(tmp: Path, *rows: list, header=("demo", "first_success_frame")):
    root = clip_folder(tmp / "videos", 90, 30, [list(header), *rows])
    return show(root)[0], root / "labels.csv"


# ---- labels.csv ----------------------------------------------------------------------------------


@case("demo 'clip': first_success_frame 100 is past the video's last frame (it has 90 frames")
def first_success_frame_past_the_end(tmp, shared, monkeypatch):
    return labelled(tmp, ["clip", "100"])


@case("demo 'clip': first_success_s 7.5 is after the video's last frame")
def first_success_s_past_the_end(tmp, shared, monkeypatch):
    return labelled(tmp, ["clip", "7.5"], header=("demo", "first_success_s"))


@case("demo 'clip': first_success_frame must be a whole frame number, got '50.9'")
def first_success_frame_not_whole(tmp, shared, monkeypatch):
    return labelled(tmp, ["clip", "50.9"])


@case("demo 'clip': first_success_frame must be a frame number or empty, got 'soon'")
def first_success_frame_text(tmp, shared, monkeypatch):
    return labelled(tmp, ["clip", "soon"])


@case("demo 'clip': first_success_s must be 0 or more, got 'nan'")
def first_success_s_nan(tmp, shared, monkeypatch):
    return labelled(tmp, ["clip", "nan"], header=("demo", "first_success_s"))


@case("names demo 'clip' twice (lines 2 and 3)")
def two_rows_for_one_demo(tmp, shared, monkeypatch):
    return labelled(tmp, ["clip", "10"], ["clip", "40"])


@case("demo 'clip' has both first_success_s '1.0' and first_success_frame '30'")
def both_columns_filled(tmp, shared, monkeypatch):
    return labelled(tmp, ["clip", "1.0", "30"], header=("demo", "first_success_s", "first_success_frame"))


@case("demo 'clip': first_success_frame 89: success starts at frame 89 (2.967 s), after the last frame kept at 1 fps")
def first_success_dropped_by_resampling(tmp, shared, monkeypatch):
    argv, path = labelled(tmp, ["clip", "89"])
    return [*argv, "--fps", "1"], path


@case("line 2 has 3 cells for 2 columns")
def decimal_comma(tmp, shared, monkeypatch):
    root = clip_folder(tmp / "videos", 90, 30)
    (root / "labels.csv").write_text("demo,first_success_s\nclip,1,5\n")
    return show(root)[0], root / "labels.csv"


@case("line 2 names no demo")
def row_without_a_demo(tmp, shared, monkeypatch):
    return labelled(tmp, ["", "10"])


@case("is empty; it needs a header row")
def empty_labels_file(tmp, shared, monkeypatch):
    root = clip_folder(tmp / "videos", 90, 30)
    (root / "labels.csv").write_text("")
    return show(root)[0], root / "labels.csv"


@case("needs a 'demo' column and 'first_success_s' or 'first_success_frame'")
def labels_without_a_success_column(tmp, shared, monkeypatch):
    return labelled(tmp, ["clip", "10"], header=("demo", "success"))


ENDS_IN_FRAMES = ("demo", "first_success_frame", "success_ends_frame")


@case("line 2, demo 'clip': success_ends_frame 40 ends a success that never starts")
def success_end_without_a_start(tmp, shared, monkeypatch):
    return labelled(tmp, ["clip", "", "40"], header=ENDS_IN_FRAMES)


@case("line 2, demo 'clip': success_ends_frame 30 is at or before the start (first_success_frame 30)")
def success_end_at_the_start(tmp, shared, monkeypatch):
    return labelled(tmp, ["clip", "30", "30"], header=ENDS_IN_FRAMES)


@case("line 2, demo 'clip': success_ends_frame 91 is past the demo's end (it has 90 frames: 90 at most)")
def success_end_past_the_end(tmp, shared, monkeypatch):
    return labelled(tmp, ["clip", "30", "91"], header=ENDS_IN_FRAMES)


@case("line 2, demo 'clip': success_ends_s must be a number of seconds or empty, got 'inf'")
def success_end_not_finite(tmp, shared, monkeypatch):
    return labelled(tmp, ["clip", "1.0", "inf"], header=("demo", "first_success_s", "success_ends_s"))


@case("line 2, demo 'clip': gives its start as first_success_s and its end as success_ends_frame")
def success_end_in_another_unit(tmp, shared, monkeypatch):
    return labelled(tmp, ["clip", "1.0", "60"], header=("demo", "first_success_s", "success_ends_frame"))


# ---- <demo>.csv, one label per frame ------------------------------------------------------------


def per_frame(tmp: Path, rows: list, *extra: str):
    root = clip_folder(tmp / "videos", 90, 30)
    write_csv(root / "clip.csv", [["frame", "success"], *rows])
    return [*show(root)[0], *extra], root / "clip.csv"


@case("30 label rows for the video's 90 frames")
def per_frame_rows_of_the_resampled_video(tmp, shared, monkeypatch):
    return per_frame(tmp, [[index, int(index > 20)] for index in range(30)], "--fps", "10")


@case("line 4: frame 95 is not in the video (it has 90 frames)")
def per_frame_frame_past_the_end(tmp, shared, monkeypatch):
    return per_frame(tmp, [[index if index != 2 else 95, 0] for index in range(90)])


@case("labels frame 1 twice (lines 3 and 4)")
def per_frame_frame_twice(tmp, shared, monkeypatch):
    return per_frame(tmp, [[0, 0], [1, 0], [1, 0], *[[index, 0] for index in range(3, 90)]])


@case("line 2: success must be one of 1, true, yes, 0, false, no, got 'maybe'")
def per_frame_success_not_a_boolean(tmp, shared, monkeypatch):
    return per_frame(tmp, [[0, "maybe"], *[[index, 0] for index in range(1, 90)]])


@case("line 3: frame must be a whole number from 0, got '1.5'")
def per_frame_frame_not_whole(tmp, shared, monkeypatch):
    return per_frame(tmp, [[0, 0], ["1.5", 0], *[[index, 0] for index in range(2, 90)]])


# ---- the videos themselves and the frame rate -----------------------------------------------------


@case("the video's display matrix turns it by 45 degrees; only quarter turns are supported")
def tilted_display_matrix(tmp, shared, monkeypatch):
    root = tmp / "videos"
    root.mkdir()
    write_turned_video(root / "tilted.mp4", smooth_frames(1, size=32)[0], 45, frames=3)
    return show(root)[0], root / "tilted.mp4"


@case("fps must be a positive finite number, got nan")
def video_fps_nan(tmp, shared, monkeypatch):
    return [*show(clip_folder(tmp / "videos", 90, 30))[0], "--fps", "nan"], "nan"


@case("fps must be a positive finite number, got inf")
def video_fps_inf(tmp, shared, monkeypatch):
    return [*show(clip_folder(tmp / "videos", 90, 30))[0], "--fps", "inf"], "inf"


@case("fps must be a positive finite number, got nan")
def predict_a_video_at_fps_nan(tmp, shared, monkeypatch):
    root = clip_folder(tmp / "videos", 12, 30)
    return ["predict", str(shared.model), str(root / "clip.mp4"), "--fps", "nan"], "nan"


@case("fps must be a positive finite number, got inf")
def mime_fps_inf(tmp, shared, monkeypatch):
    return [*show(write_mime_demo(tmp / "4" / "4329Aug02"))[0], "--fps", "inf"], "inf"


@case("fps must be a positive finite number, got nan")
def mime_fps_nan(tmp, shared, monkeypatch):
    return [*show(write_mime_demo(tmp / "4" / "4329Aug02"))[0], "--fps", "nan", "--success-rule", "frame:5"], "nan"


# ---- MIME success rules past the video's end ---------------------------------------------------


@case("success rule 'frame:1000' is past the video's last frame (it has 20 frames")
def mime_frame_rule_past_the_end(tmp, shared, monkeypatch):
    folder = write_mime_demo(tmp / "4" / "4329Aug02")
    return [*show(folder)[0], "--success-rule", "frame:1000"], folder


@case("success rule 'time:5' puts the first success at 5 s, after the video's last frame")
def mime_time_rule_past_the_end(tmp, shared, monkeypatch):
    folder = write_mime_demo(tmp / "4" / "4329Aug02")
    return [*show(folder)[0], "--success-rule", "time:5"], folder


@case("success rule 'frame:2.5': the frame must be a whole number")
def mime_frame_rule_not_whole(tmp, shared, monkeypatch):
    folder = write_mime_demo(tmp / "4" / "4329Aug02")
    return [*show(folder)[0], "--success-rule", "frame:2.5"], "frame:2.5"


test_bad_input = catalogue.test()
