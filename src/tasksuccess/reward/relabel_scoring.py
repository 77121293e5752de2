"""Scoring a dataset's episodes for a relabel: in this process, in local processes, or as Ray tasks.

Every way runs `score_episodes`: episodes read by our LeRobot reader with the
same options, at the model's input size, scored by the same model with the same
backend, precision and threads; so the numbers do not depend on where they were
computed. Episodes are handed out in tasks of a few that share a data file (a task
reads that file once), small enough that every worker gets several.

On Ray no shared disk is assumed. The model folder goes into the object store
once (a tar archive, unpacked and loaded once per worker process), the dataset's
meta/ files once, and each data or video file once, when the first task that needs
it is submitted; this side lets go of a file once no task still to submit needs it,
and keeps at most two tasks per core in flight, so it never holds the whole
dataset in memory. Encoded files travel, not decoded frames (tens of times larger),
so decoding happens on the nodes too. A task writes its files into a scratch
folder, reads its episodes there and sends back only the numbers per frame.
"""

from __future__ import annotations

import math
import socket
import tempfile
from collections import Counter, deque
from collections.abc import Iterator
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from tasksuccess.compute.archives import pack, unpack
from tasksuccess.compute.pools import Processes
from tasksuccess.compute.ray_session import ray_module, ray_session
from tasksuccess.decision.decoders import registered_decoder
from tasksuccess.core.errors import ConfigError
from tasksuccess.reward.relabel_copy import Layout

MAX_EPISODES_PER_TASK = 16
TASKS_PER_WORKER = 4
TASKS_IN_FLIGHT_PER_CORE = 2
RAY_CONNECT_TIMEOUT_S = 3.0


@dataclass(frozen=True)
class EpisodeScores:
    """What a relabel keeps of a scored episode, per frame: all the copy's columns derive from it."""

    probability: np.ndarray  # float32, P(success) as predict_proba gives it
    uncertainty: np.ndarray | None  # float32, the members' spread as predict_uncertainty gives it; None: one network
    progress: np.ndarray | None  # float32, as predict_progress gives it; None: no timing path


Scored = tuple[int, EpisodeScores]  # episode index, its scores


@dataclass(frozen=True)
class ScoringJob:
    """What every worker needs to score episodes as this process would."""

    model: str  # the model folder
    model_key: str  # the digest of its files
    dataset: str
    reading: dict  # the LeRobot reader's options
    backend: str
    precision: str | None
    threads: int | None


def episode_scores(classifier, demo) -> EpisodeScores:
    """P(success) per frame as `predict_proba` gives it, the members' spread as `predict_uncertainty` does, and the
    progress as `predict_progress` does, from one pass of the networks where calling each would run them again."""
    single_camera = classifier.model_config.camera_names() is None  # its camera was settled once, for every episode
    scores = classifier.member_scores(demo.frames if single_camera else demo)
    members, progress = scores.probabilities, scores.progress
    decoder, state = registered_decoder(classifier.decoder), classifier.decoder_states.get(classifier.decoder)
    decoder.check_usable(state)
    return EpisodeScores(decoder.episode(members.mean(axis=0), state).astype(np.float32),
                         members.std(axis=0).astype(np.float32) if len(members) > 1 else None,
                         None if progress is None else progress.astype(np.float32))


def score_episodes(classifier, dataset: Path, episodes: list[int], reading: dict) -> Iterator[Scored]:
    """Each of `episodes` read from `dataset` with the reader options `reading`, and scored, one at a time."""
    from tasksuccess.demos import read_demos

    demos = read_demos(dataset, format="lerobot", lazy=True, image_size=classifier.preprocessing.image_size,
                       episodes=",".join(map(str, episodes)), **reading)
    for demo in demos:
        yield int(demo.metadata["episode_index"]), episode_scores(classifier, demo)


def scored(job: ScoringJob, classifier, layout: Layout, episodes: list[int], workers: int,
           ray_address: str | None) -> Iterator[Scored]:
    """Every episode of `episodes` scored, in the order they finish."""
    if ray_address:
        yield from _on_ray(job, layout, episodes, ray_address)
    elif workers > 1:
        yield from _in_processes(job, _groups(layout, episodes, workers), workers)
    else:
        yield from score_episodes(classifier, Path(job.dataset), episodes, job.reading)


def _groups(layout: Layout, episodes: list[int], parallel: int) -> list[list[int]]:
    """The episodes in tasks: those of one data file together, at most enough per task that each worker gets several."""
    size = max(1, min(MAX_EPISODES_PER_TASK, math.ceil(len(episodes) / (TASKS_PER_WORKER * parallel))))
    wanted, by_file = set(episodes), {}
    for episode in layout.episodes:
        if episode.index in wanted:
            by_file.setdefault(episode.data, []).append(episode.index)
    return [indices[start : start + size] for indices in by_file.values() for start in range(0, len(indices), size)]


