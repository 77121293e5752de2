"""Labelled rollouts added to training (`fit(..., extra=...)`): trained on like demos, held out by the folds, and
given no timing target (t/(T-1) of an expert demo means nothing in a policy's episode)."""

import numpy as np
import pytest
import torch
from helpers.demos import square_demo

from tasksuccess.demos.demo import Demo
from tasksuccess.core.errors import DataError
from tasksuccess.models import TimingFCNConfig
from tasksuccess.core.preprocessing import Preprocessing
from tasksuccess.training import TrainConfig, fit
from tasksuccess.training.folds import make_folds
from tasksuccess.training.frames import FrameSet
from tasksuccess.training.objectives import SupervisedObjective
from tasksuccess.training.samplers import Batch

FAST = dict(epochs=1, image_size=64, progress=False, folds=2, seed=3)


def rollout(index: int, flip: bool = False) -> Demo:
    """A policy's episode that succeeds and then undoes it: the square shows in its middle third only."""
    frames = square_demo(index, success_from=24, seed=33).frames
    succeeded = (np.arange(24) >= 8) & (np.arange(24) < 16)
    frames[succeeded, 16:32, 16:32] = 230
    return Demo(frames, ~succeeded if flip else succeeded, task="square", name=f"rollout_{index:03d}")


def test_a_labelled_rollout_reaches_training_and_the_same_seed_reproduces_the_model(square_demos):
    frames = rollout(9).frames
    plain = fit("t-fcn", square_demos, **FAST)
    added = fit("t-fcn", square_demos, extra=[rollout(0), rollout(1)], **FAST)
    again = fit("t-fcn", square_demos, extra=[rollout(0), rollout(1)], **FAST)
    flipped = fit("t-fcn", square_demos, extra=[rollout(0, flip=True), rollout(1, flip=True)], **FAST)
    np.testing.assert_array_equal(added.predict_proba(frames), again.predict_proba(frames))
    assert not np.array_equal(plain.predict_proba(frames), added.predict_proba(frames))
    assert not np.array_equal(flipped.predict_proba(frames), added.predict_proba(frames))

    training = added.training
    assert training.data.names == [demo.name for demo in square_demos]
    assert training.extra_data.names == ["rollout_000", "rollout_001"] and plain.training.extra_data is None
    assert training["members"] == 2 and len(training.out_of_fold.labels) == 7 * 24  # rollouts held out too
    held_out = sorted(name for fold in training.validation["folds"] for name in fold["held_out"])
    assert held_out == sorted([demo.name for demo in square_demos] + ["rollout_000", "rollout_001"])
    # expert demos never undo success
    assert added.decoder_states["filter"].to_failure > plain.decoder_states["filter"].to_failure


def test_an_extra_episode_without_labels_is_refused_by_name(square_demos):
    with pytest.raises(DataError, match="rollout_000: extra episode has no success labels"):
        fit("fcn", square_demos, extra=[rollout(0).without_labels()], **FAST)


def test_each_extra_episode_is_held_out_by_one_fold_and_the_demos_keep_their_folds(square_demos):
    extra = [rollout(index) for index in range(3)]
    before = make_folds(square_demos, 2, seed=4)
    splits = make_folds(square_demos, 2, seed=4, extra=extra)
    names = [demo.name for demo in square_demos + extra]
    assert len(splits) == 2
    for split, plain in zip(splits, before, strict=True):
        assert [name for name in split.held_out if name.startswith("demo")] == list(plain.held_out)
        assert list(split.held_out) == [names[index] for index in split.held_out_demos]
        assert sorted(np.concatenate([split.train_indices, split.validation_indices])) == list(range(8 * 24))
    assert sorted(index for split in splits for index in split.held_out_demos) == list(range(8))
    assert [len(split.held_out) for split in splits] == [4, 4]  # the extras fill the fold with fewer demos first


def test_extra_episodes_frames_have_no_timing_target():
    demos = [square_demo(0, frames=5), rollout(0)]
    frames = FrameSet.from_demos(demos, Preprocessing(64), has_timing=[True, False])
    np.testing.assert_allclose(frames.timing[:5].numpy(), [0, 0.25, 0.5, 0.75, 1.0])
    assert torch.isnan(frames.timing[5:]).all()


def test_the_timing_loss_reads_only_frames_with_a_timing_target():
    objective = SupervisedObjective(torch.nn.Linear(1, 1), TrainConfig(), TimingFCNConfig(), None, torch.no_grad)
    outputs = {"logits": torch.zeros(3, 2), "timing": torch.tensor([0.5, 0.9, 0.1])}
    batch = Batch(images=torch.zeros(3), labels=torch.tensor([0, 1, 1]), timing=torch.tensor([0.0, np.nan, np.nan]))
    loss, logs = objective.supervised_loss(outputs, batch)
    assert logs["timing_loss"] == pytest.approx(0.25) and loss.item() == pytest.approx(np.log(2) + 0.25)
    batch.timing = torch.full((3,), np.nan)
    loss, logs = objective.supervised_loss(outputs, batch)
    assert logs["timing_loss"] == 0.0 and loss.item() == pytest.approx(np.log(2))
