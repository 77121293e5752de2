"""The Kitchen layout: Non-success/ and Success/ folders of numbered frames, read in frame order and written safely."""

import json

import numpy as np
import pytest
from helpers.demos import square_demo
from helpers.images import image_folders
from PIL import Image

from tasksuccess.core.errors import DataError, DataWarning
from tasksuccess.demos import read_demos
from tasksuccess.demos.demo import Demo
from tasksuccess.demos.formats import find_demos
from tasksuccess.demos.kitchen import natural_key, read_demo, write_demos
from tasksuccess.demos.labels_file import set_first_success


def save_frame(path, value, size=(12, 10), mode="RGB"):
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.new("RGB", size, (value, value, value)).convert(mode).save(path)


def test_natural_key_orders_numbers_by_value():
    names = ["Im10.png", "Im2.png", "Im1.png", "im11.png"]
    assert sorted(names, key=natural_key) == ["Im1.png", "Im2.png", "Im10.png", "im11.png"]


def test_frames_follow_natural_order_across_both_folders(tmp_path):
    demo = tmp_path / "demo1"
    for index in (1, 2, 9, 10):
        save_frame(demo / "Non-success" / f"Im{index}.png", index)
    for index in (11, 100):
        save_frame(demo / "Success" / f"Im{index}.png", index)
    result = read_demo(demo)
    assert list(result.frames[:, 0, 0, 0]) == [1, 2, 9, 10, 11, 100]
    assert list(result.success) == [False] * 4 + [True] * 2
    assert result.success_index == 4


@pytest.mark.parametrize("restart", [False, True])
def test_folders_that_name_frames_differently_are_ordered_by_frame_number(tmp_path, restart):
    demo = tmp_path / "demo1"
    for index in (1, 2, 10):
        save_frame(demo / "Non-success" / f"frame_Im{index:04d}.png", index)
    for index in (11, 12) if not restart else (1, 2):
        save_frame(demo / "Success" / f"done_Im{index:04d}.png", 100 + index)
    with pytest.warns(DataWarning, match="name their frames differently"):
        result = read_demo(demo)
    expected = [1, 2, 10, 111, 112] if not restart else [1, 2, 10, 101, 102]
    assert list(result.frames[:, 0, 0, 0]) == expected  # a name sort would put done_ first
    assert result.success_index == 3


def test_an_interrupted_write_leaves_no_folder_and_hidden_leftovers_are_not_read(tmp_path, square_demos, monkeypatch):
    import tasksuccess.demos.kitchen as folder_module

    written = []

    def write_then_fail(path, frame):
        if len(written) == 30:
            raise KeyboardInterrupt
        written.append(path)
        Image.fromarray(frame).save(path)

    monkeypatch.setattr(folder_module, "write_image", write_then_fail)
    with pytest.raises(KeyboardInterrupt):
        write_demos(square_demos, tmp_path / "out")
    assert list(tmp_path.iterdir()) == []
    monkeypatch.undo()
    write_demos(square_demos[:2], tmp_path / "out")
    write_demos(square_demos[2:3], tmp_path / "out" / ".demo_009.partial-x")  # as a killed writer leaves it
    assert [demo.name for demo in read_demos(tmp_path / "out")] == [demo.name for demo in square_demos[:2]]


def test_numbering_that_restarts_per_folder_puts_non_success_first(tmp_path):
    demo = tmp_path / "demo1"
    for index in range(1, 4):
        save_frame(demo / "Non-success" / f"Im{index}.png", index)
        save_frame(demo / "Success" / f"Im{index}.png", 100 + index)
    result = read_demo(demo)
    assert list(result.frames[:, 0, 0, 0]) == [1, 2, 3, 101, 102, 103]
    assert list(result.success) == [False] * 3 + [True] * 3


@pytest.mark.parametrize("mode", ["RGB", "RGBA", "L", "P", "LA", "I;16", "I", "CMYK", "1"])
def test_every_image_mode_becomes_uint8_rgb(tmp_path, mode):
    path = tmp_path / "demo1" / "Non-success" / "Im1.png"
    path.parent.mkdir(parents=True)
    if mode == "CMYK":
        Image.new("RGB", (7, 5), (200, 200, 200)).convert("CMYK").save(path.with_suffix(".jpg"))
    elif mode in ("I;16", "I"):
        if mode == "I;16":
            Image.fromarray(np.full((5, 7), 30000, np.uint16)).save(path)
        else:
            Image.new("I", (7, 5), 30000).save(path.with_suffix(".tif"))
    else:
        Image.new("RGB", (7, 5), (200, 200, 200)).convert(mode).save(path)
    save_frame(tmp_path / "demo1" / "Success" / "Im2.png", 10, size=(7, 5))
    demo = read_demo(tmp_path / "demo1")
    assert demo.frames.shape == (2, 5, 7, 3)
    assert demo.frames.dtype == np.uint8
    assert demo.frames[0].max() > 0


def test_demo_json_sets_fps_task_and_condition(tmp_path):
    save_frame(tmp_path / "d" / "Non-success" / "Im1.png", 1)
    save_frame(tmp_path / "d" / "Success" / "Im2.png", 2)
    (tmp_path / "d" / "demo.json").write_text(json.dumps({"fps": 15, "task": "pour", "condition": "unseen", "seed": 3}))
    demo = read_demo(tmp_path / "d")
    assert (demo.fps, demo.task, demo.condition) == (15.0, "pour", "unseen")
    assert demo.metadata["seed"] == 3


