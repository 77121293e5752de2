"""Video files: decoded in order at their rate, resampled and sought by time, turned as a player turns them, and
written only when a codec can store the frames."""

import av
import numpy as np
import pytest
from helpers.images import smooth_frames
from helpers.videos import write_turned_video, write_video_folder

from tasksuccess.core.errors import ConfigError, DataError
from tasksuccess.demos import read_demo, video_files
from tasksuccess.demos.video_files import read_video, write_video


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
    monkeypatch.setattr(video_files, "_has_codec", lambda av, codec, mode: mode != "r")  # no decoder, encoders kept
    with pytest.raises(DataError, match="no decoder for av1 video"):
        read_video(tmp_path / "demo.mkv")


def cornered_image(height=120, width=160):
    """Dark, with a red block at the top left and a green one at the bottom right: every turn and mirror differs."""
    image = np.full((height, width, 3), 20, np.uint8)
    image[:30, :40] = (250, 20, 20)
    image[-24:, -16:] = (20, 250, 20)
    return image


@pytest.mark.skipif(not hasattr(av.video.stream.VideoStream, "set_display_rotation"),
                    reason="this PyAV cannot write a display matrix")
@pytest.mark.parametrize("degrees, mirror", [(-90, False), (90, False), (180, False), (0, True), (90, True),
                                             (270, True)])
def test_a_video_with_a_display_rotation_comes_back_as_a_player_shows_it(tmp_path, degrees, mirror):
    image = cornered_image()
    path = write_turned_video(tmp_path / "turned.mp4", image, degrees, mirror)
    frames = read_video(path).frames
    upright = np.rot90(image, degrees // 90)
    upright = upright[:, ::-1] if mirror else upright
    assert frames.shape[1:] == upright.shape
    assert np.abs(frames[0].astype(int) - upright).mean() < 3


@pytest.mark.skipif(not hasattr(av.video.stream.VideoStream, "set_display_rotation"),
                    reason="this PyAV cannot write a display matrix")
def test_a_phone_portrait_clip_is_read_120_wide_and_160_high_and_other_angles_are_refused(tmp_path):
    # a phone stores portrait video sideways (160 x 120) with "turn 90 degrees clockwise" in the display matrix
    path = write_turned_video(tmp_path / "portrait.mp4", cornered_image(), -90)
    demo = read_demo(path, image_size=None)
    assert demo.frames.shape == (2, 160, 120, 3)  # 160 high, 120 wide, as ffmpeg and players show it
    assert demo.frames[0, :40, -30:, 0].mean() > 200  # the stored top-left corner is now the top right
    assert demo.frames[0, -16:, :24, 1].mean() > 200  # the stored bottom-right corner is now the bottom left
    with pytest.raises(DataError, match=r"tilted.mp4: the video's display matrix turns it by 45 degrees"):
        read_video(write_turned_video(tmp_path / "tilted.mp4", cornered_image(), 45))


def test_write_video_refuses_frames_a_codec_cannot_store_before_encoding(tmp_path):
    with pytest.raises(DataError, match=r"odd.mp4: frames are 16x15; video frames need an even width and height"):
        write_video(tmp_path / "odd.mp4", np.zeros((2, 15, 16, 3), np.uint8), fps=10)
    with pytest.raises(DataError, match=r"flat.mp4: frames to write must be uint8 T x H x W x 3"):
        write_video(tmp_path / "flat.mp4", np.zeros((2, 16, 16), np.uint8), fps=10)
    with pytest.raises(ConfigError, match=r"fps must be a positive finite number, got nan"):
        write_video(tmp_path / "nan.mp4", np.zeros((2, 16, 16, 3), np.uint8), fps=float("nan"))
    assert not list(tmp_path.iterdir())  # nothing was started


@pytest.mark.parametrize("start", [9e14, float("nan"), -1.0])
def test_a_start_outside_the_video_is_one_error_not_an_overflow(tmp_path, start):
    root = write_video_folder(tmp_path / "videos", lengths=(6,))
    with pytest.raises(DataError, match="demo_0.mp4: cannot start reading at"):
        read_video(root / "demo_0.mp4", start=start)
