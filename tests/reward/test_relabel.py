"""`relabel`: a LeRobotDataset copied with a classifier's reward, decision and P(success) per frame, the rest as it
was."""

import contextlib
import errno
import hashlib
import io
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest
from helpers.demos import square_demo
from helpers.files import file_digests
from helpers.lerobot import write_v21

import tasksuccess.reward.relabel_scoring as scoring
from tasksuccess.classifier import SuccessClassifier, load
from tasksuccess.cli import main
from tasksuccess.demos import Demo, read_demos, write_demos
from tasksuccess.demos.lerobot_writer import QUANTILES, aggregate_statistics, feature_statistics
from tasksuccess.core.errors import ConfigError, DataError, DataWarning
from tasksuccess.reward import relabel_lerobot
from tasksuccess.reward.relabel_cache import ScoreCache
from tasksuccess.training import fit

FRONT, WRIST = "observation.images.front", "observation.images.wrist"
REWARD, SUCCESS = "next.reward", "next.success"
PROBABILITY, UNCERTAINTY = "complementary_info.success_probability", "complementary_info.success_uncertainty"
PROGRESS = "complementary_info.progress"
EPISODES, FPS = 6, 10
EPISODE_SCORES = scoring.episode_scores  # as the module has it, before a test wraps it
DATA = "data/chunk-000/file-000.parquet"
EPISODES_FILE = "meta/episodes/chunk-000/file-000.parquet"
REWRITTEN = {DATA, EPISODES_FILE, "meta/info.json", "meta/stats.json", ".tasksuccess.json"}


def two_camera_demos(count: int = EPISODES) -> list[Demo]:
    return [Demo(demo.frames, demo.success, fps=FPS, task="square", name=demo.name, camera="front",
                 views={"wrist": demo.frames[:, ::-1].copy()})
            for demo in (square_demo(index, frames=10 + index, size=64) for index in range(count))]


def add_state_and_episode_stats(root) -> None:
    """What LeRobot's own datasets hold and our writer does not: a vector column; and per-episode statistics that
    show whether they were kept or recomputed."""
    table = pq.read_table(root / DATA)
    state = pa.array([[float(index), -float(index)] for index in range(len(table))], pa.list_(pa.float32()))
    table = table.append_column("observation.state", state)
    described = {"info": {"features": {name: {"dtype": "float32", "_type": "Value"} for name in table.column_names}}}
    pq.write_table(table.replace_schema_metadata({b"huggingface": json.dumps(described).encode()}), root / DATA)
    episodes = pq.read_table(root / EPISODES_FILE)
    for feature in (REWARD, "timestamp"):
        for stat in ("min", "max", "mean", "std", "q01"):
            name = f"stats/{feature}/{stat}"
            episodes = episodes.set_column(episodes.column_names.index(name), name,
                                           pa.array([[-1.0]] * len(episodes)))
    pq.write_table(episodes, root / EPISODES_FILE)
    info = json.loads((root / "meta/info.json").read_text())
    info["features"]["observation.state"] = {"dtype": "float32", "shape": [2], "names": None}
    (root / "meta/info.json").write_text(json.dumps(info, indent=2))


