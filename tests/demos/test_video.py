import csv
import io

import av
import numpy as np
import pytest

from tasksuccess.cli import main
from tasksuccess.demos import detect_format, read_demo, read_demos, video_files, write_demos
from tasksuccess.demos.demo import Demo
from tasksuccess.demos.video_files import read_video, write_video
from tasksuccess.errors import ConfigError, DataError


def smooth_frames(count: int, size: int = 64) -> np.ndarray:
    """A gradient scene with a square that moves one step per frame: easy on a codec, easy to tell frames apart."""
    y, x = np.mgrid[0:size, 0:size]
    frames = np.zeros((count, size, size, 3), dtype=np.uint8)
    for index in range(count):
        frames[index, ..., 0] = (x * 3) % 256
        frames[index, ..., 1] = (y * 3) % 256
        frames[index, ..., 2] = 80
        left = (index * 2) % (size - 12)
        frames[index, 20:32, left : left + 12] = 250
    return frames


def test_a_video_decodes_in_order_at_its_rate_within_the_codecs_error(tmp_path):
    frames = smooth_frames(30, size=96)
    write_video(tmp_path / "demo.mp4", frames, fps=15)
    video = read_video(tmp_path / "demo.mp4")
    assert video.frames.shape == frames.shape and video.fps == 15
    np.testing.assert_allclose(video.times, np.arange(30) / 15, atol=1e-6)
    assert np.abs(video.frames.astype(int) - frames).mean() < 4
    # frame t is closer to source frame t than to its neighbours: the order is kept
    errors = [[np.abs(video.frames[t].astype(int) - frames[s]).mean() for s in range(30)] for t in range(30)]
    assert [int(np.argmin(row)) for row in errors] == list(range(30))


def test_resampling_follows_the_clock_and_seeking_starts_at_a_time(tmp_path):
    frames = smooth_frames(40)
    write_video(tmp_path / "demo.mp4", frames, fps=20)
    half = read_video(tmp_path / "demo.mp4", fps=10)
    assert len(half.frames) == 20 and half.fps == 10
    np.testing.assert_allclose(half.times, np.arange(20) / 10, atol=1e-9)
    full = read_video(tmp_path / "demo.mp4")
    np.testing.assert_array_equal(half.frames, full.frames[::2])
    later = read_video(tmp_path / "demo.mp4", start=1.0, end=1.5)
    assert len(later.frames) == 10 and later.times[0] == pytest.approx(1.0)
    np.testing.assert_array_equal(later.frames, full.frames[20:30])


def test_av1_decodes_where_ffmpeg_has_a_decoder_and_says_so_where_not(tmp_path, monkeypatch):
    frames = smooth_frames(12)
    write_video(tmp_path / "demo.mkv", frames, fps=10, codec="libsvtav1")
    assert av.open(str(tmp_path / "demo.mkv")).streams.video[0].codec_context.codec.canonical_name == "av1"
    assert read_video(tmp_path / "demo.mkv").frames.shape == frames.shape
    monkeypatch.setattr(video_files, "_can_decode", lambda av, codec: False)
    with pytest.raises(DataError, match="no decoder for av1 video"):
        read_video(tmp_path / "demo.mkv")


def write_video_folder(root, lengths=(20, 24), fps=10):
    root.mkdir()
    for index, count in enumerate(lengths):
        write_video(root / f"demo_{index}.mp4", smooth_frames(count), fps=fps)
    return root


def write_csv(path, rows):
    with open(path, "w", newline="") as file:
        csv.writer(file).writerows(rows)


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
