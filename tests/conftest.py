"""Fixtures the tests share; what they build comes from tests/helpers."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
from helpers.browser import chromium_path
from helpers.demos import square_demo

from tasksuccess.demos.demo import Demo


@pytest.fixture(autouse=True, scope="session")
def compiled_model_cache(tmp_path_factory):
    """Backends that cache compiled models on disk (OpenVINO) write into the test's own folder, not the user's."""
    os.environ["TASKSUCCESS_CACHE"] = str(tmp_path_factory.mktemp("cache"))


def pytest_collection_modifyitems(items):
    """Files that hold a slow test run first: under `make test`'s `--dist loadfile` a long file that
    starts last keeps one worker busy while the other has nothing left to do."""
    for item in items:  # every test on the label page's browser fixture opens Chromium
        if "browser" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.browser)
    slow_files = {item.path for item in items if item.get_closest_marker("slow")}
    items.sort(key=lambda item: item.path not in slow_files)  # stable: each file keeps its own order


@pytest.fixture
def square_demos() -> list[Demo]:
    return [square_demo(index) for index in range(5)]


@pytest.fixture(scope="module")
def five_demos() -> tuple[list[Demo], list[Demo]]:
    """Five synthetic train-condition demos to train on, and five other episodes of that condition to test on."""
    from tasksuccess.demos.synthetic import synthesize

    return synthesize(5, condition="train", seed=0, size=64), synthesize(5, condition="train", seed=100, size=64)


@pytest.fixture(scope="module")
def browser():
    """Headless Chromium driven by Playwright (every test on this fixture is marked browser)."""
    playwright = pytest.importorskip("playwright.sync_api")
    with playwright.sync_playwright() as driver:
        launched = driver.chromium.launch(executable_path=chromium_path(), args=["--no-sandbox", "--disable-gpu"])
        yield launched
        launched.close()


@pytest.fixture
def offline(monkeypatch, tmp_path):
    """No network and no hub cache: any download attempt fails at once."""
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("HF_HOME", str(tmp_path / "hf-home"))

    def refuse(*args, **kwargs):
        raise OSError("network access in a test")

    monkeypatch.setattr(socket, "create_connection", refuse)
    monkeypatch.setattr(socket.socket, "connect", refuse)


# ---- one tiny experiment, shared by tests/experiments -------------------------------------------
# One tiny experiment, run once for the experiment tests: killed after its first cell, then resumed.
#
# 2 models x 1 synthetic task x 2 demo counts at 64x64, width 8, 1 epoch, 2 folds, fp32 (no
# bf16 check): 4 cells. The first run is a real `tasksuccess experiment run`
# process, killed (SIGKILL, its whole process group) once a cell has finished;
# the second, in this process, finishes the rest.

TINY_PLAN = """
[data]
source = "synthetic"
tasks = ["push-block"]
test_demos = 1
target_demos = 1
[grid]
models = ["fcn", "t-fcn"]
demos = [2, 3]
seeds = [0]
image_size = 64
epochs = 1
[options]
folds = 2
precision = "fp32"
width = 8
"""


@dataclass
class TinyExperiment:
    plan_text: str
    plan_path: Path
    out: Path
    before_kill: dict[str, str]  # cell name -> finished_at, of the cells the killed run finished
    partial: Path  # a half-written cell folder, as a kill while a cell is saved leaves one
    resumed: object  # the ExperimentRun of the second run


def records(out: Path) -> dict[str, dict]:
    found = {}
    for path in sorted((out / "cells").glob("*/record.json")):
        if not path.parent.name.startswith("."):  # a cell still being written (.NAME.partial-*) has not finished
            found[path.parent.name] = json.loads(path.read_text())
    return found


@pytest.fixture(scope="session")
def tiny_experiment(tmp_path_factory) -> TinyExperiment:
    from tasksuccess.experiments import load_plan, run_experiment

    root = tmp_path_factory.mktemp("experiment")
    plan_path, out = root / "tiny.toml", root / "out"
    plan_path.write_text(TINY_PLAN)
    command = [sys.executable, "-m", "tasksuccess", "experiment", "run", str(plan_path), "--out", str(out),
               "--workers", "1", "--no-progress"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                               start_new_session=True, env={**os.environ, "OMP_NUM_THREADS": "1"})
    deadline = time.monotonic() + 300
    while not records(out) and time.monotonic() < deadline:
        if process.poll() is not None:
            raise AssertionError(f"the run ended before it was killed: {process.stderr.read()}")
        time.sleep(0.2)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    before_kill = {name: record["finished_at"] for name, record in records(out).items()}
    partial = out / "cells" / ".push-block__t-fcn__demos-3__seed-0.partial-abc123"
    (partial / "model").mkdir(parents=True, exist_ok=True)
    resumed = run_experiment(load_plan(plan_path), out, workers=1, progress=False)
    return TinyExperiment(TINY_PLAN, plan_path, out, before_kill, partial, resumed)


@pytest.fixture(scope="session")
def cell_records():
    """Finished cells' records in an experiment folder, by cell name."""
    return records