def test_write_then_read_gives_same_frames_labels_and_metadata(tmp_path, square_demos):
    write_demos(square_demos, tmp_path / "out")
    again = read_demos(tmp_path / "out")
    assert [demo.name for demo in again] == [demo.name for demo in square_demos]
    for original, loaded in zip(square_demos, again):
        np.testing.assert_array_equal(original.frames, loaded.frames)
        np.testing.assert_array_equal(original.success, loaded.success)
        assert (loaded.fps, loaded.task, loaded.condition) == (original.fps, original.task, original.condition)
        assert loaded.metadata["success_index"] == original.success_index


def test_writing_refuses_to_overwrite_a_users_folder(tmp_path, square_demos):
    keep = tmp_path / "out" / square_demos[0].name / "mine.txt"
    keep.parent.mkdir(parents=True)
    keep.write_text("precious")
    for overwrite in (False, True):
        with pytest.raises(DataError, match="did not write"):
            write_demos(square_demos, tmp_path / "out", overwrite=overwrite)
    assert keep.read_text() == "precious"
    assert sorted(path.name for path in tmp_path.iterdir()) == ["out"]  # no staging folder left behind


def test_folder_of_plain_frames_reads_as_unlabelled_demo(tmp_path):
    for index in (10, 2, 1):
        save_frame(tmp_path / "frames" / f"f{index}.jpg", index * 10)
    demo = read_demo(tmp_path / "frames")
    assert demo.success is None
    assert demo.frames.shape[0] == 3


def test_root_of_splits_names_the_folders_to_pass(tmp_path):
    save_frame(tmp_path / "pour" / "Train" / "demo1" / "Success" / "Im1.png", 1)
    save_frame(tmp_path / "pour" / "unseen" / "demo1" / "Success" / "Im1.png", 1)
    with pytest.raises(DataError, match="holds splits") as error:
        read_demos(tmp_path / "pour")
    assert str(tmp_path / "pour" / "Train") in str(error.value)


def test_missing_folder_is_named(tmp_path):
    with pytest.raises(DataError, match="no such folder") as error:
        read_demos(tmp_path / "nowhere")
    assert "nowhere" in str(error.value)


def test_empty_folder_is_refused(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(DataError, match="no demos found"):
        read_demos(tmp_path / "empty")


def test_demo_with_empty_label_folders_is_refused(tmp_path):
    (tmp_path / "root" / "d1" / "Non-success").mkdir(parents=True)
    (tmp_path / "root" / "d1" / "Success").mkdir()
    with pytest.raises(DataError, match="hold no images"):
        read_demos(tmp_path / "root")


def test_corrupt_image_is_named(tmp_path):
    save_frame(tmp_path / "d" / "Non-success" / "Im1.png", 1)
    broken = tmp_path / "d" / "Success" / "Im2.png"
    broken.parent.mkdir()
    broken.write_bytes(b"\x89PNG not really")
    with pytest.raises(DataError, match="not a readable image") as error:
        read_demo(tmp_path / "d")
    assert "Im2.png" in str(error.value)


def test_frames_of_different_sizes_are_refused_with_both_sizes(tmp_path):
    save_frame(tmp_path / "d" / "Non-success" / "Im1.png", 1, size=(12, 10))
    save_frame(tmp_path / "d" / "Success" / "Im2.png", 1, size=(8, 8))
    with pytest.raises(DataError, match="8x8.*12x10"):
        read_demo(tmp_path / "d")


def test_invalid_demo_json_is_named(tmp_path):
    save_frame(tmp_path / "d" / "Success" / "Im1.png", 1)
    (tmp_path / "d" / "demo.json").write_text("{not json")
    with pytest.raises(DataError, match="demo.json: not valid JSON"):
        read_demo(tmp_path / "d")


def test_demo_folders_named_like_labels_are_still_demos(tmp_path):
    for name in ("failure_000", "success_1"):
        save_frame(tmp_path / "root" / name / "Non-success" / "Im1.png", 1)
        save_frame(tmp_path / "root" / name / "Success" / "Im2.png", 2)
    demos = read_demos(tmp_path / "root")
    assert [demo.name for demo in demos] == ["failure_000", "success_1"]
    assert all(list(demo.success) == [False, True] for demo in demos)


def test_the_kitchen_format_refuses_a_demo_with_several_cameras_rather_than_drop_one(tmp_path):
    demo = Demo(np.zeros((2, 8, 8, 3), np.uint8), np.array([0, 1], bool), name="d",
                views={"wrist": np.zeros((2, 8, 8, 3), np.uint8)})
    with pytest.raises(DataError, match="holds one camera"):
        write_demos([demo], tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_each_entry_says_whether_its_demo_is_labelled_before_it_is_decoded(tmp_path):
    """Demo folders are labelled by their Success/ folders, a folder of frames by its labels.csv row, or not at all."""
    write_demos([square_demo(0, frames=4, size=16)], tmp_path / "kitchen")
    image_folders(tmp_path / "takes", count=3, frames=4, size=16)
    set_first_success(tmp_path / "takes", "take_0", 2)
    set_first_success(tmp_path / "takes", "take_2", None)
    for root, expected in ((tmp_path / "kitchen", [True]), (tmp_path / "takes", [True, False, True]),
                           (tmp_path / "takes" / "take_1", [False])):
        entries = find_demos(root)
        assert [entry.labelled for entry in entries] == [entry.load(None).labelled for entry in entries] == expected
