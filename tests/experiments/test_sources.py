"""Experiment data sources are a registry: the plan checks against it, record_data records through it, and the demos
of each split are the ones the source gives for its seed."""

import json

import numpy as np
import pytest

from tasksuccess.demos import read_demos
from tasksuccess.demos.synthetic import synthesize
from tasksuccess.core.errors import ConfigError
from tasksuccess.experiments.data import DataJob, record_data
from tasksuccess.experiments.plan import plan_from_dict
from tasksuccess.experiments.sources import data_source, source_names


def test_the_built_in_sources_are_registered_and_an_unknown_one_names_them():
    assert source_names()[:2] == ["sim", "synthetic"]
    # the unseen splits' seeds of every recording so far: demos already on disk (data.json) stay the same demos
    assert (data_source("sim").unseen_seed, data_source("synthetic").unseen_seed) == (1, 1000)
    with pytest.raises(ConfigError, match="unknown data source 'lab'; known: sim, synthetic"):
        data_source("lab")


@pytest.mark.parametrize("name", source_names())
def test_every_source_records_the_demos_asked_for_the_same_for_the_same_seed(name):
    source = data_source(name)
    if name == "sim":
        pytest.importorskip("metaworld")
    task = "drawer-close"
    first = source.record(task, 1, look="train", seed=3, size=32, fps=20.0, progress=False)
    again = source.record(task, 1, look="train", seed=3, size=32, fps=20.0, progress=False)
    assert len(first) == 1 and first[0].frames.shape[1:] == (32, 32, 3) and first[0].task == task
    np.testing.assert_array_equal(first[0].frames, again[0].frames)
    assert isinstance(source.unseen_seed, int) and source.unseen_seed > 0


def test_record_data_writes_the_sources_demos_with_the_unseen_seed_for_test_and_target(tmp_path):
    plan = plan_from_dict({"data": {"source": "synthetic", "tasks": ["push-block"], "test_demos": 1, "target_demos": 1},
                           "grid": {"models": ["fcn"], "demos": [2], "image_size": 64}})
    job = DataJob("push-block", 4, str(tmp_path / "data"), plan.data_settings(), 2, 1, 1)
    record = record_data(job)
    assert json.loads((tmp_path / "data" / "data.json").read_text())["demos"] == record["demos"]
    train = synthesize(2, condition="train", seed=4, size=64, fps=20.0, task="push-block")
    unseen = synthesize(2, condition="unseen", seed=4 + 1000, size=64, fps=20.0,
                        task="push-block")
    for split, expected in (("train", train), ("test", unseen[:1]), ("target", unseen[1:])):
        found = read_demos(tmp_path / "data" / split)
        assert [demo.name for demo in found] == [demo.name for demo in expected]
        for demo, made in zip(found, expected):
            np.testing.assert_array_equal(demo.frames, made.frames)


def test_a_plan_names_the_registered_sources_when_its_source_is_neither_one_nor_a_folder():
    with pytest.raises(ConfigError, match="data.source 'nowhere' is neither sim, synthetic nor a folder"):
        plan_from_dict({"data": {"source": "nowhere", "tasks": ["a"]}, "grid": {"models": ["fcn"], "demos": [1]}})
    with pytest.raises(ConfigError, match='data.source must be "sim", "synthetic" or a folder'):
        plan_from_dict({"data": {"source": 3, "tasks": ["a"]}, "grid": {"models": ["fcn"], "demos": [1]}})
