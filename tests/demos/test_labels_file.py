"""labels.csv: written one demo at a time, read by the video layout and by a folder of image folders."""

from __future__ import annotations

import pytest
from helpers.demos import square_demo
from helpers.images import image_folders
from helpers.videos import square_videos

from tasksuccess.core.errors import DataError
from tasksuccess.demos import read_demos, write_demos
from tasksuccess.demos.labels_file import UNLABELLED, set_first_success


def test_set_first_success_adds_changes_and_removes_one_row(tmp_path):
    set_first_success(tmp_path, "b", 4)
    set_first_success(tmp_path, "a", None)
    set_first_success(tmp_path, "b", 6)
    assert (tmp_path / "labels.csv").read_text() == "demo,first_success_frame\nb,6\na,\n"
    set_first_success(tmp_path, "b", UNLABELLED)
    set_first_success(tmp_path, "c", UNLABELLED)  # no row to remove: nothing happens
    assert (tmp_path / "labels.csv").read_text() == "demo,first_success_frame\na,\n"


def test_set_first_success_replaces_a_time_with_a_frame_and_keeps_the_rest(tmp_path):
    (tmp_path / "labels.csv").write_text("\ufeffnotes,demo,first_success_s\nfirst,a,1.5\nsecond,b,2\n")
    set_first_success(tmp_path, "a", 3)
    assert (tmp_path / "labels.csv").read_text() == ("notes,demo,first_success_s,first_success_frame\n"
                                                    "first,a,,3\nsecond,b,2,\n")
    (tmp_path / "labels.csv").write_text("name,first_success_frame\na,1\n")
    with pytest.raises(DataError, match="has no 'demo' column"):
        set_first_success(tmp_path, "a", 3)


def test_a_video_folder_labelled_part_way_reads_the_rest_as_unlabelled(tmp_path):
    square_videos(tmp_path, count=2, frames=10, size=32)
    set_first_success(tmp_path, "demo_1", 4)
    first, second = read_demos(tmp_path)
    assert not first.labelled and second.success_index == 4


def test_a_folder_of_image_folders_is_one_demo_each_labelled_by_labels_csv(tmp_path):
    image_folders(tmp_path, count=3, frames=11, size=16)
    set_first_success(tmp_path, "take_0", 10)  # frame numbers follow the names' natural order: 10.png after 9.png
    set_first_success(tmp_path, "take_2", None)
    demos = read_demos(tmp_path)
    assert [demo.name for demo in demos] == ["take_0", "take_1", "take_2"]
    assert demos[0].success.tolist() == [False] * 10 + [True]
    assert not demos[1].labelled and demos[2].labelled and not demos[2].success.any()

    set_first_success(tmp_path, "take_1", 11)
    with pytest.raises(DataError, match=r"take_1'.*11 is past the demo's last frame \(it has 11 frames"):
        read_demos(tmp_path)
    set_first_success(tmp_path, "take_1", UNLABELLED)
    set_first_success(tmp_path, "gone", 1)
    with pytest.raises(DataError, match="names demo 'gone', which has no folder"):
        read_demos(tmp_path)


def test_labels_csv_cannot_relabel_a_kitchen_demo(tmp_path):
    write_demos([square_demo(0, frames=8, size=16)], tmp_path)
    set_first_success(tmp_path, "demo_000", 2)
    with pytest.raises(DataError, match="labelled by its Non-success/ and Success/ folders; keep one of the two"):
        read_demos(tmp_path)
