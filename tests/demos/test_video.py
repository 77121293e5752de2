"""The video layout: a folder of videos labelled by labels.csv (by frame or by time) or per-frame CSVs, resampled
frames keeping their labels, and the command line reading videos."""

import csv
import io

import numpy as np
import pytest
from helpers.demos import square_demo
from helpers.files import write_csv
from helpers.images import smooth_frames
from helpers.videos import write_variable_rate_video, write_video_folder

from tasksuccess.cli import main
from tasksuccess.core.errors import ConfigError, DataError
from tasksuccess.demos import detect_format, read_demo, read_demos, write_demos
from tasksuccess.demos.demo import Demo
from tasksuccess.demos.formats import find_demos
from tasksuccess.demos.video_files import read_video, write_video


def test_first_success_in_seconds_or_frames_labels_every_later_frame(tmp_path):
    seconds = write_video_folder(tmp_path / "seconds")
    write_csv(seconds / "labels.csv", [["demo", "first_success_s"], ["demo_0", "1.5"], ["demo_1", ""]])
    demos = read_demos(seconds)
    assert detect_format(seconds) == "video" and [demo.name for demo in demos] == ["demo_0", "demo_1"]
    assert demos[0].success_index == 15 and demos[0].success.sum() == 5 and demos[0].fps == 10
    assert demos[1].labelled and not demos[1].success.any()  # an empty cell: never succeeds
    frames = write_video_folder(tmp_path / "frames")
    write_csv(frames / "labels.csv", [["demo", "first_success_frame"], ["demo_0", "7"], ["demo_1", "23"]])
    assert [demo.success_index for demo in read_demos(frames)] == [7, 23]
    resampled = read_demos(seconds, fps=5)
    assert len(resampled[0]) == 10 and resampled[0].success_index == 8  # 1.5 s at 5 fps: the tick at 1.6 s


def test_per_frame_labels_and_no_labels(tmp_path):
    root = write_video_folder(tmp_path / "videos", lengths=(6,))
    assert not read_demos(root)[0].labelled  # unlabelled: target data, or frames to predict
    write_csv(root / "demo_0.csv", [["frame", "success"], *[[t, int(t in (2, 4, 5))] for t in range(6)]])
    assert read_demo(root / "demo_0.mp4").success.tolist() == [False, False, True, False, True, True]


