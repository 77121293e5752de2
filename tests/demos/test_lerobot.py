"""The LeRobot reader: v3.0 and v2.1 datasets, their cameras, and what a dataset may not say."""

import json
import os
import shutil

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from helpers import lerobot
from helpers.images import image_bytes, smooth_frames
from helpers.lerobot import edit_info, edit_parquet

from tasksuccess.core.errors import ConfigError, DataError
from tasksuccess.demos import Demo, detect_format, read_demos, write_demos
from tasksuccess.demos.formats import find_demos
from tasksuccess.demos.video_files import write_video

TOP, WRIST = "observation.images.top", "observation.images.wrist"
FPS = 10
LENGTHS = (12, 9)
FIRST_SUCCESS = (8, 5)


def episode_frames():
    frames = smooth_frames(sum(LENGTHS), size=96)
    starts = np.cumsum((0,) + LENGTHS[:-1])
    return [frames[start : start + length] for start, length in zip(starts, LENGTHS)]


def data_rows(episode: int, frames: np.ndarray, first_index: int) -> dict:
    length = len(frames)
    return {"episode_index": [episode] * length, "frame_index": list(range(length)),
            "timestamp": [t / FPS for t in range(length)], "index": list(range(first_index, first_index + length)),
            "task_index": [0] * length, "next.reward": [float(t >= FIRST_SUCCESS[episode]) for t in range(length)],
            "next.done": [t == length - 1 for t in range(length)],
            WRIST: [{"bytes": image_bytes(frame[::2, ::2].copy()), "path": None} for frame in frames]}


def features() -> dict:
    return {TOP: {"dtype": "video", "shape": [96, 96, 3]}, WRIST: {"dtype": "image", "shape": [48, 48, 3]},
            "next.reward": {"dtype": "float32", "shape": [1]}}


def write_v30(root):
    """Two episodes in one data file and one concatenated mp4 (the second starts at the first's end)."""
    frames = episode_frames()
    (root / "meta" / "episodes" / "chunk-000").mkdir(parents=True)
    (root / "data" / "chunk-000").mkdir(parents=True)
    (root / "videos" / TOP / "chunk-000").mkdir(parents=True)
    info = {"codebase_version": "v3.0", "fps": FPS, "features": features(), "chunks_size": 1000,
            "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
            "video_path": "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"}
    (root / "meta" / "info.json").write_text(json.dumps(info))
    rows = [data_rows(0, frames[0], 0), data_rows(1, frames[1], LENGTHS[0])]
    table = {key: rows[0][key] + rows[1][key] for key in rows[0]}
    pq.write_table(pa.table(table), root / "data" / "chunk-000" / "file-000.parquet")
    write_video(root / "videos" / TOP / "chunk-000" / "file-000.mp4", np.concatenate(frames), fps=FPS)
    starts = (0.0, LENGTHS[0] / FPS)
    episodes = {"episode_index": [0, 1], "length": list(LENGTHS), "data/chunk_index": [0, 0], "data/file_index": [0, 0],
                f"videos/{TOP}/chunk_index": [0, 0], f"videos/{TOP}/file_index": [0, 0],
                f"videos/{TOP}/from_timestamp": list(starts),
                f"videos/{TOP}/to_timestamp": [start + length / FPS for start, length in zip(starts, LENGTHS)]}
    pq.write_table(pa.table(episodes), root / "meta" / "episodes" / "chunk-000" / "file-000.parquet")
    pq.write_table(pa.table({"task_index": [0], "task": ["close the drawer"]}), root / "meta" / "tasks.parquet")
    return frames


def write_v21(root):
    """The two episodes in the v2.1 layout: the top camera as mp4s, the wrist camera (half the size) as PNG bytes."""
    frames = episode_frames()
    demos = [Demo(episode, np.arange(len(episode)) >= FIRST_SUCCESS[index], fps=FPS, task="close the drawer",
                  camera="top", views={"wrist": episode[:, ::2, ::2].copy()}) for index, episode in enumerate(frames)]
    lerobot.write_v21(root, demos, image_cameras=("wrist",))
    return frames


