"""Bad input in LeRobot datasets: meta/info.json, the path templates, episode metadata and data parquet files."""

from __future__ import annotations

import shutil
import socket
from pathlib import Path

from catalogue import Catalogue, show
from catalogue import shared  # noqa: F401 (the fixture)
from helpers.demos import square_demo
from helpers.lerobot import edit_info, edit_parquet

from tasksuccess.demos import write_demos

FRONT = "observation.images.front"
catalogue = Catalogue()
case = catalogue.case


def dataset(tmp: Path, shared) -> Path:
    """A copy of a small two-camera LeRobot v3.0 dataset, written once per module beside the shared data."""
    original = shared.root / "lerobot"
    if not original.exists():
        demos = [square_demo(index, frames=8) for index in range(2)]
        for demo in demos:
            demo.camera, demo.views = "front", {"side": demo.frames[:, ::-1].copy()}
        write_demos(demos, original, format="lerobot")
    shutil.copytree(original, tmp / "dataset")
    return tmp / "dataset"


def with_info(tmp: Path, shared, **changes):
    """`demos show` of a dataset whose meta/info.json has these keys changed."""
    root = dataset(tmp, shared)
    return show(root)[0], edit_info(root, **changes)


def with_parquet(tmp: Path, shared, file: str, change):
    """`demos show` of a dataset whose parquet `file` has `change(columns)` applied."""
    root = dataset(tmp, shared)
    return show(root)[0], edit_parquet(root / file, change)


DATA = "data/chunk-000/file-000.parquet"
EPISODES = "meta/episodes/chunk-000/file-000.parquet"

# ---- meta/info.json ----------------------------------------------------------------------------


@case("features is 'nope'")
def lerobot_features_not_an_object(tmp, shared, monkeypatch):
    return with_info(tmp, shared, features="nope")


@case(f"feature '{FRONT}' is 3")
def lerobot_feature_not_an_object(tmp, shared, monkeypatch):
    return with_info(tmp, shared, features={FRONT: 3})


@case(f"feature '{FRONT}' has no 'dtype'")
def lerobot_feature_without_dtype(tmp, shared, monkeypatch):
    return with_info(tmp, shared, features={FRONT: {"shape": [64, 64, 3]}})


@case(f"feature '{FRONT}' has no 'shape'")
def lerobot_feature_without_shape(tmp, shared, monkeypatch):
    return with_info(tmp, shared, features={FRONT: {"dtype": "video"}})


@case("fps must be a positive finite number, got 0")
def lerobot_fps_zero(tmp, shared, monkeypatch):
    return with_info(tmp, shared, fps=0)


@case("fps must be a positive finite number, got '30'")
def lerobot_fps_text(tmp, shared, monkeypatch):
    return with_info(tmp, shared, fps="30")


@case("fps must be a positive finite number, got -10")
def lerobot_fps_negative(tmp, shared, monkeypatch):
    return with_info(tmp, shared, fps=-10)


@case("has no 'codebase_version'")
def lerobot_codebase_version_missing(tmp, shared, monkeypatch):
    return with_info(tmp, shared, codebase_version=None)


@case("codebase_version 'v1.6'")
def lerobot_codebase_version_unknown(tmp, shared, monkeypatch):
    return with_info(tmp, shared, codebase_version="v1.6")


@case("total_episodes 'two'")
def lerobot_total_episodes_text(tmp, shared, monkeypatch):
    return with_info(tmp, shared, total_episodes="two")


@case("total_episodes is 3 but the episode metadata lists 2")
def lerobot_total_episodes_more_than_listed(tmp, shared, monkeypatch):
    return with_info(tmp, shared, total_episodes=3)


@case("not valid JSON")
def lerobot_info_not_json(tmp, shared, monkeypatch):
    root = dataset(tmp, shared)
    (root / "meta" / "info.json").write_text("{codebase_version: v3.0")
    return show(root)[0], root / "meta" / "info.json"


@case("has the field {chunk}")
def lerobot_data_path_unknown_field(tmp, shared, monkeypatch):
    return with_info(tmp, shared, data_path="data/chunk-{chunk:03d}/file-{file_index:03d}.parquet")


# ---- paths that leave the dataset --------------------------------------------------------------


def outside_copy(tmp: Path, root: Path, name: str, source: str) -> Path:
    (tmp / "outside").mkdir(exist_ok=True)
    shutil.copy(root / source, tmp / "outside" / name)
    return tmp / "outside" / name


@case("outside the dataset")
def lerobot_data_path_leaves_the_dataset(tmp, shared, monkeypatch):
    root = dataset(tmp, shared)
    outside_copy(tmp, root, "x.parquet", DATA)  # a readable parquet waits there
    return show(root)[0], edit_info(root, data_path="../outside/x.parquet")


@case("outside the dataset")
def lerobot_data_path_absolute(tmp, shared, monkeypatch):
    root = dataset(tmp, shared)
    return show(root)[0], edit_info(root, data_path=str(outside_copy(tmp, root, "x.parquet", DATA)))


