"""Overlay videos: the marks drawn where the numbers say, the video as the source ran, written as outputs are."""

from __future__ import annotations

import base64
import csv
import io
import json
import re

import av
import numpy as np
import pytest
from PIL import Image

from tasksuccess.cli import main
from tasksuccess.demos import write_demos
from tasksuccess.demos.demo import Demo
from tasksuccess.demos.synthetic import synthesize
from tasksuccess.demos.video_files import write_video
from tasksuccess.core.errors import ConfigError, DataError
from tasksuccess.experiments import run_experiment, write_experiment_report
from tasksuccess.experiments.plan import plan_from_dict
from tasksuccess.label.overlay import (
    BACKGROUND_COLOUR,
    NOT_YET_COLOUR,
    SUCCESS_COLOUR,
    TRUTH_COLOUR,
    Overlay,
    overlay_frames,
    overlay_layout,
    write_overlay_video,
)

FRAMES, SUCCESS_FROM, CROSSING, THRESHOLD, FPS = 20, 12, 9, 0.45, 12.5


def flat_demo(size: int = 96, fps: float = FPS) -> Demo:
    """Each frame one flat colour that changes with time, so a decoded frame says which source frame it shows."""
    colours = np.stack([np.arange(FRAMES) * 10 + 20, np.full(FRAMES, 100), 220 - np.arange(FRAMES) * 10], axis=1)
    frames = np.broadcast_to(colours[:, None, None, :], (FRAMES, size, size, 3)).astype(np.uint8)
    return Demo(frames.copy(), np.arange(FRAMES) >= SUCCESS_FROM, fps=fps, name="flat")


def ramp() -> np.ndarray:
    """P(success) rising through THRESHOLD between frames CROSSING - 1 and CROSSING."""
    probabilities = np.linspace(0.05, 0.95, FRAMES)
    assert probabilities[CROSSING - 1] < THRESHOLD <= probabilities[CROSSING]
    return probabilities


def decoded(path):
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        frames = np.stack([frame.to_ndarray(format="rgb24") for frame in container.decode(stream)])
        return frames, float(stream.average_rate)


def nearest(pixels: np.ndarray, colours: dict) -> str:
    """Which named colour the mean of `pixels` is nearest (H.264 shifts colours a little)."""
    mean = pixels.reshape(-1, 3).mean(axis=0)
    return min(colours, key=lambda name: np.abs(mean - colours[name]).sum())


def badge(frame: np.ndarray, layout) -> str:
    x0, y0, _, y1 = layout.badge
    return nearest(frame[y0 + 3:y1 - 3, x0 + 2:x0 + 6], {"success": SUCCESS_COLOUR, "not yet": NOT_YET_COLOUR})


def truth_at_current(frame: np.ndarray, layout, index: int) -> str:
    x, (_, y0, _, y1) = layout.x_of(index, index), layout.truth
    return nearest(frame[y0 + 1:y1 - 1, x - 3:x], {"label": TRUTH_COLOUR, "none": BACKGROUND_COLOUR})


def has_truth_colour(region: np.ndarray) -> bool:
    return bool((np.abs(region.astype(int) - TRUTH_COLOUR).sum(axis=-1) < 120).any())