# ---- a model loaded once per worker process ------------------------------------------------------------

_LOADED: dict[str, object] = {}  # model key -> classifier, kept by a worker process between its tasks


def _model_here(job: ScoringJob, archive: list | None = None):
    """The job's classifier, loaded in this process once: from its folder, or (Ray) from the archive's object."""
    from tasksuccess.scoring.loading import load

    if job.model_key not in _LOADED:
        _LOADED.clear()
        if archive is None:
            _LOADED[job.model_key] = load(job.model, backend=job.backend, precision=job.precision, threads=job.threads)
        else:
            with tempfile.TemporaryDirectory(prefix="tasksuccess-model-") as folder:
                unpack(ray_module().get(archive[0]), Path(folder))
                _LOADED[job.model_key] = load(folder, backend=job.backend, precision=job.precision, threads=job.threads)
    return _LOADED[job.model_key]


# ---- local processes ---------------------------------------------------------------------------------


def _score_in_process(job: ScoringJob, episodes: list[int]) -> list[Scored]:
    return list(score_episodes(_model_here(job), Path(job.dataset), episodes, job.reading))


def _in_processes(job: ScoringJob, groups: list[list[int]], workers: int) -> Iterator[Scored]:
    with Processes(workers, initializer=_model_here, initargs=(job,), wait_on_error=True) as pool:
        for _, results, error in pool.map(partial(_score_in_process, job), groups):
            if error is not None:
                raise error
            yield from results


# ---- Ray ---------------------------------------------------------------------------------------------


def _score_on_ray(job: ScoringJob, model: list, meta: dict[str, bytes], paths: list[str], episodes: list[int],
                  *contents: bytes) -> list[Scored]:
    """On a Ray node: the task's files in a scratch folder, its episodes read there and scored."""
    with tempfile.TemporaryDirectory(prefix="tasksuccess-relabel-") as scratch:
        root = Path(scratch)
        for name, content in [*meta.items(), *zip(paths, contents)]:
            (root / name).parent.mkdir(parents=True, exist_ok=True)
            (root / name).write_bytes(content)
        return list(score_episodes(_model_here(job, model), root, episodes, job.reading))


def check_ray_address(address: str) -> None:
    """A ConfigError within seconds when nothing answers at a Ray address of the form host:port (or
    ray://host:port), where ray.init would retry for minutes; other forms ("auto") are Ray's to find."""
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        return
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=RAY_CONNECT_TIMEOUT_S).close()
    except OSError as error:
        raise ConfigError(f"--ray {address}: cannot connect to Ray at {host}:{port} ({error.strerror or error}); "
                          "is the cluster running (ray start --head) and the address its head's?") from None


def _on_ray(job: ScoringJob, layout: Layout, episodes: list[int], address: str) -> Iterator[Scored]:
    with ray_session(address) as ray:  # a caller's own Ray session stays theirs
        yield from _ray_tasks(ray, job, layout, episodes)


def _ray_tasks(ray, job: ScoringJob, layout: Layout, episodes: list[int]) -> Iterator[Scored]:
    root, threads = layout.root, job.threads or 1
    cores = max(1, int(ray.cluster_resources().get("CPU", 1)))
    videos = [key for key in layout.cameras(job.reading["camera"]) if layout.info["features"][key]["dtype"] == "video"]
    by_index = {episode.index: episode for episode in layout.episodes}
    queue = deque()
    for group in _groups(layout, episodes, max(1, cores // threads)):
        queue.append((group, sorted({by_index[index].data for index in group}
                                    | {by_index[index].videos[key] for index in group for key in videos})))
    still_needed = Counter(path for _, paths in queue for path in paths)
    stored: dict[str, object] = {}  # file -> its object, while a task still to submit needs it
    remote = ray.remote(num_cpus=threads)(_score_on_ray)
    model = [ray.put(pack(Path(job.model)))]  # in a list, so a worker that has the model loaded does not fetch it
    meta = ray.put({str(path.relative_to(root)): path.read_bytes()
                    for path in sorted((root / "meta").rglob("*")) if path.is_file()})
    running = {}
    while queue or running:
        while queue and len(running) < TASKS_IN_FLIGHT_PER_CORE * cores:
            group, paths = queue.popleft()
            contents = []
            for path in paths:
                if path not in stored:
                    stored[path] = ray.put((root / path).read_bytes())
                contents.append(stored[path])
                still_needed[path] -= 1
                if not still_needed[path]:
                    del stored[path]  # the tasks given it keep it alive until they end
            running[remote.remote(job, model, meta, paths, group, *contents)] = group
        done, _ = ray.wait(list(running), num_returns=1)
        for ref in done:
            del running[ref]
            yield from _result(ray, ref)


def _result(ray, ref) -> list[Scored]:
    """A task's results; a task's own error (a bad file, say) as itself, not wrapped in Ray's traceback."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as error:
        if isinstance(error.cause, Exception):
            raise error.cause from None
        raise
