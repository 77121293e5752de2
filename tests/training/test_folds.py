import numpy as np
import pytest
import torch
from helpers.demos import square_demo

import tasksuccess.training.loop as loop
from tasksuccess.core.errors import ConfigError
from tasksuccess.training import fit
from tasksuccess.training.folds import make_folds


def test_every_demo_is_held_out_by_exactly_one_fold():
    demos = [square_demo(index, frames=10 + index) for index in range(7)]
    for folds in (0, 3, 7):
        splits = make_folds(demos, folds, seed=4)
        assert len(splits) == (7 if folds == 0 else folds)
        held = sorted(index for split in splits for index in split.held_out_demos)
        assert held == list(range(7))
        demo_of_frame = np.concatenate([np.full(len(demo), index) for index, demo in enumerate(demos)])
        for split in splits:
            assert set(demo_of_frame[split.train_indices]).isdisjoint(split.held_out_demos)
            assert set(demo_of_frame[split.validation_indices]) == set(split.held_out_demos)
    assert len(make_folds(demos, 8, seed=0)) == 7  # never more folds than demos
    with pytest.raises(ConfigError, match="folds"):
        make_folds(demos, 1, seed=0)


@pytest.mark.parametrize("name", ["fcn", "transformer"])
def test_out_of_fold_predictions_never_come_from_a_network_that_trained_on_that_demo(monkeypatch, square_demos, name):
    trained: dict[int, set] = {}
    validated: dict[int, set] = {}
    current = {}
    original_epoch, original_batches, original_validate = loop.train_one_epoch, loop.epoch_batches, loop.validate

    def train_one_epoch(run, *args, **kwargs):
        current["network"] = id(run.evaluated)
        return original_epoch(run, *args, **kwargs)

    def epoch_batches(*args, **kwargs):
        batches = original_batches(*args, **kwargs)
        trained.setdefault(current["network"], set()).update(torch.cat(batches).tolist())
        return batches

    def validate(run):
        validated.setdefault(id(run.evaluated), set()).update(run.split.validation_indices.tolist())
        return original_validate(run)

    monkeypatch.setattr(loop, "train_one_epoch", train_one_epoch)
    monkeypatch.setattr(loop, "epoch_batches", epoch_batches)
    monkeypatch.setattr(loop, "validate", validate)
    classifier = fit(name, square_demos, epochs=2, image_size=64, width=8, progress=False)
    assert len(trained) == len(validated) == 3 == len(classifier.networks)  # three folds by default
    for network, frames in validated.items():
        assert frames and trained[network].isdisjoint(frames)
    assert sorted(set().union(*validated.values())) == list(range(sum(len(demo) for demo in square_demos)))
    for fold in classifier.training.validation["folds"]:
        assert set(fold["held_out"]).isdisjoint(fold["trained_on"])