def test_bad_video_inputs_name_the_file(tmp_path):
    root = write_video_folder(tmp_path / "videos")
    write_csv(root / "labels.csv", [["demo", "first_success_s"], ["demo_0", "1"], ["demo_1", "1"], ["demo_9", "1"]])
    with pytest.raises(DataError, match=r"labels.csv: names demo 'demo_9', which has no video"):
        read_demos(root)
    truncated = tmp_path / "cut.mp4"
    whole = (root / "demo_0.mp4").read_bytes()
    truncated.write_bytes(whole[: len(whole) // 2])
    with pytest.raises(DataError, match="cut.mp4"):
        read_video(truncated)
    with pytest.raises(DataError, match="no such video file"):
        read_video(tmp_path / "missing.mp4")
    (tmp_path / "fake.mp4").write_bytes(b"\x00" * 100)
    with pytest.raises(DataError, match="fake.mp4: not a readable video"):
        read_demos(tmp_path / "fake.mp4")
    with pytest.raises(ConfigError, match="the kitchen format takes no option fps"):
        read_demos(root, format="kitchen", fps=5)


def test_the_kitchen_layout_is_still_detected_and_written(tmp_path):
    demo = Demo(smooth_frames(4), np.array([0, 0, 1, 1], bool), name="d")
    write_demos([demo], tmp_path / "kitchen")
    assert detect_format(tmp_path / "kitchen") == "kitchen"
    np.testing.assert_array_equal(read_demos(tmp_path / "kitchen")[0].frames, demo.frames)
    with pytest.raises(ConfigError, match="the video format has no writer"):
        write_demos([demo], tmp_path / "out", format="video")


def test_predict_and_show_read_a_video(tmp_path, capsys, square_demos):
    from tasksuccess.training import fit

    classifier = fit("fcn", square_demos, image_size=64, epochs=1, validation="holdout", progress=False, width=8)
    classifier.save(tmp_path / "model")
    root = write_video_folder(tmp_path / "videos", lengths=(12,))
    assert main(["predict", str(tmp_path / "model"), str(root / "demo_0.mp4")]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert len(rows) == 12 and all(0 <= float(row["p_success"]) <= 1 for row in rows)
    assert main(["demos", "show", str(root)]) == 0
    assert "(video format)" in capsys.readouterr().out


# ---- labels by frame and by time, when frames are resampled (issue 23) ---------------------------


def write_clip_folder(root, clips, labels=None):
    """A video folder of `clips` (name -> (frame count, fps, codec, suffix)) and, when given, labels.csv rows."""
    root.mkdir()
    for name, (count, fps, codec, suffix) in clips.items():
        write_video(root / f"{name}{suffix}", smooth_frames(count, size=32), fps=fps, codec=codec)
    if labels is not None:
        write_csv(root / "labels.csv", labels)
    return root


NTSC_AND_WEBM = {"ntsc": (90, 29.97, "libx264", ".mp4"), "webm": (30, 15, "libvpx-vp9", ".webm")}


def test_a_first_success_frame_names_a_source_frame_when_frames_are_resampled(tmp_path):
    root = write_clip_folder(tmp_path / "videos", NTSC_AND_WEBM,
                             [["demo", "first_success_frame"], ["ntsc", "50"], ["webm", "20"]])
    assert [demo.success_index for demo in read_demos(root)] == [50, 20]
    ntsc, webm = read_demos(root, fps=10)
    # 29.97 fps frame 50 is at 1.668 s: the tick at 1.7 s shows it; the 15 fps frame 20 (1.333 s) is shown at 1.4 s
    assert (len(ntsc), ntsc.success_index) == (30, 17) and (len(webm), webm.success_index) == (20, 14)
    assert ntsc.success[17:].all() and webm.success[14:].all()


def test_per_frame_labels_are_the_source_frames_and_follow_them_through_resampling(tmp_path):
    root = write_clip_folder(tmp_path / "videos", {"ntsc": NTSC_AND_WEBM["ntsc"]})
    success = [t in range(20, 40) or t >= 70 for t in range(90)]  # on, off, on again: not one boundary
    write_csv(root / "ntsc.csv", [["frame", "success"], *[[t, int(value)] for t, value in enumerate(success)]])
    assert read_demo(root).success.tolist() == success
    resampled = read_demo(root, fps=10)
    shown = np.searchsorted(np.arange(90) / 29.97, resampled.frame_times + 1e-4, side="right") - 1
    assert len(resampled) == 30 and resampled.success.tolist() == [success[index] for index in shown]
    assert resampled.success_index == 7  # the tick at 0.7 s shows source frame 20
    write_csv(root / "ntsc.csv", [["frame", "success"], *[[t, 0] for t in range(30)]])  # one row per resampled frame
    with pytest.raises(DataError, match=r"ntsc.csv: 30 label rows for the video's 90 frames"):
        read_demo(root, fps=10)


def test_a_time_lands_on_the_frame_whose_display_interval_holds_it(tmp_path):
    # WebM keeps milliseconds: frame 20 of a 15 fps clip is stored at 1.333 s, not 1.3333 s
    root = write_clip_folder(tmp_path / "videos", {"webm": NTSC_AND_WEBM["webm"]})
    assert read_video(root / "webm.webm").times[20] == pytest.approx(1.333, abs=1e-9)
    for seconds, frame in [("1.3333", 20), ("1.31", 20), ("1.36", 20), ("1.29", 19), ("0", 0), ("1.96", 29)]:
        write_csv(root / "labels.csv", [["demo", "first_success_s"], ["webm", seconds]])
        assert read_demo(root / "webm.webm").success_index == frame, seconds
    write_csv(root / "labels.csv", [["demo", "first_success_s"], ["webm", "1.3333"]])
    assert read_demo(root, fps=5).success_index == 7  # source frame 20 (1.333 s) is first shown at the 1.4 s tick


def test_an_empty_cell_never_succeeds_and_each_row_may_use_either_column(tmp_path):
    root = write_video_folder(tmp_path / "videos", lengths=(20, 24, 20))
    write_csv(root / "labels.csv", [["demo", "first_success_s", "first_success_frame"], ["demo_0", "1.5", ""],
                                    ["demo_1", "", "7"], ["demo_2", "", ""]])
    first, second, third = read_demos(root)
    assert (first.success_index, second.success_index) == (15, 7)
    assert third.labelled and not third.success.any()


def test_demos_carry_their_frame_times_before_and_after_resampling(tmp_path):
    root = write_clip_folder(tmp_path / "videos", {"webm": NTSC_AND_WEBM["webm"]})
    demo = read_demo(root)
    np.testing.assert_allclose(demo.times, np.round(np.arange(30) / 15, 3), atol=1e-9)  # the file's own timestamps
    np.testing.assert_allclose(read_demo(root, fps=10).times, np.arange(20) / 10, atol=1e-9)  # the ticks kept


# ---- what a phone does: variable frame rates ------------------------------------------------------


def test_a_variable_frame_rate_is_measured_and_stated(tmp_path):
    times = [0, 0.1, 0.2, 0.3, 0.35, 0.4, 0.45, 0.5, 0.7, 0.9, 1.0, 1.1]
    demo = read_demo(write_variable_rate_video(tmp_path / "phone.mp4", times))
    np.testing.assert_allclose(demo.times, times, atol=1e-9)
    assert demo.metadata["variable_frame_rate"] is True and demo.metadata["frame_interval_s"] == [0.05, 0.2]
    steady = read_demo(write_clip_folder(tmp_path / "steady", {"webm": NTSC_AND_WEBM["webm"]}))
    assert steady.metadata["variable_frame_rate"] is False  # 66 and 67 ms: the millisecond clock's rounding


@pytest.mark.parametrize("fps", [float("nan"), float("inf"), 0, -1, True])
def test_a_frame_rate_that_is_not_a_positive_finite_number_is_refused(tmp_path, fps):
    root = write_video_folder(tmp_path / "videos", lengths=(6,))
    with pytest.raises(ConfigError, match="fps must be a positive finite number"):
        read_demos(root, fps=fps)
    with pytest.raises(ConfigError, match="fps must be a positive finite number"):
        read_video(root / "demo_0.mp4", fps=fps)


def test_demos_show_states_a_variable_frame_rate_and_predict_writes_the_source_times(tmp_path, capsys):
    from tasksuccess.training import fit

    times = [0, 0.1, 0.2, 0.3, 0.35, 0.4, 0.45, 0.5, 0.7, 0.9, 1.0, 1.1]
    clip = write_variable_rate_video(tmp_path / "phone.mp4", times)
    assert main(["demos", "show", str(clip)]) == 0
    assert "10 (variable 5-20)" in capsys.readouterr().out
    fit("fcn", [square_demo(index, frames=12) for index in range(3)], epochs=1, folds=2, image_size=64,
        progress=False).save(tmp_path / "model")
    assert main(["predict", str(tmp_path / "model"), str(clip)]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    np.testing.assert_allclose([float(row["time_s"]) for row in rows], times, atol=1e-6)


def test_each_entry_says_whether_its_video_is_labelled_before_it_is_decoded(tmp_path):
    """By its row of labels.csv, by a <demo>.csv beside it, or not at all; a single video file as in its folder."""
    root = write_video_folder(tmp_path / "videos", lengths=(4, 4, 4))
    write_csv(root / "labels.csv", [["demo", "first_success_frame"], ["demo_0", "2"]])
    write_csv(root / "demo_1.csv", [["frame", "success"], *[[t, int(t > 1)] for t in range(4)]])
    for path, expected in ((root, [True, True, False]), (root / "demo_0.mp4", [True]), (root / "demo_2.mp4", [False])):
        entries = find_demos(path)
        assert [entry.labelled for entry in entries] == [entry.load(None).labelled for entry in entries] == expected
