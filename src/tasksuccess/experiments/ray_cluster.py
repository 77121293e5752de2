"""Cells as Ray tasks on an existing Ray cluster (`--ray ADDRESS`; `pip install 'tasksuccess[ray]'`).

The nodes need not share a filesystem with this machine: a task gets its demos
as an archive through Ray's object store, runs the same `run_cell` (or
`record_data`) in a scratch folder with the plan's threads, and sends its folder
back as an archive, which is unpacked here into the experiment folder, completely
or not at all. Each task asks Ray for as many CPUs as the plan's threads per
cell, so Ray packs the cells onto the cluster's cores without oversubscribing.
"""

from __future__ import annotations

import io
import os
import shutil
import tarfile
import tempfile
from dataclasses import replace
from pathlib import Path

from tasksuccess.errors import ConfigError
from tasksuccess.experiments.cell import RECORD_FILE, CellJob

INSTALL = "pip install 'tasksuccess[ray]'"


def ray_module():
    """Ray, or one line saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ConfigError(f"--ray needs Ray, an optional extra: {INSTALL}") from None
    return ray


class RayCluster:
    def __init__(self, address: str, threads: int) -> None:
        self.address, self.threads = address, threads

    def __enter__(self):
        ray = ray_module()
        self.connected_here = not ray.is_initialized()  # a caller's own Ray session stays theirs
        try:
            ray.init(address=self.address, log_to_driver=False, ignore_reinit_error=True,
                     runtime_env={"env_vars": {"OMP_NUM_THREADS": str(self.threads),
                                               "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}})
        except (ConnectionError, RuntimeError, ValueError) as error:
            raise ConfigError(f"--ray {self.address}: cannot connect to a Ray cluster there ({error})") from None
        self.remote = ray.remote(num_cpus=self.threads)(_run_remotely)
        return self

    def __exit__(self, *exc_info) -> None:
        if self.connected_here:
            ray_module().shutdown()

    def map(self, function, jobs):
        from tasksuccess.experiments.runner import as_finished

        ray = ray_module()
        archives: dict[str, object] = {}  # one copy of each data folder in the object store
        futures = {}
        for job in jobs:
            data = None
            if isinstance(job, CellJob):
                if job.data_folder not in archives:
                    archives[job.data_folder] = ray.put(pack(Path(job.data_folder)))
                data = archives[job.data_folder]
            futures[self.remote.remote(function, job, data).future()] = job
        for job, result, error in as_finished(futures):
            if error is None:
                record, archive = result
                _unpack_into(archive, Path(job.folder))
                if isinstance(job, CellJob):  # the record names this machine's data folder, not the node's scratch
                    record["data"]["folder"] = job.data_folder
                    _rewrite_record(Path(job.folder), record)
                result = record
            yield job, result, error


def _run_remotely(function, job, data_archive: bytes | None):
    """On a Ray node: run the job in a scratch folder and return (its result, its folder as an archive)."""
    with tempfile.TemporaryDirectory(prefix="tasksuccess-ray-") as scratch:
        scratch = Path(scratch)
        if isinstance(job, CellJob):
            unpack(data_archive, scratch / "data")
            job = replace(job, data_folder=str(scratch / "data"), folder=str(scratch / "cell"))
        else:
            job = replace(job, folder=str(scratch / "data"))
        result = function(job)
        return result, pack(Path(job.folder))


def pack(folder: Path) -> bytes:
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w") as archive:
        archive.add(folder, arcname=".")
    return buffer.getvalue()


def unpack(data: bytes, folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    with tarfile.open(fileobj=io.BytesIO(data), mode="r") as archive:
        archive.extractall(folder, filter="data")


def _unpack_into(data: bytes, folder: Path) -> None:
    """Unpack beside `folder`, then swap it in, so an interrupted unpack leaves no half folder."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=folder.parent, prefix=f".{folder.name}.partial-"))
    try:
        unpack(data, staging)
        if folder.exists():
            shutil.rmtree(folder)
        os.replace(staging, folder)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _rewrite_record(folder: Path, record: dict) -> None:
    from tasksuccess.evaluation.report import write_json

    write_json(record, folder / RECORD_FILE)