@pytest.mark.parametrize("write", [write_v30, write_v21])
def test_episodes_read_back_with_their_frames_labels_fps_and_cameras(tmp_path, write):
    frames = write(tmp_path / "dataset")
    assert detect_format(tmp_path / "dataset") == "lerobot"
    demos = read_demos(tmp_path / "dataset")
    assert [len(demo) for demo in demos] == list(LENGTHS) and [demo.fps for demo in demos] == [FPS, FPS]
    assert [demo.success_index for demo in demos] == list(FIRST_SUCCESS)  # next.reward > 0
    assert demos[0].task == "close the drawer" and demos[1].camera == TOP
    for demo, expected in zip(demos, frames):
        assert np.abs(demo.frames.astype(int) - expected).mean() < 4  # within the codec's error
        errors = [[np.abs(demo.frames[t].astype(int) - expected[s]).mean() for s in range(len(expected))]
                  for t in range(len(expected))]
        assert [int(np.argmin(row)) for row in errors] == list(range(len(expected)))  # the right frames, in order
    both = read_demos(tmp_path / "dataset", camera=f"{TOP},{WRIST}", episodes="1")
    assert len(both) == 1 and both[0].cameras == [TOP, WRIST]
    np.testing.assert_array_equal(both[0].views[WRIST], frames[1][:, ::2, ::2])  # PNG bytes: lossless
    assert not read_demos(tmp_path / "dataset", labels="none")[0].labelled


def test_bad_lerobot_inputs_are_named(tmp_path):
    write_v30(tmp_path / "dataset")
    with pytest.raises(ConfigError, match="no camera 'observation.images.side'"):
        read_demos(tmp_path / "dataset", camera="observation.images.side")
    with pytest.raises(ConfigError, match="no episode 7"):
        read_demos(tmp_path / "dataset", episodes="0,7")
    video = tmp_path / "dataset" / "videos" / TOP / "chunk-000" / "file-000.mp4"
    video.unlink()
    with pytest.raises(DataError, match="file-000.mp4: missing"):
        read_demos(tmp_path / "dataset")
    info = tmp_path / "dataset" / "meta" / "info.json"
    info.write_text(json.dumps({**json.loads(info.read_text()), "codebase_version": "v1.6"}))
    with pytest.raises(DataError, match="info.json: codebase_version 'v1.6'"):
        read_demos(tmp_path / "dataset")


# ---- two cameras, and what a dataset may not say (issue 23) ------------------------------------

FRONT, SIDE = "observation.images.front", "observation.images.side"


def two_camera_dataset(root, count=(6, 5), size=32):
    """A v3.0 dataset from the project's writer with cameras front and side (side mirrored, so they differ)."""
    demos = [Demo(smooth_frames(n, size=size), np.arange(n) >= n - 2, fps=FPS, task="push", name=f"d{index}",
                  camera="front", views={"side": smooth_frames(n, size=size)[:, :, ::-1].copy()})
             for index, n in enumerate(count)]
    write_demos(demos, root, format="lerobot")
    return root


def test_camera_all_reads_every_camera_key_in_info_order_and_demos_say_which(tmp_path):
    root = two_camera_dataset(tmp_path / "dataset")
    (default,) = read_demos(root, episodes="0")
    assert default.cameras == [FRONT] and default.metadata["cameras"] == [FRONT]
    every = read_demos(root, camera="all")
    assert [demo.cameras for demo in every] == [[FRONT, SIDE]] * 2
    assert every[0].metadata["cameras"] == [FRONT, SIDE]
    assert np.abs(every[0].views[SIDE].astype(int) - smooth_frames(6, size=32)[:, :, ::-1]).mean() < 4
    assert read_demos(root, camera=[SIDE, FRONT])[0].cameras == [SIDE, FRONT]  # a list from Python works too
    write_v30(tmp_path / "mixed")
    assert read_demos(tmp_path / "mixed", camera="all")[0].cameras == [TOP, WRIST]  # a video and an image feature
    with pytest.raises(ConfigError, match="names a camera twice"):
        read_demos(root, camera=f"{FRONT},{FRONT}")