@case("outside the dataset")
def lerobot_video_path_leaves_the_dataset(tmp, shared, monkeypatch):
    root = dataset(tmp, shared)
    outside_copy(tmp, root, "x.mp4", f"videos/{FRONT}/chunk-000/file-000.mp4")
    return show(root)[0], edit_info(root, video_path="videos/{video_key}/../../../outside/x.mp4")


# ---- episode metadata and data parquet files ---------------------------------------------------


@case("not a readable parquet file")
def lerobot_data_not_parquet(tmp, shared, monkeypatch):
    root = dataset(tmp, shared)
    (root / DATA).write_bytes(b"PAR1 this is not parquet PAR1")
    return show(root)[0], root / DATA


@case("not a readable parquet file")
def lerobot_episodes_truncated(tmp, shared, monkeypatch):
    root = dataset(tmp, shared)
    (root / EPISODES).write_bytes((root / EPISODES).read_bytes()[:200])
    return show(root)[0], root / EPISODES


@case("has no episode_index column")
def lerobot_episodes_without_episode_index(tmp, shared, monkeypatch):
    return with_parquet(tmp, shared, EPISODES, lambda columns: columns.pop("episode_index"))


@case("episode_index 'first'")
def lerobot_episode_index_text(tmp, shared, monkeypatch):
    return with_parquet(tmp, shared, EPISODES, lambda columns: columns.update(episode_index=["first", "second"]))


@case("episode 0 is listed twice")
def lerobot_episode_listed_twice(tmp, shared, monkeypatch):
    return with_parquet(tmp, shared, EPISODES, lambda columns: columns.update(episode_index=[0, 0]))


@case("data/file_index 'a'")
def lerobot_data_file_index_text(tmp, shared, monkeypatch):
    return with_parquet(tmp, shared, EPISODES, lambda columns: columns.update({"data/file_index": ["a", "b"]}))


@case("holds no rows of episode 0")
def lerobot_rows_of_another_episode(tmp, shared, monkeypatch):
    return with_parquet(tmp, shared, DATA, lambda columns: columns.update(
        episode_index=[value + 5 for value in columns["episode_index"]]))


@case("holds 16 rows of episode 0, its metadata says length 8")
def lerobot_rows_more_than_the_length(tmp, shared, monkeypatch):
    return with_parquet(tmp, shared, DATA, lambda columns: columns.update(
        episode_index=[0] * len(columns["episode_index"])))


@case("has no frame_index column")
def lerobot_data_without_frame_index(tmp, shared, monkeypatch):
    return with_parquet(tmp, shared, DATA, lambda columns: columns.pop("frame_index"))


@case("has timestamp 'late'")
def lerobot_timestamp_text(tmp, shared, monkeypatch):
    return with_parquet(tmp, shared, DATA, lambda columns: columns.update(
        timestamp=["late"] * len(columns["timestamp"])))


@case("has next.success 'yes'")
def lerobot_success_text(tmp, shared, monkeypatch):
    return with_parquet(tmp, shared, DATA, lambda columns: columns.update(
        {"next.success": ["yes"] * len(columns["next.success"])}))


@case("has next.success None")
def lerobot_success_missing_values(tmp, shared, monkeypatch):
    return with_parquet(tmp, shared, DATA, lambda columns: columns.update(
        {"next.success": [None] * len(columns["next.success"])}))


# ---- options -----------------------------------------------------------------------------------


@case("no camera 'observation.images.wrist'")
def lerobot_unknown_camera(tmp, shared, monkeypatch):
    root = dataset(tmp, shared)
    return [*show(root)[0], "--camera", "observation.images.wrist"], root



# ---- relabel ------------------------------------------------------------------------------------


def relabel(tmp: Path, shared, root: Path, *options: str) -> list[str]:
    return ["relabel", str(shared.model), str(root), "--out", str(tmp / "copy"), "--no-progress",
            "--camera", FRONT, *options]


@case("must be a finite number")
def relabel_success_reward_nan(tmp, shared, monkeypatch):
    return relabel(tmp, shared, dataset(tmp, shared), "--success-reward", "nan"), "--success-reward"


@case("must be a finite number")
def relabel_success_reward_inf(tmp, shared, monkeypatch):
    return relabel(tmp, shared, dataset(tmp, shared), "--success-reward", "inf"), "--success-reward"


@case("cannot connect to Ray at 127.0.0.1:")
def relabel_ray_nothing_listens(tmp, shared, monkeypatch):
    with socket.socket() as probe:  # a port nothing listens on once closed
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    return relabel(tmp, shared, dataset(tmp, shared), "--ray", f"127.0.0.1:{port}"), f"--ray 127.0.0.1:{port}"


@case("outside the dataset")
def relabel_link_to_a_file_outside(tmp, shared, monkeypatch):
    root = dataset(tmp, shared)
    (tmp / "private.txt").write_text("private")
    (root / "README.md").symlink_to(tmp / "private.txt")
    return relabel(tmp, shared, root), root / "README.md"


@case("scores one camera; choose one of: observation.images.front, observation.images.side")
def relabel_every_camera_with_a_one_camera_model(tmp, shared, monkeypatch):
    return [*relabel(tmp, shared, dataset(tmp, shared)), "--camera", "all"], "--camera all"


test_bad_input = catalogue.test()
