"""The grid runner: resuming a killed run, skipping finished cells, changed plans, workers and Ray."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace

import numpy as np
import pytest
import tomllib
import torch

from tasksuccess.core.errors import ConfigError, DataError
from tasksuccess.evaluation.evaluate import EvaluationReport
from tasksuccess.experiments import load_plan, run_experiment
from tasksuccess.experiments.cell import run_cell
from tasksuccess.experiments.plan import plan_from_dict
from tasksuccess.experiments.runner import cell_job


def test_a_killed_run_resumes_and_computes_each_finished_cell_once(tiny_experiment, cell_records):
    before = tiny_experiment.before_kill
    assert 1 <= len(before) < 4, "the first run was killed after its first cell"
    after = cell_records(tiny_experiment.out)
    assert len(after) == 4
    for name, finished_at in before.items():  # not computed again
        assert after[name]["finished_at"] == finished_at
    assert sorted(tiny_experiment.resumed.ran) == sorted(set(after) - set(before))
    assert sorted(tiny_experiment.resumed.skipped) == sorted(before)
    assert not tiny_experiment.partial.exists(), "a half-written cell is cleared before the cells run"
    for name, record in after.items():
        cell = tiny_experiment.out / "cells" / name
        assert (cell / "model" / "model.json").is_file() and (cell / "report" / "metrics.json").is_file()
        assert 0 <= record["metrics"]["accuracy"] <= 1 and record["threshold"]["rule"]


def test_rerunning_a_finished_experiment_computes_nothing(tiny_experiment, cell_records):
    again = run_experiment(load_plan(tiny_experiment.plan_path), tiny_experiment.out, workers=1, progress=False)
    assert again.ran == [] and len(again.skipped) == 4
    assert {record["name"]: record["finished_at"] for record in again.records} == {
        name: record["finished_at"] for name, record in cell_records(tiny_experiment.out).items()}


def test_a_changed_plan_names_the_cells_it_invalidates_and_changes_nothing(tiny_experiment, cell_records):
    changed = plan_from_dict(tomllib.loads(tiny_experiment.plan_text.replace("epochs = 1", "epochs = 2")))
    before = cell_records(tiny_experiment.out)
    with pytest.raises(ConfigError) as error:
        run_experiment(changed, tiny_experiment.out, workers=1, progress=False)
    message = str(error.value)
    assert "the plan changed under 4 finished cell(s)" in message
    assert "push-block__fcn__demos-2__seed-0: options.epochs: 1 -> 2" in message and "--overwrite" in message
    assert cell_records(tiny_experiment.out) == before


def test_a_folder_the_user_owns_is_never_an_experiment_folder(tiny_experiment, tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    with pytest.raises(DataError, match="not an experiment folder of tasksuccess"):
        run_experiment(load_plan(tiny_experiment.plan_path), mine, workers=1, progress=False)
    assert [path.name for path in mine.iterdir()] == ["notes.txt"] and (mine / "notes.txt").read_text() == "mine"


def _fcn_only(tiny_experiment, tmp_path):
    """The tiny plan's fcn cells alone: the same cells, so the same settings and fingerprints."""
    path = tmp_path / "fcn.toml"
    path.write_text(tiny_experiment.plan_text.replace('models = ["fcn", "t-fcn"]', 'models = ["fcn"]'))
    return load_plan(path)


def _assert_same_numbers(cell_records, out, baseline_out, names):
    for name in names:
        ours, theirs = cell_records(out)[name], cell_records(baseline_out)[name]
        assert ours["fingerprint"] == theirs["fingerprint"]
        assert ours["metrics"] == theirs["metrics"] and ours["threshold"] == theirs["threshold"]
        mine = EvaluationReport.load(out / "cells" / name / "report")
        baseline = EvaluationReport.load(baseline_out / "cells" / name / "report")
        for a, b in zip(mine.probabilities, baseline.probabilities, strict=True):
            np.testing.assert_array_equal(a, b)


@pytest.mark.slow
def test_two_worker_processes_give_the_numbers_of_a_serial_run(tiny_experiment, cell_records, tmp_path):
    run = run_experiment(_fcn_only(tiny_experiment, tmp_path), tmp_path / "out", workers=2, progress=False)
    assert sorted(run.ran) == ["push-block__fcn__demos-2__seed-0", "push-block__fcn__demos-3__seed-0"]
    _assert_same_numbers(cell_records, tmp_path / "out", tiny_experiment.out, run.ran)


@pytest.mark.slow
@pytest.mark.ray
def test_ray_tasks_on_a_local_ray_instance_give_the_numbers_of_a_serial_run(tiny_experiment, cell_records, tmp_path):
    ray = pytest.importorskip("ray", reason="Ray is an optional extra: pip install 'tasksuccess[ray]'")
    context = ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        address = context.address_info["gcs_address"]
        run = run_experiment(_fcn_only(tiny_experiment, tmp_path), tmp_path / "out", ray_address=address,
                             progress=False)
    finally:
        ray.shutdown()
    assert len(run.ran) == 2
    _assert_same_numbers(cell_records, tmp_path / "out", tiny_experiment.out, run.ran)
    record = cell_records(tmp_path / "out")[run.ran[0]]
    assert record["data"]["folder"] == str(tmp_path / "out" / "data" / "push-block" / "seed-0")


