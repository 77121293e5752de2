"""labels.csv's end of success (success_ends_frame / success_ends_s): a rollout that succeeds, then undoes the task."""

from __future__ import annotations

import pytest
from helpers.files import write_csv
from helpers.images import image_folders
from helpers.videos import clip_folder, write_variable_rate_video

from tasksuccess.core.errors import DataError
from tasksuccess.demos import read_demo, read_demos
from tasksuccess.demos.labels_file import UNLABELLED, set_first_success


def test_an_end_in_frames_stops_the_success_and_a_file_without_one_reads_as_before(tmp_path):
    root = image_folders(tmp_path / "takes", frames=10, size=16)
    write_csv(root / "labels.csv", [["demo", "first_success_frame", "success_ends_frame"], ["take_0", "3", "7"],
                                    ["take_1", "4", ""]])
    first, second = read_demos(root)
    assert first.success.tolist() == [False] * 3 + [True] * 4 + [False] * 3
    assert second.success.tolist() == [False] * 4 + [True] * 6  # an empty end: success lasts to the end
    write_csv(root / "labels.csv", [["demo", "first_success_frame"], ["take_0", "3"], ["take_1", ""]])
    first, second = read_demos(root)
    assert first.success.tolist() == [False] * 3 + [True] * 7 and second.labelled and not second.success.any()
    write_csv(root / "labels.csv", [["demo", "first_success_frame", "success_ends_frame"], ["take_0", "3", "10"]])
    assert read_demos(root)[0].success.tolist() == [False] * 3 + [True] * 7  # the end at the frame count: the end
    write_csv(root / "labels.csv", [["demo", "first_success_frame", "success_ends_frame"], ["take_0", "3.0", "7.0"]])
    assert read_demos(root)[0].success.tolist() == [False] * 3 + [True] * 4 + [False] * 3  # "3.0" reads as 3


def test_an_end_in_frames_or_seconds_names_the_videos_own_frames(tmp_path):
    root = clip_folder(tmp_path / "videos", 20, 10)
    write_csv(root / "labels.csv", [["demo", "first_success_s", "success_ends_s"], ["clip", "0.5", "1.2"]])
    assert read_demo(root).success.tolist() == [False] * 5 + [True] * 7 + [False] * 8
    write_csv(root / "labels.csv", [["demo", "first_success_frame", "success_ends_frame"], ["clip", "5", "12"]])
    assert read_demo(root).success.tolist() == [False] * 5 + [True] * 7 + [False] * 8
    assert read_demo(root, fps=5).success.tolist() == [False] * 3 + [True] * 3 + [False] * 4  # ticks at 0.6-1.0 s
    write_csv(root / "labels.csv", [["demo", "first_success_s", "success_ends_s"], ["clip", "0.5", "2.0"]])
    assert read_demo(root).success.tolist() == [False] * 5 + [True] * 15  # 2.0 s: right after the last frame


def test_an_end_in_seconds_follows_the_timestamps_of_a_variable_rate_video(tmp_path):
    times = [0, 0.1, 0.2, 0.3, 0.35, 0.4, 0.45, 0.5, 0.7, 0.9, 1.0, 1.1]
    root = tmp_path / "phone"
    root.mkdir()
    write_variable_rate_video(root / "clip.mp4", times)
    write_csv(root / "labels.csv", [["demo", "first_success_s", "success_ends_s"], ["clip", "0.62", "1.02"]])
    assert read_demo(root).success.tolist() == [False] * 8 + [True] * 2 + [False] * 2  # the frames at 0.7 and 0.9 s


@pytest.mark.parametrize("rows, says", [
    ([["first_success_frame", "success_ends_frame"], ["", "5"]],
     r"line 2, demo 'take_0': success_ends_frame 5 ends a success that never starts"),
    ([["first_success_frame", "success_ends_frame"], ["4", "4"]],
     r"line 2, demo 'take_0': success_ends_frame 4 is at or before the start \(first_success_frame 4\)"),
    ([["first_success_frame", "success_ends_frame"], ["4", "2"]],
     r"line 2, demo 'take_0': success_ends_frame 2 is at or before the start"),
    ([["first_success_frame", "success_ends_frame"], ["4", "11"]],
     r"line 2, demo 'take_0': success_ends_frame 11 is past the demo's end \(it has 10 frames: 10 at most\)"),
    ([["first_success_frame", "success_ends_frame"], ["4", "6.5"]],
     r"line 2, demo 'take_0': success_ends_frame must be a whole frame number or empty, got '6.5'"),
    ([["first_success_frame", "success_ends_frame"], ["4", "inf"]], r"line 2, demo 'take_0': success_ends_frame must"),
    ([["first_success_frame", "success_ends_frame"], ["4", "soon"]], r"line 2, demo 'take_0': success_ends_frame must"),
    ([["first_success_frame", "success_ends_frame", "success_ends_s"], ["4", "6", "0.6"]],
     r"line 2, demo 'take_0' has both success_ends_s '0.6' and success_ends_frame '6'; fill in one of them"),
    ([["first_success_frame", "success_ends_s"], ["4", "0.6"]],
     r"line 2, demo 'take_0': gives its start as first_success_frame and its end as success_ends_s; "
     r"give both in frames or both in seconds"),
])
def test_an_end_that_cannot_be_read_is_refused_with_the_file_line_and_demo(tmp_path, rows, says):
    root = image_folders(tmp_path / "takes", frames=10, size=16)
    write_csv(root / "labels.csv", [["demo", *rows[0]], ["take_0", *rows[1]]])
    with pytest.raises(DataError, match=rf"labels.csv: {says}"):
        read_demos(root)