@pytest.mark.parametrize("reader_camera", [["--camera", "all"], []])
def test_train_with_cameras_all_reads_both_cameras_of_a_lerobot_dataset(tmp_path, capsys, reader_camera):
    """--cameras all reads every camera key, whether or not --camera all is also given; predict then reads them too."""
    from tasksuccess.cli import main

    root = two_camera_dataset(tmp_path / "dataset", count=(8, 8, 8), size=64)
    code = main(["train", str(root), *reader_camera, "--model", "fcn", "--cameras", "all", "--image-size", "64",
                 "--width", "4", "--epochs", "1", "--folds", "2", "--out", str(tmp_path / "model"), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 0, err
    saved = json.loads((tmp_path / "model" / "model.json").read_text())["model_config"]
    assert saved["cameras"] == f"{FRONT},{SIDE}"
    code = main(["predict", str(tmp_path / "model"), str(root), "--episodes", "0"])
    assert code == 0 and len(capsys.readouterr().out.splitlines()) == 9


@pytest.mark.parametrize("changes, words", [
    ({"features": "nope"}, "features is 'nope'"),
    ({"features": {FRONT: "video"}}, f"feature '{FRONT}' is 'video'"),
    ({"features": {FRONT: {"shape": [32, 32, 3]}}}, f"feature '{FRONT}' has no 'dtype'"),
    ({"features": {FRONT: {"dtype": "video"}}}, f"feature '{FRONT}' has no 'shape'"),
    ({"features": {FRONT: {"dtype": 3, "shape": [1]}}}, "has dtype 3"),
    ({"features": {FRONT: {"dtype": "video", "shape": "32x32"}}}, "has shape '32x32'"),
    ({"fps": 0}, "fps must be a positive finite number, got 0"),
    ({"fps": "ten"}, "got 'ten'"),
    ({"fps": float("nan")}, "got nan"),
    ({"fps": True}, "got True"),
    ({"codebase_version": None}, "has no 'codebase_version'"),
    ({"codebase_version": "v9.9"}, "codebase_version 'v9.9'"),
    ({"codebase_version": ["v3.0"]}, "codebase_version ['v3.0']"),
    ({"total_episodes": "two"}, "total_episodes 'two'"),
    ({"total_episodes": 5}, "total_episodes is 5 but the episode metadata lists 2"),
    ({"chunks_size": 0}, "chunks_size 0"),
    ({"data_path": 7}, "data_path 7"),
    ({"video_path": None}, "video_path None"),
    ({"data_path": "data/chunk-{chunk:03d}/file-{file_index:03d}.parquet"}, "has the field {chunk}"),
    ({"data_path": "data/{chunk_index:0999999d}.parquet"}, "has the field {chunk_index}"),
    ({"data_path": "data/{chunk_index"}, "is not a path template"),
])
def test_a_malformed_info_json_is_one_line_naming_it_and_the_key(tmp_path, changes, words):
    root = two_camera_dataset(tmp_path / "dataset")
    path = edit_info(root, **changes)
    with pytest.raises(DataError) as error:
        read_demos(root)
    message = str(error.value)
    assert words in message and str(path) in message and "\n" not in message, message


def test_info_json_that_is_not_an_object_is_named(tmp_path):
    root = two_camera_dataset(tmp_path / "dataset")
    (root / "meta" / "info.json").write_text("[1, 2]")
    with pytest.raises(DataError, match="info.json: expected a JSON object, got list"):
        read_demos(root)


def test_path_templates_and_links_that_leave_the_dataset_are_refused(tmp_path):
    root = two_camera_dataset(tmp_path / "dataset")
    outside = tmp_path / "outside"
    outside.mkdir()
    data = root / "data" / "chunk-000" / "file-000.parquet"
    (outside / "x.parquet").write_bytes(data.read_bytes())  # a readable parquet waits outside
    (outside / "x.mp4").write_bytes((root / "videos" / FRONT / "chunk-000" / "file-000.mp4").read_bytes())
    for changes in ({"data_path": "../outside/x.parquet"}, {"data_path": str(outside / "x.parquet")},
                    {"video_path": "../outside/x.mp4"}, {"video_path": "videos/{video_key}/../../../outside/x.mp4"}):
        copy = tmp_path / f"copy{len(list(tmp_path.iterdir()))}"
        shutil.copytree(root, copy)
        edit_info(copy, **changes)
        with pytest.raises(DataError, match="outside the dataset") as error:
            read_demos(copy)
        assert "info.json" in str(error.value) and "episode 0" in str(error.value)


def test_links_are_followed_as_in_a_hub_snapshot(tmp_path):
    """A hub snapshot's files are links into the cache's blobs/, outside the snapshot's folder."""
    root = two_camera_dataset(tmp_path / "dataset")
    blobs = tmp_path / "blobs"
    blobs.mkdir()
    for path in [path for path in root.rglob("*") if path.is_file()]:
        blob = blobs / f"{len(list(blobs.iterdir()))}"
        path.rename(blob)
        path.symlink_to(os.path.relpath(blob, path.parent))
    assert len(read_demos(root)) == 2


def _rows_of_episode_0_say_episode_9(columns):
    columns["episode_index"] = [9 if value == 0 else value for value in columns["episode_index"]]


@pytest.mark.parametrize("file, change, words", [
    ("data", lambda c: c.pop("frame_index"), "has no frame_index column"),
    ("data", lambda c: c.pop("timestamp"), "has no timestamp column"),
    ("data", lambda c: c.update(episode_index=[str(v) for v in c["episode_index"]]), "holds no rows of episode 0"),
    ("data", _rows_of_episode_0_say_episode_9, "holds no rows of episode 0"),
    ("data", lambda c: c.update(episode_index=[0] * len(c["episode_index"])), "holds 11 rows of episode 0, its "
                                                                               "metadata says length 6"),
    ("data", lambda c: c.update(frame_index=[None] * len(c["frame_index"])), "frame_index None"),
    ("data", lambda c: c.update(frame_index=[0] * len(c["frame_index"])), "two rows with one frame_index"),
    ("data", lambda c: c.update(timestamp=["soon"] * len(c["timestamp"])), "timestamp 'soon'"),
    ("data", lambda c: c.update(timestamp=[float("nan")] * len(c["timestamp"])), "timestamp nan"),
    ("data", lambda c: c.update(timestamp=[0.0] * len(c["timestamp"])), "timestamps do not increase"),
    ("data", lambda c: c.update({"next.success": ["yes"] * len(c["next.success"])}), "next.success 'yes'"),
    ("data", lambda c: c.update({"next.success": [None] * len(c["next.success"])}), "next.success None"),
    ("episodes", lambda c: c.pop("episode_index"), "has no episode_index column"),
    ("episodes", lambda c: c.update(episode_index=["a", "b"]), "episode_index 'a'"),
    ("episodes", lambda c: c.update(episode_index=[0, 0]), "episode 0 is listed twice"),
    ("episodes", lambda c: c.update(length=[6.5, 5.0]), "has length 6.5"),
    ("episodes", lambda c: c.update({"data/chunk_index": ["x", "y"]}), "data/chunk_index 'x'"),
    ("episodes", lambda c: c.pop("data/file_index"), "has no data/file_index"),
    ("episodes", lambda c: c.update({f"videos/{FRONT}/from_timestamp": [float("inf"), 0.6]}), "from_timestamp inf"),
])
def test_malformed_parquet_columns_are_one_line_naming_the_file_and_episode(tmp_path, file, change, words):
    root = two_camera_dataset(tmp_path / "dataset")
    path = root / ("data" if file == "data" else "meta/episodes") / "chunk-000" / "file-000.parquet"
    edit_parquet(path, change)
    with pytest.raises(DataError) as error:
        read_demos(root)
    message = str(error.value)
    assert words in message and str(path) in message and "\n" not in message, message


def test_reward_labels_that_are_not_numbers_are_refused(tmp_path):
    root = two_camera_dataset(tmp_path / "dataset")
    path = root / "data" / "chunk-000" / "file-000.parquet"
    edit_parquet(path, lambda c: c.update({"next.reward": ["1.0"] * len(c["next.reward"])}))
    with pytest.raises(DataError, match="next.reward '1.0'"):
        read_demos(root, labels="next.reward")


def test_image_features_that_are_not_images_or_change_size_are_refused(tmp_path):
    write_v30(tmp_path / "dataset")
    path = tmp_path / "dataset" / "data" / "chunk-000" / "file-000.parquet"
    edit_parquet(path, lambda c: c[WRIST].__setitem__(3, {"bytes": image_bytes(np.zeros((8, 8, 3), np.uint8)), "path": None}))
    with pytest.raises(DataError, match=f"episode 0: {WRIST} of frame 3 is 8x8, frame 0 48x48"):
        read_demos(tmp_path / "dataset", camera=WRIST)
    edit_parquet(path, lambda c: c.update({WRIST: list(range(len(c[WRIST])))}))
    with pytest.raises(DataError, match=f"{WRIST} of frame 0 is not a decodable image"):
        read_demos(tmp_path / "dataset", camera=WRIST)


@pytest.mark.parametrize("file", ["data/chunk-000/file-000.parquet", "meta/episodes/chunk-000/file-000.parquet"])
def test_a_parquet_that_is_not_parquet_is_named(tmp_path, file):
    root = two_camera_dataset(tmp_path / "dataset")
    (root / file).write_bytes(b"PAR1 not really")
    with pytest.raises(DataError, match="not a readable parquet file"):
        read_demos(root)


def test_v21_episode_lines_that_are_not_objects_are_named(tmp_path):
    write_v21(tmp_path / "dataset")
    (tmp_path / "dataset" / "meta" / "episodes.jsonl").write_text('{"episode_index": 0, "length": 12}\n[1]\n')
    with pytest.raises(DataError, match="episodes.jsonl: line 2 is \\[1\\], not an object"):
        read_demos(tmp_path / "dataset")


def test_only_the_chosen_episodes_files_must_be_there(tmp_path):
    write_v21(tmp_path / "dataset")  # LeRobot downloads only the files of the episodes asked for
    (tmp_path / "dataset" / "data" / "chunk-000" / "episode_000000.parquet").unlink()
    (tmp_path / "dataset" / "videos" / "chunk-000" / TOP / "episode_000000.mp4").unlink()
    assert [demo.name for demo in read_demos(tmp_path / "dataset", episodes="1")] == ["episode_000001"]
    with pytest.raises(DataError, match="episode_000000.parquet: missing .*episode 0"):
        read_demos(tmp_path / "dataset")


def test_each_entry_says_whether_its_episode_is_labelled_from_its_data_files_columns(tmp_path):
    """labels=auto finds next.success or next.reward in the parquet's schema, with no row read; a file whose schema
    cannot be read leaves it unknown, for decoding to name the file."""
    write_v21(tmp_path / "v21")
    edit_parquet(tmp_path / "v21" / "data" / "chunk-000" / "episode_000001.parquet", lambda c: c.pop("next.reward"))
    written = two_camera_dataset(tmp_path / "v30")
    for root, options, expected in ((tmp_path / "v21", {}, [True, False]), (written, {}, [True, True]),
                                    (written, {"labels": "next.done"}, [True, True]),
                                    (written, {"labels": "none"}, [False, False])):
        entries = find_demos(root, **options)
        assert [entry.labelled for entry in entries] == [entry.load(None).labelled for entry in entries] == expected
    (written / "data" / "chunk-000" / "file-000.parquet").write_bytes(b"PAR1 not really")
    entries = find_demos(written)
    assert [entry.labelled for entry in entries] == [None, None]
    with pytest.raises(DataError, match="not a readable parquet file"):
        entries[0].load(None)
