"""`relabel_lerobot`: a copy of a LeRobotDataset whose rewards and success flags are a trained classifier's.

Per frame the copy holds `next.reward` (the reward `RewardFunction` gives with the
registered shape chosen: binary, probability, log-probability, progress or
progress+success), `next.success` (P(success) at or above the classifier's threshold
for its decoder), `complementary_info.success_probability` (P(success) exactly as
`predict_proba` gives it on the episode our reader reads, with the camera the model
learned from), for a model of several networks `complementary_info.success_uncertainty`
(their spread, as `predict_uncertainty` gives it) and, for a model with a timing path,
`complementary_info.progress` (as `predict_progress` gives it, from the same pass).
One network has no spread, and a model without a timing path no progress, so such a
column is left out (and one left by an earlier relabel removed) rather than filled
with zeros or NaN. Everything else is copied as it is (relabel_copy.py),
in the source's own layout: a v2.1 dataset gives a v2.1 copy, since laying its
videos out as v3.0 would mean re-encoding or remuxing them.

The source is only read. --out must lie outside it and be new, empty, or (with
`overwrite`) a folder tasksuccess wrote. Episodes are scored here, in local
processes or on Ray (relabel_scoring.py), each kept as it finishes
(relabel_cache.py); the copy is assembled from them at the end and renamed into
place, so a killed run, rerun, scores only the episodes it had not finished. The
work folder also names the staging folder the copy is being assembled in, so a
rerun removes the one a killed run left; a run that fails before it scored any
episode removes its work folder on its way out.

The copy holds `.tasksuccess.json`, our manifest (it lets a later relabel replace
the copy with --overwrite). It is not part of the dataset; leave it out of an
upload: `huggingface_hub.upload_folder(..., ignore_patterns=[".tasksuccess.json"])`.
`LeRobotDataset.push_to_hub` would upload it: it passes only `images/` (and
`videos/` without push_videos) as ignore_patterns, and huggingface_hub ignores
only `.git` and `.cache/huggingface` by itself, not hidden files.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tasksuccess.core.errors import ConfigError, DataError, DataWarning
from tasksuccess.core.safe_outputs import check_folder, output_folder, process_alive, write_text_atomically
from tasksuccess.core.progress import progress_bar
from tasksuccess.reward.function import RewardFunction, finite_number, reward_shape
from tasksuccess.reward.relabel_cache import ScoreCache, files_digest
from tasksuccess.reward.relabel_copy import INFO, Column, Layout, read_layout, write_copy
from tasksuccess.reward.relabel_scoring import ScoringJob, check_ray_address, scored

REWARD, SUCCESS = "next.reward", "next.success"
PROBABILITY = "complementary_info.success_probability"
UNCERTAINTY = "complementary_info.success_uncertainty"
PROGRESS = "complementary_info.progress"
STAGING_RECORD = "staging.json"  # in the work folder: the staging folder a run is assembling the copy in, and its pid


@dataclass(frozen=True)
class Relabelled:
    """What a relabel wrote."""

    out: Path
    episodes: int
    frames: int
    scored: int  # episodes scored in this run
    reused: int  # episodes a killed run with the same model, data and settings had scored
    replaced: list[str]
    added: list[str]
    removed: list[str]


def relabel_lerobot(model: str | Path, dataset: str | Path, out: str | Path, *, reward: str = "binary",
                    success_reward: float = 1.0, camera: str | None = None, workers: int = 1,
                    ray_address: str | None = None, backend: str = "auto", precision: str | None = None,
                    threads: int | None = None, overwrite: bool = False, progress: bool = True,
                    log: Callable[[str], None] | None = None) -> Relabelled:
    """Write a copy of the LeRobotDataset `dataset` at `out`, labelled per frame by the model saved at `model`.

    `camera`: the camera feature(s) to score (default: the one the model learned from). `workers`: local processes;
    `ray_address`: score as Ray tasks on that cluster instead. `threads`: cores each scorer computes on (default:
    the backend's own in this process, the cores shared out between local processes, 1 per Ray task).
    """
    from tasksuccess.scoring.loading import load
    from tasksuccess.demos.formats import find_demos

    log = log or (lambda line: print(line, file=sys.stderr, flush=True))
    dataset, out = Path(dataset), Path(out).absolute()
    reward_shape(reward)  # an unknown one refused before anything is read
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"workers must be a whole number of at least 1, got {workers!r}")
    finite_number("success_reward (--success-reward)", success_reward)
    if ray_address:
        check_ray_address(ray_address)
    _check_paths(dataset, out, overwrite)
    layout = read_layout(dataset)  # every episode's metadata and files checked by the reader, a bad one named
    threads = threads or _default_threads(workers, ray_address)
    classifier = load(model, backend=backend, precision=precision, threads=threads)
    rewards = RewardFunction(classifier, reward, success_reward)  # a progress reward without a timing path: refused
    reading = reading_options(classifier, layout, camera)
    entries = find_demos(dataset, format="lerobot", **reading)  # the chosen camera's files checked too
    columns, removed = _columns(classifier, layout.info["features"])
    replaced = [column.name for column in columns if column.name in layout.info["features"]]
    added = [column.name for column in columns if column.name not in layout.info["features"]]
    log(columns_line(replaced, added, removed))
    key = {"model": files_digest(Path(model), contents=True), "dataset": str(dataset.resolve()),
           "dataset_files": files_digest(dataset, contents=False), "reading": reading, "backend": backend,
           "precision": precision}
    job = ScoringJob(str(Path(model).absolute()), key["model"], str(dataset.absolute()), reading, backend, precision,
                     threads)
    indices = [episode.index for episode in layout.episodes]
    with ScoreCache(out, key) as cache:
        _remove_dead_staging(cache.folder, out)
        if cache.discarded:
            log(f"discarded {cache.discarded} episode score(s) an earlier run made with another model, dataset or "
                "settings")
        done = cache.done() & set(indices)
        pending = [index for index in indices if index not in done]
        where = (f"as Ray tasks on {ray_address}" if ray_address else f"in {workers} local processes" if workers > 1
                 else "in this process")
        log(f"{len(indices)} episodes: {len(done)} scored before, {len(pending)} to score {where}")
        try:
            with progress_bar(total=len(indices), desc="Relabelling", unit="episode", enabled=progress,
                              initial=len(done)) as bar:
                for index, scores in scored(job, classifier, layout, pending, workers, ray_address):
                    cache.save(index, scores)
                    bar.update(1)
        except BaseException:
            if not cache.done():  # nothing a rerun could resume from
                cache.remove()
            raise
        with output_folder(out, "demos", overwrite) as staging:
            write_text_atomically(cache.folder / STAGING_RECORD,
                                  json.dumps({"staging": staging.name, "pid": os.getpid()}) + "\n")
            write_copy(layout, staging, columns, lambda index: _values(cache, rewards, index), removed)
        cache.remove()
    return Relabelled(out, len(indices), sum(entry.frames or 0 for entry in entries), len(pending), len(done),
                      replaced, added, removed)


def _remove_dead_staging(work: Path, out: Path) -> None:
    """The staging folder a killed relabel to `out` left (named in its work folder, which this run now holds locked),
    unless the process that made it still runs."""
    try:
        record = json.loads((work / STAGING_RECORD).read_text(encoding="utf-8"))
        name, pid = str(record["staging"]), int(record["pid"])
    except (OSError, ValueError, KeyError, TypeError):
        return
    if not name.startswith(f".{out.name}.partial-") or "/" in name or process_alive(pid):
        return
    shutil.rmtree(out.parent / name, ignore_errors=True)
    (work / STAGING_RECORD).unlink()


def _columns(classifier, features: dict) -> tuple[list[Column], list[str]]:
    """The columns to write, and those to remove: a spread or a progress left by an earlier relabel, which this model
    cannot give (one network has no spread, a model without a timing path no progress)."""
    columns = [Column(REWARD, "float32"), Column(SUCCESS, "bool"), Column(PROBABILITY, "float32")]
    given = {UNCERTAINTY: len(classifier.networks) > 1, PROGRESS: classifier.has_progress}
    columns += [Column(name, "float32") for name, gives in given.items() if gives]
    return columns, [name for name, gives in given.items() if not gives and name in features]


WHY_REMOVED = {UNCERTAINTY: "one network has no spread", PROGRESS: "the model has no timing path"}


def columns_line(replaced: list[str], added: list[str], removed: list[str]) -> str:
    """"replacing next.reward, next.success; adding complementary_info.success_probability"."""
    parts = [f"{verb} {', '.join(names)}" for verb, names in (("replacing", replaced), ("adding", added),
                                                              ("removing", removed)) if names]
    if removed:
        parts[-1] += f" ({'; '.join(WHY_REMOVED[name] for name in removed)})"
    return "; ".join(parts)


def _check_paths(dataset: Path, out: Path, overwrite: bool) -> None:
    from tasksuccess.demos.lerobot import holds_lerobot

    if not holds_lerobot(dataset):
        raise DataError(f"{dataset}: not a LeRobotDataset (no {INFO}); relabel copies LeRobotDataset v2.1 and v3.0")
    source, target = dataset.resolve(), out.resolve()
    if target == source or target.is_relative_to(source):
        raise DataError(f"{out}: is the dataset {dataset} or inside it; relabel writes a copy, choose an --out "
                        "outside it (nothing was written)")
    if source.is_relative_to(target):
        raise DataError(f"{out}: holds the dataset {dataset}; choose an --out outside it (nothing was written)")
    check_folder(out, "demos", overwrite)


def _default_threads(workers: int, ray_address: str | None) -> int | None:
    from tasksuccess.compute.pools import cores

    if ray_address:
        return 1
    return max(1, cores() // workers) if workers > 1 else None


def reading_options(classifier, layout: Layout, camera: str | None) -> dict:
    """How the model reads the dataset: the camera given, else the one it learned from (its saved reader options, or
    the camera its training demos were read with, or a one-camera dataset's camera); no labels, which the copy
    replaces. One warning, not one per episode, when a single-camera model scores a camera it did not learn from."""
    from tasksuccess.demos.formats import options_like

    reading = options_like(classifier.training.data.reading, layout.root, "lerobot", camera=camera, labels="none")
    trained = classifier.training.data.cameras or []
    if classifier.model_config.camera_names() is not None:
        reading.setdefault("camera", "all")  # a model of several views picks its own among every camera
        return reading
    if camera is not None:
        reading["camera"] = _one_camera(classifier, layout, camera)
    else:
        carried = layout.cameras(reading["camera"]) if "camera" in reading else []  # the camera it was read with
        reading["camera"] = carried[0] if len(carried) == 1 else _trained_camera(classifier, layout, trained)
    if trained and reading["camera"] not in trained:
        warnings.warn(f"{layout.root}: scoring camera {reading['camera']!r}, but {classifier.display_name} learned "
                      f"from {', '.join(map(repr, trained))}", DataWarning, stacklevel=3)
    return reading


def _one_camera(classifier, layout: Layout, camera: str) -> str:
    """The camera a single-camera model scores, of those `camera` names ("all", or names): refused when it names
    several, since the model would score only the first of them without a word."""
    named = layout.cameras(camera)
    if len(named) == 1:
        return named[0]
    raise DataError(f"--camera {camera}: {classifier.display_name} scores one camera; choose one of: "
                    f"{', '.join(layout.cameras('all'))}")


def _trained_camera(classifier, layout: Layout, trained: list[str]) -> str:
    """The camera the model learned from; a dataset of one camera: that one (with a warning when it is another)."""
    available = layout.cameras("all")
    known = [name for name in trained if name in available]
    if len(known) == 1 or not trained or len(available) == 1:
        return known[0] if len(known) == 1 else available[0]
    what = "several of its cameras" if known else "none of its cameras"
    raise DataError(f"{layout.root / INFO}: the model learned from {', '.join(map(repr, trained))}, {what}; its "
                    f"cameras: {', '.join(available)}; pass --camera (camera=...) to choose the one to score")


def _values(cache: ScoreCache, rewards: RewardFunction, index: int) -> dict[str, np.ndarray]:
    """An episode's new columns, from its stored scores: the reward and decision as `RewardFunction` gives them."""
    scores = cache.load(index)
    probability, progress = scores.probability, scores.progress
    frames = [(float(value), None if progress is None else float(progress[frame]))
              for frame, value in enumerate(probability)]
    values = {REWARD: np.array([rewards.reward_of(*frame) for frame in frames], dtype=np.float32),
              SUCCESS: probability >= rewards.threshold, PROBABILITY: probability}
    for name, column in ((UNCERTAINTY, scores.uncertainty), (PROGRESS, progress)):
        if column is not None:
            values[name] = column
    return values