def test_the_video_runs_as_the_source_and_its_marks_change_at_the_frames_the_numbers_say(tmp_path):
    demo = flat_demo()
    path = write_overlay_video(tmp_path / "overlay.mp4", demo, ramp(), THRESHOLD)
    frames, fps = decoded(path)
    layout = overlay_layout(96, 96, FRAMES, FPS)
    assert frames.shape == (FRAMES, layout.height, layout.width, 3) and fps == FPS
    assert layout.frame[3] - layout.frame[1] >= 320, "a small frame is upscaled so the chart can be read"
    assert [path.name for path in tmp_path.iterdir()] == ["overlay.mp4"], "no temporary file is left"
    x0, y0, x1, y1 = layout.frame
    shown = frames[:, (y0 + y1) // 2 - 8:(y0 + y1) // 2 + 8, (x0 + x1) // 2 - 8:(x0 + x1) // 2 + 8].mean(axis=(1, 2))
    np.testing.assert_allclose(shown, demo.frames[:, 0, 0], atol=8)  # every source frame, in order
    assert [badge(frame, layout) for frame in frames] == ["not yet"] * CROSSING + ["success"] * (FRAMES - CROSSING)
    assert [truth_at_current(frame, layout, index) for index, frame in enumerate(frames)] == (
        ["none"] * SUCCESS_FROM + ["label"] * (FRAMES - SUCCESS_FROM))
    tx0, ty0, tx1, ty1 = layout.truth
    px0, py0, px1, py1 = layout.plot
    for index in range(SUCCESS_FROM):  # neither the band nor the line where success starts shows before it
        assert not has_truth_colour(frames[index, ty0:ty1, tx0:tx1]), index
        assert not has_truth_colour(frames[index, py0:py1, px0:px1]), index
    start_line = layout.x_of(SUCCESS_FROM, FRAMES - 1)
    assert has_truth_colour(frames[-1, (py0 + py1) // 2 - 2:(py0 + py1) // 2 + 2, start_line - 1:start_line + 2])


def test_the_drawing_is_deterministic_and_draws_no_labels_where_there_are_none():
    demo = flat_demo(size=48)
    first = overlay_frames(demo.frames, ramp(), THRESHOLD, demo.success, FPS)
    np.testing.assert_array_equal(first, overlay_frames(demo.frames, ramp(), THRESHOLD, demo.success, FPS))
    unlabelled = Overlay(demo.frames, ramp(), THRESHOLD, fps=FPS)
    x0, y0, x1, y1 = unlabelled.layout.truth
    assert not has_truth_colour(unlabelled.frame(FRAMES - 1)[y0:y1, x0:x1])
    assert first.dtype == np.uint8 and first.shape[1] % 2 == 0 and first.shape[2] % 2 == 0


@pytest.mark.parametrize("height, width", [(48, 80), (81, 33), (1000, 1500)])
def test_every_layout_has_even_sides_a_readable_chart_and_the_frames_shape(height, width):
    layout = overlay_layout(height, width, 300, 30.0)
    x0, y0, x1, y1 = layout.frame
    assert layout.height % 2 == 0 and layout.width % 2 == 0 and layout.width >= 320
    assert y1 - y0 >= 320 and abs((x1 - x0) / (y1 - y0) - width / height) < 0.05
    assert layout.window == 300 and layout.plot[3] - layout.plot[1] >= 40
    assert layout.x_of(299, 299) == layout.plot[2] - 1 and layout.x_of(0, 299) == layout.plot[0]
    assert layout.y_of(1.0) == layout.plot[1] and layout.y_of(0.0) == layout.plot[3] - 1


def test_a_file_the_user_owns_is_never_replaced_and_a_bad_path_names_itself(tmp_path):
    demo, probabilities = flat_demo(size=32), ramp()
    mine = tmp_path / "mine.mp4"
    mine.write_bytes(b"my holiday video")
    for overwrite in (False, True):
        with pytest.raises(DataError, match=re.escape(str(mine))):
            write_overlay_video(mine, demo, probabilities, THRESHOLD, overwrite=overwrite)
    assert mine.read_bytes() == b"my holiday video"
    with pytest.raises(ConfigError, match=r"overlay\.avi.*\.mp4"):
        write_overlay_video(tmp_path / "overlay.avi", demo, probabilities, THRESHOLD)
    (tmp_path / "videos.mp4").mkdir()
    with pytest.raises(DataError, match="videos.mp4: is a folder"):
        write_overlay_video(tmp_path / "videos.mp4", demo, probabilities, THRESHOLD)
    with pytest.raises(DataError, match=r"short.mp4: .*P\(success\) per frame: 3 for 20 frames"):
        write_overlay_video(tmp_path / "short.mp4", demo, probabilities[:3], THRESHOLD)
    ours = write_overlay_video(tmp_path / "ours.mp4", demo, probabilities, THRESHOLD)
    with pytest.raises(DataError, match="pass --overwrite"):
        write_overlay_video(ours, demo, probabilities, THRESHOLD)
    write_overlay_video(ours, demo, 1 - probabilities, THRESHOLD, overwrite=True)
    frames, _ = decoded(ours)
    assert badge(frames[0], overlay_layout(32, 32, FRAMES, FPS)) == "success"
    assert sorted(path.name for path in tmp_path.iterdir()) == ["mine.mp4", "ours.mp4", "videos.mp4"]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A one-epoch fcn on four short synthetic demos, and those demos in a folder."""
    root = tmp_path_factory.mktemp("overlay-cli")
    write_demos(synthesize(4, seed=0, size=96, min_frames=20, max_frames=30), root / "data")
    assert main(["train", str(root / "data"), "--model", "fcn", "--out", str(root / "model"), "--epochs", "1",
                 "--image-size", "64", "--width", "8", "--folds", "2", "--no-progress"]) == 0
    return root


def test_predict_writes_the_overlay_beside_the_csv_with_the_decisions_it_holds(trained, tmp_path, capsys):
    demo = trained / "data" / "demo_000"
    video = tmp_path / "demo.mp4"
    assert main(["predict", str(trained / "model"), str(demo), "--out", str(tmp_path / "p.csv"), "--overlay",
                 str(video)]) == 0
    rows = list(csv.DictReader(io.StringIO((tmp_path / "p.csv").read_text())))
    frames, fps = decoded(video)
    layout = overlay_layout(96, 96, len(rows), 10.0)  # the frames as stored (96 px), not the model's 64
    assert frames.shape == (len(rows), layout.height, layout.width, 3) and fps == 10.0
    assert [badge(frame, layout) for frame in frames] == [
        "success" if row["decision"] == "1" else "not yet" for row in rows]
    assert main(["predict", str(trained / "model"), str(demo), "--overlay", str(video)]) == 1
    assert "pass --overwrite" in capsys.readouterr().err
    assert main(["predict", str(trained / "model"), str(demo), "--overlay", str(video), "--overwrite"]) == 0
    assert capsys.readouterr().out.startswith("frame,time_s,p_success,decision"), "the CSV still goes to stdout"
    assert main(["predict", str(trained / "model"), str(demo), "--overlay", str(tmp_path / "x.gif")]) == 1
    assert "x.gif: --overlay writes an MP4 video" in capsys.readouterr().err


def test_evaluate_writes_one_overlay_per_demo_from_the_probabilities_it_scored(trained, tmp_path, capsys):
    out = tmp_path / "videos"
    argv = ["evaluate", str(trained / "model"), str(trained / "data"), "--report", str(tmp_path / "report"),
            "--overlay", str(out), "--no-progress"]
    assert main(argv) == 0
    assert "overlay videos of 4 demos written to" in capsys.readouterr().out
    assert sorted(path.name for path in out.glob("*.mp4")) == [f"demo_{index:03d}.mp4" for index in range(4)]
    metrics = json.loads((tmp_path / "report" / "metrics.json").read_text())
    with open(tmp_path / "report" / "probabilities.csv", newline="") as file:
        scored = [row for row in csv.DictReader(file) if row["demo"] == "demo_003"]
    frames, _ = decoded(out / "demo_003.mp4")
    layout = overlay_layout(96, 96, len(scored), 10.0)
    assert [badge(frame, layout) for frame in frames] == [
        "success" if float(row["probability"]) >= metrics["threshold"] else "not yet" for row in scored]
    assert [truth_at_current(frame, layout, index) for index, frame in enumerate(frames)] == [
        "label" if row["label"] == "1" else "none" for row in scored]
    assert main(argv) == 1 and "pass --overwrite" in capsys.readouterr().err
    (out / "notes.txt").write_text("mine")
    assert main([*argv[:3], *argv[5:], "--overwrite"]) == 0 and (out / "notes.txt").read_text() == "mine"
    same = ["evaluate", str(trained / "model"), str(trained / "data"), "--report", str(out), "--overlay", str(out)]
    assert main(same) == 1 and "two different folders" in capsys.readouterr().err


def test_the_experiment_report_shows_each_cells_preview_and_renders_an_older_cell_without_one(tmp_path):
    plan = plan_from_dict({"data": {"source": "synthetic", "tasks": ["push-block"], "test_demos": 1, "target_demos": 1},
                           "grid": {"models": ["fcn"], "demos": [2], "image_size": 64, "epochs": 1},
                           "options": {"folds": 2, "precision": "fp32", "width": 8}})
    out = tmp_path / "out"
    run_experiment(plan, out, workers=1, progress=False)
    cell = out / "cells" / "push-block__fcn__demos-2__seed-0"
    page = (out / "report" / "report.html").read_text()
    found = re.search(r'<figure id="figure-preview-push-block__fcn__demos-2__seed-0"><img alt="([^"]*)" '
                      r'src="data:image/webp;base64,([^"]+)"', page)
    assert found and "fcn on push-block" in found.group(1)
    preview = Image.open(io.BytesIO(base64.b64decode(found.group(2))))
    assert preview.format == "WEBP" and preview.n_frames > 1 and preview.size[0] >= 320
    assert base64.b64decode(found.group(2)) == (cell / "preview.webp").read_bytes()

    record = json.loads((cell / "record.json").read_text())
    del record["preview"]  # as a cell finished before previews were drawn
    (cell / "record.json").write_text(json.dumps(record))
    (cell / "preview.webp").unlink()
    write_experiment_report(out)
    page = (out / "report" / "report.html").read_text()
    assert "figure-preview" not in page and 'id="figure-over-time"' in page and "1 of 1 cells finished" in page


def test_a_variable_rate_demo_keeps_its_frame_times_in_the_overlay_video(tmp_path):
    demo = flat_demo(size=32)
    gaps = np.resize([0.02, 0.3, 0.05, 0.56, 0.1], FRAMES - 1)  # a camera that stalls now and then
    demo.times = np.concatenate([[0.0], np.cumsum(gaps)])
    path = write_overlay_video(tmp_path / "overlay.mp4", demo, ramp(), THRESHOLD)
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        origin = float(stream.start_time * stream.time_base)
        times = np.array([float(frame.time) - origin for frame in container.decode(stream)])
    np.testing.assert_allclose(times, demo.times, atol=1e-3)
    with pytest.raises(DataError, match="back.mp4: frame times must be 20 finite seconds"):
        write_video(tmp_path / "back.mp4", demo.frames, FPS, times=demo.times[::-1])


@pytest.mark.parametrize("height, width", [(4000, 8), (8, 3000), (2, 2), (3000, 3000)])
def test_an_extreme_frame_shape_gives_a_bounded_canvas_and_a_valid_video(tmp_path, height, width):
    frames = np.full((3, height, width, 3), 120, dtype=np.uint8)
    demo = Demo(frames, np.array([False, False, True]), fps=10.0, name="odd")
    layout = overlay_layout(height, width, 3, 10.0)
    x0, y0, x1, y1 = layout.frame
    assert x1 - x0 <= layout.width <= 3840 and 2 <= y1 - y0 <= 2160, "the frame fits a 4K box, the canvas too"
    assert 0 <= layout.badge[0] < layout.badge[2] <= layout.width and layout.plot[0] < layout.plot[2]
    path = write_overlay_video(tmp_path / "odd.mp4", demo, [0.1, 0.5, 0.9], 0.5)
    written, _ = decoded(path)
    assert written.shape == (3, layout.height, layout.width, 3)