def run_cli(*argv) -> tuple[int, str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main([str(arg) for arg in argv])
    return code, out.getvalue()


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    root = tmp_path_factory.mktemp("source") / "dataset"
    write_demos(two_camera_demos(), root, format="lerobot")
    add_state_and_episode_stats(root)
    return root


@pytest.fixture(scope="module")
def model(tmp_path_factory, source):
    """Two networks (the fold networks), trained on the dataset's first camera."""
    folder = tmp_path_factory.mktemp("model") / "fcn"
    fit("fcn", read_demos(source), image_size=64, width=8, epochs=1, folds=2, precision="fp32",
        progress=False).save(folder)
    return folder


@pytest.fixture(scope="module")
def relabelled(tmp_path_factory, source, model):
    """The source relabelled in this process by the command line; its folder, what it printed, the source before."""
    before = file_digests(source)
    out = tmp_path_factory.mktemp("relabelled") / "copy"
    code, printed = run_cli("relabel", model, source, "--out", out, "--no-progress")
    assert code == 0
    return out, printed, before


def data_table(root):
    return pq.read_table(root / DATA)


def test_the_copy_holds_the_classifiers_numbers_as_our_reader_reads_them(relabelled, model, source):
    out, printed, before = relabelled
    classifier = load(model)
    table, seen = data_table(out), 0
    for demo in read_demos(out, labels="next.success"):
        rows = table.filter(pc.equal(table["episode_index"], demo.metadata["episode_index"]))
        assert rows["frame_index"].to_pylist() == list(range(len(demo)))  # the writer's rows, in frame order
        probability = classifier.predict_proba(demo)
        np.testing.assert_allclose(rows[PROBABILITY].to_numpy(), probability, atol=1e-6)
        np.testing.assert_allclose(rows[UNCERTAINTY].to_numpy(), classifier.predict_uncertainty(demo), atol=1e-6)
        np.testing.assert_array_equal(demo.success, probability >= classifier.threshold)
        np.testing.assert_array_equal(rows[REWARD].to_numpy(), (probability >= classifier.threshold).astype(np.float32))
        seen += len(demo)
    assert seen == len(table) == sum(10 + index for index in range(EPISODES))
    assert "replacing next.reward, next.success; adding complementary_info.success_probability, " \
           "complementary_info.success_uncertainty" in printed
    assert f"relabelled {EPISODES} episodes, {seen} frames ({EPISODES} scored now, 0 by an earlier run)" in printed
    assert "leave it out of an upload (huggingface_hub.upload_folder(..., ignore_patterns=['.tasksuccess.json'])" \
           in printed
    assert file_digests(source) == before  # the source is only read


def test_the_metadata_describes_the_new_columns(relabelled):
    out, _, _ = relabelled
    table = data_table(out)
    features = json.loads((out / "meta/info.json").read_text())["features"]
    assert {name: features[name]["dtype"] for name in (REWARD, SUCCESS, PROBABILITY, UNCERTAINTY)} == {
        REWARD: "float32", SUCCESS: "bool", PROBABILITY: "float32", UNCERTAINTY: "float32"}
    assert table.schema.field(SUCCESS).type == pa.bool_() and table.schema.field(PROBABILITY).type == pa.float32()
    described = json.loads(table.schema.metadata[b"huggingface"])["info"]["features"]  # as `datasets` reads them
    assert described[SUCCESS] == {"dtype": "bool", "_type": "Value"} and described[UNCERTAINTY]["dtype"] == "float32"
    assert described["timestamp"] == {"dtype": "float32", "_type": "Value"}
    stats = json.loads((out / "meta/stats.json").read_text())
    probability = table[PROBABILITY].to_numpy().astype(np.float64)
    assert stats[PROBABILITY]["count"] == [len(table)]
    np.testing.assert_allclose([stats[PROBABILITY][key][0] for key in ("min", "max", "mean", "std")],
                               [probability.min(), probability.max(), probability.mean(), probability.std()])
    per_episode = [feature_statistics(table.filter(pc.equal(table["episode_index"], index))[PROBABILITY].to_numpy(),
                                      QUANTILES) for index in range(EPISODES)]
    assert stats[PROBABILITY]["q50"] == pytest.approx(aggregate_statistics(per_episode)["q50"])  # as LeRobot's
    episodes = pq.read_table(out / EPISODES_FILE)
    for row, index in enumerate(episodes["episode_index"].to_pylist()):
        rewards = table.filter(pc.equal(table["episode_index"], index))[REWARD].to_numpy().astype(np.float64)
        assert episodes[f"stats/{REWARD}/mean"][row].as_py() == pytest.approx([rewards.mean()])
        assert episodes[f"stats/{PROBABILITY}/count"][row].as_py() == [len(rewards)]
        assert episodes["stats/timestamp/mean"][row].as_py() == [-1.0]  # another feature's statistics kept


def test_every_other_column_and_file_is_untouched(relabelled, source):
    out, _, _ = relabelled
    copied, original = file_digests(out), file_digests(source)
    assert {name: original[name] for name in original if name not in REWRITTEN} == \
           {name: copied[name] for name in original if name not in REWRITTEN}  # videos, tasks: byte for byte
    old, new = data_table(source), data_table(out)
    kept = [name for name in old.column_names if name not in (REWARD, SUCCESS)]
    assert new.column_names == old.column_names + [PROBABILITY, UNCERTAINTY]  # replaced ones in their place
    assert new.select(kept).equals(old.select(kept)) and [new.schema.field(name) for name in kept] == \
           [old.schema.field(name) for name in kept]
    old_episodes, new_episodes = pq.read_table(source / EPISODES_FILE), pq.read_table(out / EPISODES_FILE)
    others = [name for name in old_episodes.column_names
              if not name.startswith((f"stats/{REWARD}/", f"stats/{SUCCESS}/"))]  # the rewritten columns' stats
    assert new_episodes.select(others).equals(old_episodes.select(others))
    old_info, new_info = (json.loads((root / "meta/info.json").read_text()) for root in (source, out))
    assert {key: value for key, value in new_info.items() if key != "features"} == \
           {key: value for key, value in old_info.items() if key != "features"}


def test_a_v21_dataset_gives_a_v21_copy(tmp_path, model):
    write_v21(tmp_path / "v21", two_camera_demos(3))
    before = file_digests(tmp_path / "v21")
    done = relabel_lerobot(model, tmp_path / "v21", tmp_path / "copy", reward="probability", progress=False,
                           log=lambda line: None)
    assert done.replaced == [REWARD] and done.added == [SUCCESS, PROBABILITY, UNCERTAINTY]
    out, classifier = tmp_path / "copy", load(model)
    assert json.loads((out / "meta/info.json").read_text())["codebase_version"] == "v2.1"
    for demo in read_demos(out, labels="next.success"):
        index = demo.metadata["episode_index"]
        table = pq.read_table(out / f"data/chunk-000/episode_{index:06d}.parquet")
        probability = classifier.predict_proba(demo)
        np.testing.assert_allclose(table[PROBABILITY].to_numpy(), probability, atol=1e-6)
        np.testing.assert_allclose(table[REWARD].to_numpy(), probability, atol=1e-6)  # reward="probability"
        np.testing.assert_array_equal(demo.success, probability >= classifier.threshold)
    copied = file_digests(out)
    assert all(copied[name] == before[name] for name in before if name.endswith(".mp4") or "tasks" in name)
    stats = [json.loads(line)["stats"] for line in (out / "meta/episodes_stats.jsonl").read_text().splitlines()]
    assert [entry[SUCCESS]["count"] for entry in stats] == [[10], [11], [12]]
    assert stats[0]["timestamp"]["mean"] == [0.5]  # another feature's kept
    assert file_digests(tmp_path / "v21") == before


def test_it_refuses_to_write_over_the_source_or_a_folder_it_did_not_make(tmp_path, relabelled, source, model):
    out, _, before = relabelled
    for target, message in ((source, "is the dataset"), (source / "inside", "is the dataset"),
                            (source.parent, "holds the dataset")):
        with pytest.raises(DataError, match=message):
            relabel_lerobot(model, source, target, progress=False)
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("mine")
    with pytest.raises(DataError, match="did not write"):
        relabel_lerobot(model, source, tmp_path / "mine", overwrite=True, progress=False)
    with pytest.raises(DataError, match="pass --overwrite"):
        relabel_lerobot(model, source, out, progress=False)
    written = file_digests(out)
    code, printed = run_cli("relabel", model, source, "--out", out, "--overwrite", "--no-progress")
    assert code == 0 and "copy written to" in printed and file_digests(out) == written  # replaced when asked, the same
    with pytest.raises(DataError, match="not a LeRobotDataset"):
        relabel_lerobot(model, tmp_path / "mine", tmp_path / "elsewhere", progress=False)
    assert file_digests(source) == before and (tmp_path / "mine" / "notes.txt").read_text() == "mine"
    assert not (source / "inside").exists() and not list(source.parent.glob(".*relabel-work"))
    code, _ = run_cli("relabel", model, source, "--out", tmp_path / "side", "--camera", "observation.images.side")
    assert code == 1 and not (tmp_path / "side").exists()

    other = tmp_path / "other-camera"  # a model that learned from a camera this dataset does not have
    description = json.loads((model / "model.json").read_text())
    description["training"]["data"].update(cameras=["main"], reading=None)
    other.mkdir()
    for name in ("model.safetensors",):
        (other / name).write_bytes((model / name).read_bytes())
    (other / "model.json").write_text(json.dumps(description))
    with pytest.raises(DataError, match=r"info.json: the model learned from 'main'.*pass --camera"):
        relabel_lerobot(other, source, tmp_path / "unknown-camera", progress=False)
    with pytest.warns(DataWarning, match=f"scoring camera '{WRIST}', but fcn learned from 'main'") as warned:
        relabel_lerobot(other, source, tmp_path / "wrist", camera=WRIST, progress=False, log=lambda line: None)
    assert len(warned) == 1  # once, not once per episode


def test_local_processes_give_the_numbers_of_one(tmp_path, relabelled, source, model):
    out, _, _ = relabelled
    relabel_lerobot(model, source, tmp_path / "workers", workers=2, progress=False, log=lambda line: None)
    assert data_table(tmp_path / "workers").equals(data_table(out))
    assert file_digests(tmp_path / "workers") == file_digests(out)


@pytest.mark.slow
@pytest.mark.ray
def test_ray_tasks_give_the_numbers_of_one(tmp_path, relabelled, source, model):
    ray = pytest.importorskip("ray")
    out, _, _ = relabelled
    ray.init(num_cpus=2, log_to_driver=False, include_dashboard=False)
    try:
        relabel_lerobot(model, source, tmp_path / "ray", ray_address="auto", progress=False, log=lambda line: None)
    finally:
        ray.shutdown()
    assert file_digests(tmp_path / "ray") == file_digests(out)


SCORES_THEN_HANGS = """
import sys, time
import tasksuccess.reward.relabel_scoring as scoring
original, calls = scoring.episode_scores, []
def scores_then_hangs(classifier, demo):
    calls.append(demo.name)
    if len(calls) > int(sys.argv[1]):
        time.sleep(600)  # killed here
    return original(classifier, demo)
scoring.episode_scores = scores_then_hangs
from tasksuccess.cli import main
sys.exit(main(sys.argv[2:]))
"""


def counted_scores(monkeypatch, fail_after: int | None = None) -> list[str]:
    """The demos scored in this process from now on; with `fail_after`, scoring fails after that many."""
    calls = []

    def counting(classifier, demo):
        if fail_after is not None and len(calls) == fail_after:
            raise RuntimeError("stopped")
        calls.append(demo.name)
        return EPISODE_SCORES(classifier, demo)

    monkeypatch.setattr(scoring, "episode_scores", counting)
    return calls


def test_a_killed_run_resumes_without_scoring_its_finished_episodes_again(tmp_path, relabelled, source, model,
                                                                          monkeypatch):
    out, work, finished = tmp_path / "copy", tmp_path / ".copy.relabel-work", 2
    command = ["relabel", str(model), str(source), "--out", str(out), "--no-progress"]
    process = subprocess.Popen([sys.executable, "-c", SCORES_THEN_HANGS, str(finished), *command],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while len(list(work.glob("episode_*.npz"))) < finished and time.monotonic() < deadline:
        assert process.poll() is None, process.stderr.read()
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    kept = {path.name: (path.stat().st_ino, path.stat().st_mtime_ns) for path in work.glob("episode_*.npz")}
    assert sorted(kept) == ["episode_000000.npz", "episode_000001.npz"] and not out.exists()

    scored, seen = counted_scores(monkeypatch), {}
    remove = ScoreCache.remove

    def remove_after_looking(cache):
        seen.update({path.name: (path.stat().st_ino, path.stat().st_mtime_ns) for path in work.glob("*.npz")})
        remove(cache)

    monkeypatch.setattr(ScoreCache, "remove", remove_after_looking)
    code, printed = run_cli(*command)
    assert code == 0 and f"{EPISODES} episodes: {finished} scored before, {EPISODES - finished} to score" in printed
    assert scored == [f"episode_{index:06d}" for index in range(finished, EPISODES)]
    assert len(seen) == EPISODES and {name: seen[name] for name in kept} == kept  # the killed run's, not rewritten
    assert data_table(out).equals(data_table(relabelled[0])) and not work.exists()


def test_a_rerun_with_another_model_discards_the_stale_scores_and_another_reward_reuses_them(tmp_path, relabelled,
                                                                                             model, monkeypatch):
    copy, _, _ = relabelled  # relabelled again: it has the spread column that one network cannot fill
    classifier = load(model, backend="torch")
    single = tmp_path / "single"
    SuccessClassifier(classifier.networks[:1], classifier.model_name, classifier.preprocessing,
                      thresholds=classifier.thresholds, calibration=classifier.calibration,
                      training=classifier.training, model_config=classifier.model_config).save(single)
    out, lines = tmp_path / "again", []
    counted_scores(monkeypatch, fail_after=2)
    with pytest.raises(RuntimeError, match="stopped"):
        relabel_lerobot(model, copy, out, progress=False, log=lines.append)
    scored = counted_scores(monkeypatch)
    done = relabel_lerobot(single, copy, out, progress=False, log=lines.append)
    assert "discarded 2 episode score(s) an earlier run made with another model, dataset or settings" in lines
    assert done.scored == EPISODES and done.reused == 0 and len(scored) == EPISODES
    assert ("replacing next.reward, next.success, complementary_info.success_probability; removing "
                             "complementary_info.success_uncertainty (one network has no spread)") in lines
    table = data_table(out)
    assert UNCERTAINTY not in table.column_names
    assert UNCERTAINTY not in json.loads((out / "meta/info.json").read_text())["features"]
    assert UNCERTAINTY not in json.loads((out / "meta/stats.json").read_text())

    rewarded = tmp_path / "rewarded"
    counted_scores(monkeypatch, fail_after=2)
    with pytest.raises(RuntimeError, match="stopped"):
        relabel_lerobot(single, copy, rewarded, progress=False, log=lines.append)
    scored = counted_scores(monkeypatch)
    done = relabel_lerobot(single, copy, rewarded, reward="probability", success_reward=2.0, progress=False,
                           log=lines.append)
    assert done.reused == 2 and len(scored) == EPISODES - 2  # P(success) does not depend on the reward
    rewards = data_table(rewarded)
    np.testing.assert_allclose(rewards[REWARD].to_numpy(), 2 * table[PROBABILITY].to_numpy(), rtol=1e-6)


def test_a_progress_reward_writes_the_progress_column_and_our_lerobot_reader_reads_the_copy(tmp_path, source, model):
    timed = tmp_path / "t-fcn"
    fit("t-fcn", read_demos(source), image_size=64, width=4, trunk="paper", epochs=1, precision="fp32",
        progress=False).save(timed)
    out, lines = tmp_path / "progress", []
    code, printed = run_cli("relabel", timed, source, "--out", out, "--reward", "progress", "--no-progress")
    assert code == 0 and "adding complementary_info.success_probability, complementary_info.success_uncertainty, " \
                         "complementary_info.progress" in printed
    assert "next.reward: progress with success_reward 1" in printed
    classifier, table, seen = load(timed), data_table(out), 0
    for demo in read_demos(out, labels="next.success"):  # the copy, read back as a LeRobotDataset
        rows = table.filter(pc.equal(table["episode_index"], demo.metadata["episode_index"]))
        progress, probability = classifier.predict_progress(demo), classifier.predict_proba(demo)
        np.testing.assert_allclose(rows[PROGRESS].to_numpy(), progress, atol=1e-6)
        called = probability >= classifier.threshold
        np.testing.assert_allclose(rows[REWARD].to_numpy(), np.where(called, 1.0, progress), atol=1e-6)  # to 1
        np.testing.assert_array_equal(demo.success, probability >= classifier.threshold)
        seen += len(demo)
    assert seen == len(table) and table.schema.field(PROGRESS).type == pa.float32()
    assert json.loads((out / "meta/info.json").read_text())["features"][PROGRESS]["dtype"] == "float32"
    assert json.loads(table.schema.metadata[b"huggingface"])["info"]["features"][PROGRESS]["dtype"] == "float32"
    assert json.loads((out / "meta/stats.json").read_text())[PROGRESS]["count"] == [len(table)]

    with pytest.raises(ConfigError, match="fcn has no timing path, so it gives no progress"):
        relabel_lerobot(model, out, tmp_path / "refused", reward="progress", progress=False, log=lines.append)
    assert nothing_written(tmp_path / "refused")
    relabel_lerobot(model, out, tmp_path / "again", progress=False, log=lines.append)  # P(success) only
    assert PROGRESS not in data_table(tmp_path / "again").column_names
    assert ("replacing next.reward, next.success, complementary_info.success_probability, "
            "complementary_info.success_uncertainty; removing complementary_info.progress (the model has no timing "
            "path)") in lines


# ---- what relabel trusts and refuses (issue 36) ---------------------------------------------------


def copy_of(source, tmp_path, name: str = "dataset"):
    shutil.copytree(source, tmp_path / name, symlinks=True)
    return tmp_path / name


def nothing_written(out) -> bool:
    return not out.exists() and not list(out.parent.glob(f".{out.name}.*"))


def outside_file(root, tmp_path):
    (tmp_path / "outside.txt").write_text("private")
    (root / "README.md").symlink_to(tmp_path / "outside.txt")
    return root / "README.md"


def system_file(root, tmp_path):
    (root / "meta/notes.txt").symlink_to("/etc/hostname")
    return root / "meta/notes.txt"


def outside_folder(root, tmp_path):
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "elsewhere" / "private.txt").write_text("private")
    (root / "extra").symlink_to(tmp_path / "elsewhere", target_is_directory=True)
    return root / "extra"


def link_loop(root, tmp_path):
    (root / "meta/a").symlink_to("b")
    (root / "meta/b").symlink_to("a")
    return root / "meta/a"


def folder_loop(root, tmp_path):
    (root / "meta/again").symlink_to("..", target_is_directory=True)
    return root / "meta/again"


@pytest.mark.parametrize("plant", [outside_file, system_file, outside_folder, link_loop, folder_loop])
def test_a_link_that_leaves_the_dataset_is_refused_and_nothing_is_written(tmp_path, source, model, plant):
    root = copy_of(source, tmp_path)
    link = plant(root, tmp_path)
    out = tmp_path / "copy"
    with pytest.raises(DataError, match=f"{link}: is a link") as refused:
        relabel_lerobot(model, root, out, progress=False, log=lambda line: None)
    assert os.readlink(link) in str(refused.value) and "\n" not in str(refused.value)
    assert nothing_written(out)


def hub_snapshot(source, tmp_path):
    """The dataset as the Hugging Face cache keeps it: every file of a snapshot a relative link into ../../blobs/."""
    repo = tmp_path / "hub" / "datasets--lab--square"
    snapshot, blobs = repo / "snapshots" / "0123abcd", repo / "blobs"
    blobs.mkdir(parents=True)
    for path in sorted(source.rglob("*")):
        if path.is_file() and path.name != ".tasksuccess.json":
            blob = blobs / hashlib.sha256(path.read_bytes()).hexdigest()
            blob.write_bytes(path.read_bytes())
            link = snapshot / path.relative_to(source)
            link.parent.mkdir(parents=True, exist_ok=True)
            link.symlink_to(os.path.relpath(blob, link.parent))
    return snapshot


def test_a_hugging_face_cache_snapshot_is_copied_through_its_links(tmp_path, source, model, relabelled):
    snapshot = hub_snapshot(source, tmp_path)
    out = tmp_path / "copy"
    relabel_lerobot(model, snapshot, out, progress=False, log=lambda line: None)
    assert not any(path.is_symlink() for path in out.rglob("*"))
    assert file_digests(out) == file_digests(relabelled[0])


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf"), "2", True])
def test_a_success_reward_that_is_not_a_finite_number_is_refused(tmp_path, source, model, value):
    with pytest.raises(ConfigError, match=r"success_reward \(--success-reward\) must be a finite number"):
        relabel_lerobot(model, source, tmp_path / "copy", success_reward=value, progress=False)
    assert nothing_written(tmp_path / "copy")


def test_a_full_disk_during_the_copy_is_one_line_naming_the_destination(tmp_path, source, model, monkeypatch):
    copy_file = shutil.copyfile

    def disk_full_for_the_tasks(source_path, target, *args, **kwargs):
        if str(target).endswith("tasks.parquet"):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return copy_file(source_path, target, *args, **kwargs)

    monkeypatch.setattr(shutil, "copyfile", disk_full_for_the_tasks)
    out = tmp_path / "copy"
    with pytest.raises(DataError, match=f"{out}: no space left on device"):
        relabel_lerobot(model, source, out, progress=False, log=lambda line: None)
    assert not out.exists() and not list(tmp_path.glob(".copy.partial-*"))


def closed_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_a_ray_address_nothing_answers_at_is_one_line_within_seconds(tmp_path, source, model):
    address, started = f"127.0.0.1:{closed_port()}", time.monotonic()
    with pytest.raises(ConfigError, match=f"--ray {address}: cannot connect to Ray at {address}"):
        relabel_lerobot(model, source, tmp_path / "copy", ray_address=address, progress=False)
    assert time.monotonic() - started < 10 and nothing_written(tmp_path / "copy")


@contextlib.contextmanager
def umask(mask: int):
    previous = os.umask(mask)
    try:
        yield
    finally:
        os.umask(previous)


def test_copied_files_and_folders_follow_the_umask_as_fresh_writes_do(tmp_path, source, model):
    root = copy_of(source, tmp_path)
    (root / "README.md").write_text("mine")
    (root / "README.md").chmod(0o600)
    (root / "tools").mkdir(mode=0o700)
    (root / "tools" / "run.sh").write_text("#!/bin/sh\n")
    (root / "tools" / "run.sh").chmod(0o700)
    with umask(0o002):
        relabel_lerobot(model, root, tmp_path / "copy", progress=False, log=lambda line: None)
    modes = {str(path.relative_to(tmp_path / "copy")): path.stat().st_mode & 0o777
             for path in [tmp_path / "copy", *(tmp_path / "copy").rglob("*")]}
    assert modes.pop("tools/run.sh") == 0o775
    assert {mode for name, mode in modes.items() if (tmp_path / "copy" / name).is_dir()} == {0o775}
    assert {mode for name, mode in modes.items() if (tmp_path / "copy" / name).is_file()} == {0o664}


HANGS_IN_THE_COPY = """
import sys, time
import tasksuccess.reward.relabel as relabel
copy = relabel.write_copy
def copies_then_hangs(layout, staging, *args):
    copy(layout, staging, *args)
    (staging / "copied").touch()
    time.sleep(600)  # killed here
relabel.write_copy = copies_then_hangs
from tasksuccess.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_a_later_run_removes_the_staging_folder_of_a_killed_one_and_only_that(tmp_path, source, model, relabelled,
                                                                             monkeypatch):
    out = tmp_path / "copy"
    foreign = tmp_path / ".copy.partial-someone-elses"
    foreign.mkdir()
    command = ["relabel", str(model), str(source), "--out", str(out), "--no-progress"]
    process = subprocess.Popen([sys.executable, "-c", HANGS_IN_THE_COPY, *command], stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".copy.partial-*/copied")) and time.monotonic() < deadline:
        assert process.poll() is None, process.stderr.read()
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    killed = [path.parent for path in tmp_path.glob(".copy.partial-*/copied")]
    assert len(killed) == 1 and (killed[0] / DATA).is_file()
    relabel_lerobot(model, source, out, progress=False, log=lambda line: None)
    assert not killed[0].exists() and foreign.is_dir() and file_digests(out) == file_digests(relabelled[0])


def test_a_failed_run_leaves_no_empty_work_folder(tmp_path, source, model, monkeypatch):
    counted_scores(monkeypatch, fail_after=0)
    with pytest.raises(RuntimeError, match="stopped"):
        relabel_lerobot(model, source, tmp_path / "copy", progress=False, log=lambda line: None)
    assert nothing_written(tmp_path / "copy")


def test_a_one_camera_model_refuses_every_camera_and_names_them(tmp_path, source, model):
    for camera in ("all", f"{FRONT},{WRIST}"):
        with pytest.raises(DataError, match=f"--camera {camera}: fcn scores one camera; choose one of: {FRONT}, "
                                            f"{WRIST}"):
            relabel_lerobot(model, source, tmp_path / "copy", camera=camera, progress=False)
    assert nothing_written(tmp_path / "copy")


def test_a_one_camera_dataset_is_scored_with_its_camera_and_a_warning(tmp_path, model):
    root = tmp_path / "one-camera"
    write_demos([square_demo(index, frames=8, size=64) for index in range(2)], root, format="lerobot")
    (camera,) = [name for name, feature in json.loads((root / "meta/info.json").read_text())["features"].items()
                 if feature["dtype"] == "video"]
    other = tmp_path / "other-camera"  # a model that learned from a camera (a folder's) this dataset does not have
    shutil.copytree(model, other)
    description = json.loads((other / "model.json").read_text())
    description["training"]["data"].update(cameras=["main"], reading=None)
    (other / "model.json").write_text(json.dumps(description))
    with pytest.warns(DataWarning, match=f"scoring camera '{camera}', but fcn learned from 'main'") as warned:
        done = relabel_lerobot(other, root, tmp_path / "copy", progress=False, log=lambda line: None)
    assert len(warned) == 1 and done.episodes == 2


def test_the_statistics_columns_keep_their_types_and_lerobots(relabelled, source):
    out, _, _ = relabelled
    old, new = pq.read_table(source / EPISODES_FILE).schema, pq.read_table(out / EPISODES_FILE).schema
    assert {name: new.field(name).type for name in old.names if name.startswith("stats/")} == \
           {name: old.field(name).type for name in old.names if name.startswith("stats/")}
    assert new.field(f"stats/{SUCCESS}/min").type == pa.list_(pa.bool_())  # as LeRobot writes a bool feature's
    assert new.field(f"stats/{SUCCESS}/max").type == pa.list_(pa.bool_())
    assert new.field(f"stats/{SUCCESS}/mean").type == pa.list_(pa.float64())
    assert new.field(f"stats/{PROBABILITY}/min").type == pa.list_(pa.float64())
    assert new.field(f"stats/{PROBABILITY}/count").type == pa.list_(pa.int64())
    stats = json.loads((out / "meta/stats.json").read_text())
    assert isinstance(stats[SUCCESS]["min"][0], bool) and isinstance(stats[SUCCESS]["mean"][0], float)


def test_quantiles_are_estimated_as_lerobot_estimates_them():
    found = feature_statistics(np.arange(100, dtype=np.float32), ["q01", "q50"])
    assert found["q01"] == pytest.approx([0.0], abs=1e-6)  # np.quantile: 0.99; LeRobot's histogram: the first edge
    assert found["q50"] == pytest.approx([49.0], abs=0.03)  # np.quantile: 49.5
    assert found["count"] == [100] and found["min"] == [0.0] and found["std"] == pytest.approx([np.arange(100).std()])
    one = feature_statistics(np.array([True]), ["q01"])
    assert one == {"min": [True], "max": [True], "mean": [1.0], "std": [0.0], "count": [1], "q01": [1.0]}


def test_a_link_to_a_file_inside_the_dataset_is_copied_as_that_file(tmp_path, source, model):
    root = copy_of(source, tmp_path)
    (root / "meta/info-again.json").symlink_to("info.json")
    relabel_lerobot(model, root, tmp_path / "copy", progress=False, log=lambda line: None)
    copied = tmp_path / "copy" / "meta/info-again.json"
    assert not copied.is_symlink() and copied.read_bytes() == (source / "meta/info.json").read_bytes()


@pytest.mark.parametrize("name, content, words", [
    ("meta/stats.json", "[]", "meta/stats.json: holds list where a JSON object of statistics belongs"),
    ("meta/stats.json", "{", "meta/stats.json: not readable as JSON"),
])
def test_statistics_that_are_not_json_objects_are_named_before_any_scoring(tmp_path, source, model, monkeypatch,
                                                                            name, content, words):
    root = copy_of(source, tmp_path)
    (root / name).write_text(content)
    scored = counted_scores(monkeypatch)
    with pytest.raises(DataError, match=words):
        relabel_lerobot(model, root, tmp_path / "copy", progress=False, log=lambda line: None)
    assert scored == [] and nothing_written(tmp_path / "copy")


def test_v21_episode_statistics_lines_are_checked_before_any_scoring(tmp_path, model, monkeypatch):
    write_v21(tmp_path / "v21", two_camera_demos(2))
    (tmp_path / "v21/meta/episodes_stats.jsonl").write_text('{"episode_index": 0, "stats": {}}\n{"stats": []}\n')
    scored = counted_scores(monkeypatch)
    with pytest.raises(DataError, match="episodes_stats.jsonl line 2: needs a whole-number episode_index"):
        relabel_lerobot(model, tmp_path / "v21", tmp_path / "copy", progress=False, log=lambda line: None)
    assert scored == [] and nothing_written(tmp_path / "copy")


def test_a_fifo_in_the_dataset_is_refused_rather_than_copied(tmp_path, source, model):
    root = copy_of(source, tmp_path)
    os.mkfifo(root / "meta/pipe")
    with pytest.raises(DataError, match=f"{root / 'meta/pipe'}: is not a regular file"):
        relabel_lerobot(model, root, tmp_path / "copy", progress=False, log=lambda line: None)
    assert nothing_written(tmp_path / "copy")