@pytest.mark.parametrize("row, says", [
    (["0.5", "nan"], r"line 2, demo 'clip': success_ends_s must be a number of seconds or empty, got 'nan'"),
    (["0.5", "-1"], r"line 2, demo 'clip': success_ends_s must be a number of seconds or empty, got '-1'"),
    (["0.5", "0.52"], r"line 2, demo 'clip': success_ends_s 0.52 is at or before the start \(first_success_s 0.5\)"),
    (["0.5", "2.2"], r"line 2, demo 'clip': success_ends_s 2.2 is past the video's end \(its last frame, at 1.900 s, "
                      r"is shown until 2.000 s\)"),
])
def test_an_end_in_seconds_that_is_not_a_time_after_the_start_in_the_video_is_refused(tmp_path, row, says):
    root = clip_folder(tmp_path / "videos", 20, 10)
    write_csv(root / "labels.csv", [["demo", "first_success_s", "success_ends_s"], ["clip", *row]])
    with pytest.raises(DataError, match=rf"labels.csv: {says}"):
        read_demo(root)


def test_a_success_between_the_frames_kept_by_resampling_is_refused(tmp_path):
    root = clip_folder(tmp_path / "videos", 20, 10)
    write_csv(root / "labels.csv", [["demo", "first_success_frame", "success_ends_frame"], ["clip", "6", "7"]])
    assert read_demo(root).success.sum() == 1
    with pytest.raises(DataError, match=r"demo 'clip': success from frame 6 until frame 7 \(0.600 to 0.700 s\) "
                                        r"holds no frame kept at 2 fps; read it at a higher fps"):
        read_demo(root, fps=2)


def test_writing_an_end_keeps_the_other_rows_and_columns_and_the_column_goes_with_the_last_end(tmp_path):
    (tmp_path / "labels.csv").write_text("notes,demo,first_success_s,success_ends_s\nfirst,a,1.5,2\nsecond,b,2,3\n")
    set_first_success(tmp_path, "a", 3, success_ends=8)
    assert (tmp_path / "labels.csv").read_text() == ("notes,demo,first_success_s,success_ends_s,first_success_frame,"
                                                    "success_ends_frame\nfirst,a,,,3,8\nsecond,b,2,3,,\n")
    set_first_success(tmp_path, "a", 3)  # the end cleared: the column it needed goes, the user's columns stay
    assert (tmp_path / "labels.csv").read_text() == ("notes,demo,first_success_s,success_ends_s,first_success_frame\n"
                                                    "first,a,,,3\nsecond,b,2,3,\n")
    (tmp_path / "labels.csv").unlink()
    set_first_success(tmp_path, "a", 2, success_ends=5)
    set_first_success(tmp_path, "b", 4)
    set_first_success(tmp_path, "c", None)
    assert (tmp_path / "labels.csv").read_text() == "demo,first_success_frame,success_ends_frame\na,2,5\nb,4,\nc,,\n"
    set_first_success(tmp_path, "a", UNLABELLED)
    assert (tmp_path / "labels.csv").read_text() == "demo,first_success_frame\nb,4\nc,\n"
    with pytest.raises(ValueError, match="an end needs a start frame"):
        set_first_success(tmp_path, "c", None, success_ends=5)


def test_an_end_written_is_read_back(tmp_path):
    root = image_folders(tmp_path / "takes", frames=10, size=16)
    set_first_success(root, "take_0", 2, success_ends=6)
    set_first_success(root, "take_1", 5)
    first, second = read_demos(root)
    assert first.success.tolist() == [False] * 2 + [True] * 4 + [False] * 4
    assert second.success.tolist() == [False] * 5 + [True] * 5
