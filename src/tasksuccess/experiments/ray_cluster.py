"""Cells as Ray tasks on an existing Ray cluster (`--ray ADDRESS`; `pip install 'tasksuccess[ray]'`).

The nodes need not share a filesystem with this machine: a task gets its demos
as an archive through Ray's object store, runs the same `run_cell` (or
`record_data`) in a scratch folder with the plan's threads, and sends its folder
back as an archive, which is unpacked here into the experiment folder, completely
or not at all. Each task asks Ray for as many CPUs as the plan's threads per
cell, so Ray packs the cells onto the cluster's cores without oversubscribing.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import replace
from pathlib import Path

from tasksuccess.compute.archives import pack, unpack, unpack_into
from tasksuccess.compute.pools import as_finished
from tasksuccess.compute.ray_session import ray_module, ray_session
from tasksuccess.experiments.cell import RECORD_FILE, CellJob


class RayCluster:
    """The runner's executor on Ray: `map` as the local pools' (compute/pools.py), each job a Ray task."""

    def __init__(self, address: str, threads: int) -> None:
        self.address, self.threads = address, threads

    def __enter__(self):
        self.session = ray_session(self.address, runtime_env={"env_vars": {
            "OMP_NUM_THREADS": str(self.threads), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}})
        ray = self.session.__enter__()
        self.remote = ray.remote(num_cpus=self.threads)(_run_remotely)
        return self

    def __exit__(self, *exc_info) -> None:
        self.session.__exit__(*exc_info)

    def map(self, function, jobs):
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
                unpack_into(archive, Path(job.folder))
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


def _rewrite_record(folder: Path, record: dict) -> None:
    from tasksuccess.evaluation.text_tables import write_json

    write_json(record, folder / RECORD_FILE)
