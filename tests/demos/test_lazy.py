"""Lazy reading: demos are listed without decoding, decoded one at a time, and resized as they decode."""

import numpy as np
import pytest

from tasksuccess.demos import read_demo, read_demos, write_demos
from tasksuccess.demos.demo import Demo
from tasksuccess.demos.formats import find_demos
from tasksuccess.demos.lazy import RESIZE_CHUNK, DemoEntry, LazyDemos
from tasksuccess.demos.video_files import write_video
from tasksuccess.core.errors import ConfigError, DataError
from tasksuccess.core.preprocessing import Preprocessing


def striped_demo(index: int, frames: int, height: int = 72, width: int = 96) -> Demo:
    rng = np.random.default_rng(index)
    images = rng.integers(0, 255, (frames, height, width, 3), dtype=np.uint8)
    return Demo(images, np.arange(frames) >= frames // 2, fps=10, name=f"demo_{index}")


def test_a_folder_is_listed_without_decoding_and_each_demo_decodes_when_indexed(tmp_path):
    demos = [striped_demo(index, 6) for index in range(3)]
    write_demos(demos, tmp_path / "demos")
    broken = sorted((tmp_path / "demos" / "demo_2" / "Success").iterdir())[0]
    broken.write_bytes(b"not a png")  # only decoding demo_2 can notice
    lazy = read_demos(tmp_path / "demos", lazy=True)
    assert isinstance(lazy, LazyDemos) and len(lazy) == 3
    assert lazy.names == ["demo_0", "demo_1", "demo_2"] and lazy.frame_count() == 18
    np.testing.assert_array_equal(lazy[1].frames, demos[1].frames)
    assert isinstance(lazy[:2], LazyDemos) and [demo.name for demo in lazy[:2]] == ["demo_0", "demo_1"]
    with pytest.raises(DataError, match=broken.name):
        lazy[2]


@pytest.mark.parametrize("size", [0, -3, 2.5, True])
def test_an_image_size_that_is_not_a_positive_whole_number_is_refused(tmp_path, size):
    write_demos([striped_demo(0, 4)], tmp_path / "demos")
    with pytest.raises(ConfigError, match=f"image_size must be a whole number of pixels from 1.*got {size!r}"):
        read_demos(tmp_path / "demos", lazy=True, image_size=size)
    with pytest.raises(ConfigError, match="image_size must be"):
        read_demo(tmp_path / "demos" / "demo_0", image_size=size)


def test_frames_resized_while_decoding_equal_the_models_own_resize(tmp_path):
    """Across a resize-chunk boundary, for image folders and videos alike."""
    demo = striped_demo(0, RESIZE_CHUNK + 6)
    write_demos([demo], tmp_path / "folder")
    small = read_demo(tmp_path / "folder" / "demo_0", image_size=64)
    expected = Preprocessing(64).resize(demo.frames).permute(0, 2, 3, 1).numpy()
    assert small.frames.shape == (len(demo), 64, 64, 3)
    np.testing.assert_array_equal(small.frames, expected)
    np.testing.assert_array_equal(small.success, demo.success)

    (tmp_path / "videos").mkdir()
    write_video(tmp_path / "videos" / "clip.mp4", demo.frames, fps=10)
    full = read_demo(tmp_path / "videos" / "clip.mp4")
    resized = read_demo(tmp_path / "videos" / "clip.mp4", image_size=64)
    np.testing.assert_array_equal(resized.frames, Preprocessing(64).resize(full.frames).permute(0, 2, 3, 1).numpy())


def test_every_format_states_its_frame_counts_before_decoding(tmp_path):
    demos = [striped_demo(index, 5 + index, 64, 64) for index in range(2)]
    write_demos(demos, tmp_path / "kitchen")
    write_demos(demos, tmp_path / "lerobot", format="lerobot")
    for video, demo in zip(("a.mp4", "b.mp4"), demos):
        (tmp_path / "videos").mkdir(exist_ok=True)
        write_video(tmp_path / "videos" / video, demo.frames, fps=10)
    for path in ("kitchen", "lerobot", "videos"):
        entries = find_demos(tmp_path / path)
        assert [entry.frames for entry in entries] == [len(entry.load(None)) for entry in entries] == [5, 6], path


def test_is_labelled_decodes_only_the_demos_whose_entry_does_not_say():
    def never(image_size):
        raise AssertionError("decoded a demo whose entry says whether it is labelled")

    demo = striped_demo(0, 4)
    lazy = LazyDemos([DemoEntry("a", "a", never, labelled=True), DemoEntry("b", "b", never, labelled=False),
                      DemoEntry("c", "c", lambda size: demo), DemoEntry("d", "d", lambda size: demo.without_labels())])
    assert [lazy.is_labelled(index) for index in range(len(lazy))] == [True, False, True, False]