def test_test_labels_never_reach_training_or_the_threshold(tiny_experiment, cell_records, tmp_path):
    """Invert every test label of a cell's data: the trained model, its threshold and its P(success) stay."""
    plan = load_plan(tiny_experiment.plan_path)
    cell = plan.cells()[0]
    data = tmp_path / "data"
    shutil.copytree(tiny_experiment.out / "data" / "push-block" / "seed-0", data)
    for demo in [path for path in (data / "test").iterdir() if path.is_dir()]:  # a label is the folder a frame is in
        (demo / "Success").rename(demo / "was-success")
        (demo / "Non-success").rename(demo / "Success")
        (demo / "was-success").rename(demo / "Non-success")
    job = cell_job(plan, tiny_experiment.out, cell)
    threads = torch.get_num_threads()
    flipped = run_cell(replace(job, data_folder=str(data), folder=str(tmp_path / "cell")))
    assert torch.get_num_threads() == threads, "a cell run in this process leaves its threads as they were"
    original = cell_records(tiny_experiment.out)[cell.name]
    assert flipped["threshold"] == original["threshold"]
    assert flipped["metrics"]["accuracy"] == pytest.approx(1 - original["metrics"]["accuracy"])
    ours = EvaluationReport.load(tmp_path / "cell" / "report")
    theirs = EvaluationReport.load(tiny_experiment.out / "cells" / cell.name / "report")
    for a, b in zip(ours.probabilities, theirs.probabilities, strict=True):
        np.testing.assert_array_equal(a, b)
    saved = json.loads((tmp_path / "cell" / "model" / "model.json").read_text())
    assert saved["threshold"] == original["threshold"]["value"]


def test_two_runs_cannot_share_an_experiment_folder(tiny_experiment, tmp_path):
    import fcntl

    out = tmp_path / "out"
    out.mkdir()
    (out / "experiment.json").write_text('{"kind": "tasksuccess experiment"}\n')
    with open(out / ".lock", "a+") as lock:  # as a run in another process holds it
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(DataError, match="another run is using this experiment folder"):
            run_experiment(load_plan(tiny_experiment.plan_path), out, workers=1, progress=False)
    assert sorted(path.name for path in out.iterdir()) == [".lock", "experiment.json"]


def test_a_folder_source_reads_each_tasks_splits_where_they_lie(tmp_path, cell_records):
    from tasksuccess.demos import write_demos
    from tasksuccess.demos.synthetic import synthesize

    data = tmp_path / "kitchen"
    write_demos(synthesize(2, seed=0, size=64, task="pour"), data / "pour" / "train")
    write_demos(synthesize(1, condition="unseen", seed=1, size=64, task="pour"), data / "pour" / "test")
    write_demos(synthesize(1, condition="unseen", seed=2, size=64, task="pour"), data / "pour" / "target")
    before = {path: path.stat().st_mtime_ns for path in data.rglob("*")}
    plan = plan_from_dict({"data": {"source": str(data)}, "grid": {"models": ["fcn"], "demos": [2], "image_size": 64,
                                                                   "epochs": 1},
                           "options": {"folds": 2, "precision": "fp32", "width": 8}})
    assert plan.data.tasks == ("pour",)
    run = run_experiment(plan, tmp_path / "out", workers=1, progress=False)
    record = cell_records(tmp_path / "out")["pour__fcn__demos-2__seed-0"]
    assert run.ran == ["pour__fcn__demos-2__seed-0"]
    assert record["data"]["folder"] == str(data / "pour") and len(record["data"]["train"]) == 2
    assert len(record["data"]["target"]) == 1 and len(record["data"]["test"]) == 1
    assert not (tmp_path / "out" / "data").exists(), "a folder source is read where it lies, not copied"
    assert {path: path.stat().st_mtime_ns for path in data.rglob("*")} == before
    assert "demos from" in (tmp_path / "out" / "report" / "report.html").read_text()


def test_a_model_without_its_pretrained_weights_fails_before_any_cell_runs(offline, tmp_path):
    plan = plan_from_dict({"data": {"source": "synthetic", "tasks": ["push-block"]},
                           "grid": {"models": ["fcn", "nasnet"], "demos": [2], "epochs": 1}})
    with pytest.raises(ConfigError) as error:
        run_experiment(plan, tmp_path / "out", workers=1, progress=False)
    assert "nasnet" in str(error.value) and "[models.nasnet]" in str(error.value)
    assert not (tmp_path / "out").exists()
