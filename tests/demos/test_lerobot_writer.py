"""The LeRobot writer: v3.0 datasets that read back as the demos written, with LeRobot's statistics."""

import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from helpers.images import smooth_frames

from tasksuccess.core.errors import DataError
from tasksuccess.demos import Demo, detect_format, read_demos, write_demos
from tasksuccess.demos.lerobot_writer import QUANTILES, sampled_frames

FPS = 10


def test_the_writer_gives_a_v30_dataset_that_reads_back_as_the_same_demos(tmp_path):
    demos = [Demo(smooth_frames(count, size=64), np.arange(count) >= count - 4, fps=FPS, task="push", name=f"d{index}",
                  camera="front", views={"wrist": smooth_frames(count, size=64)[:, ::-1].copy()})
             for index, count in enumerate((12, 9, 15))]
    write_demos(demos, tmp_path / "dataset", format="lerobot")
    info = json.loads((tmp_path / "dataset" / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["total_episodes"] == 3 and info["total_frames"] == 36
    back = read_demos(tmp_path / "dataset", camera="observation.images.front,observation.images.wrist")
    assert [len(demo) for demo in back] == [12, 9, 15] and [demo.fps for demo in back] == [FPS] * 3
    assert [demo.success_index for demo in back] == [8, 5, 11] and back[0].task == "push"
    for written, read in zip(demos, back):
        assert np.abs(read.frames.astype(int) - written.frames).mean() < 4
        assert np.abs(read.views["observation.images.wrist"].astype(int) - written.views["wrist"]).mean() < 4
    tasks = pq.read_table(tmp_path / "dataset" / "meta" / "tasks.parquet")
    assert json.loads(tasks.schema.metadata[b"pandas"])["index_columns"] == ["__index_level_0__"]  # as pandas writes it


def test_the_writer_keeps_lerobots_statistics_of_every_column_and_camera(tmp_path):
    """meta/stats.json and the per-episode stats/ columns as LeRobot writes them, images included (a policy trained
    on the dataset normalises its images with them): per channel, shape 3 x 1 x 1, in [0, 1]."""
    frames = [smooth_frames(count, size=64) for count in (12, 9)]
    demos = [Demo(episode, np.arange(len(episode)) >= 4, fps=FPS, task="push", camera="front") for episode in frames]
    write_demos(demos, tmp_path / "dataset", format="lerobot")
    stats = json.loads((tmp_path / "dataset" / "meta" / "stats.json").read_text())
    front = stats["observation.images.front"]
    assert sorted(front) == sorted(["min", "max", "mean", "std", "count", *QUANTILES])
    assert all(np.asarray(front[name]).shape == (3, 1, 1) for name in front if name != "count")
    assert all(-1e-9 <= value <= 1 + 1e-9 for name in front if name != "count"  # a quantile at an edge: 1e-10 out
               for value in np.ravel(front[name]))
    every = np.concatenate(frames).reshape(-1, 3) / 255.0
    np.testing.assert_allclose(np.ravel(front["mean"]), every.mean(axis=0), atol=1e-9)  # every frame: fewer than 100
    np.testing.assert_allclose(np.ravel(front["min"]), every.min(axis=0))
    assert front["count"] == [21] and sampled_frames(1000)[:3] == [0, 6, 11] and len(sampled_frames(1000)) == 177
    assert stats["next.success"]["min"] == [False] and stats["next.success"]["max"] == [True]  # bool, as LeRobot's
    assert stats["timestamp"]["count"] == [21] and set(QUANTILES) <= set(stats["timestamp"])
    episodes = pq.read_table(tmp_path / "dataset" / "meta" / "episodes" / "chunk-000" / "file-000.parquet")
    assert episodes.schema.field("stats/observation.images.front/mean").type == \
           pa.list_(pa.list_(pa.list_(pa.float64())))
    assert episodes.schema.field("stats/next.success/min").type == pa.list_(pa.bool_())
    assert episodes.schema.field("stats/frame_index/max").type == pa.list_(pa.int64())
    assert episodes["stats/observation.images.front/count"].to_pylist() == [[12], [9]]
    assert episodes["stats/frame_index/max"].to_pylist() == [[11], [8]]
    assert len(read_demos(tmp_path / "dataset")) == 2


def test_the_writer_refuses_what_a_lerobot_dataset_cannot_hold(tmp_path):
    with pytest.raises(DataError, match="unlabelled"):
        write_demos([Demo(smooth_frames(4), None)], tmp_path / "a", format="lerobot")
    with pytest.raises(DataError, match="even width and height"):
        write_demos([Demo(smooth_frames(4, size=63), np.ones(4, bool))], tmp_path / "b", format="lerobot")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_synthetic_demos_can_be_written_as_a_lerobot_dataset_from_the_command_line(tmp_path, capsys):
    from tasksuccess.cli import main

    assert main(["demos", "synth", "--out", str(tmp_path / "synth"), "--demos", "2", "--size", "64",
                 "--format", "lerobot"]) == 0
    assert detect_format(tmp_path / "synth") == "lerobot" and len(read_demos(tmp_path / "synth")) == 2
    assert "ignore_patterns=['.tasksuccess.json']" in capsys.readouterr().out  # our manifest stays off the Hub
