import numpy as np
import torch
from helpers.demos import square_demo

from tasksuccess.core.preprocessing import Preprocessing
from tasksuccess.training.frames import FrameSet, epoch_batches, split_validation


def test_frame_set_keeps_timing_target_per_demo():
    demos = [square_demo(0, frames=5), square_demo(1, frames=3)]
    frames = FrameSet.from_demos(demos, Preprocessing(64))
    np.testing.assert_allclose(frames.timing.numpy(), [0, 0.25, 0.5, 0.75, 1.0, 0, 0.5, 1.0])
    assert frames.demo_index.tolist() == [0] * 5 + [1] * 3
    assert frames.frame_index.tolist() == [0, 1, 2, 3, 4, 0, 1, 2]


def test_five_or_more_demos_hold_out_whole_demos():
    demos = [square_demo(index, frames=10) for index in range(6)]
    train, validation, summary = split_validation(demos, 0.2, seed=0)
    demo_of_frame = np.repeat(np.arange(6), 10)
    assert summary["mode"] == "whole demos" and len(summary["demos"]) == 1
    assert set(demo_of_frame[train]).isdisjoint(demo_of_frame[validation])
    assert len(train) + len(validation) == 60


def test_fewer_demos_hold_out_stratified_frames():
    demos = [square_demo(index, frames=40) for index in range(2)]
    train, validation, summary = split_validation(demos, 0.2, seed=0)
    labels = np.concatenate([demo.success for demo in demos])
    assert summary["mode"] == "stratified frames"
    assert set(train).isdisjoint(validation) and len(train) + len(validation) == 80
    assert labels[validation].sum() == round(0.2 * labels.sum())
    assert (~labels[validation]).sum() == round(0.2 * (~labels).sum())


def test_split_is_seeded():
    demos = [square_demo(index, frames=10) for index in range(10)]
    first = split_validation(demos, 0.2, seed=3)[1]
    assert np.array_equal(first, split_validation(demos, 0.2, seed=3)[1])
    assert not np.array_equal(first, split_validation(demos, 0.2, seed=4)[1])


def test_balanced_batches_draw_both_classes_about_equally():
    labels = torch.tensor([0] * 90 + [1] * 10)
    batches = epoch_batches(labels, np.arange(100), 16, torch.Generator().manual_seed(0), balanced=True)
    drawn = labels[torch.cat(batches)]
    assert 0.35 < drawn.float().mean().item() < 0.65


def test_epoch_batches_never_leave_a_single_frame_batch():
    batches = epoch_batches(torch.zeros(33, dtype=torch.int64), np.arange(33), 16, torch.Generator(), balanced=False)
    assert sorted(torch.cat(batches).tolist()) == list(range(33))
    assert min(len(batch) for batch in batches) > 1


def test_the_quantisation_sample_is_half_training_half_target_frames_drawn_with_the_seed():
    from tasksuccess.training.frames import QUANTISATION_FRAMES, quantisation_sample

    training = FrameSet.from_demos([square_demo(index, frames=40) for index in range(3)], Preprocessing(64))
    target = FrameSet.from_demos([square_demo(index, frames=40, seed=9) for index in range(2)], Preprocessing(64),
                                 labelled=False)
    sample = quantisation_sample(training, target, seed=0)
    assert sample.dtype == torch.uint8 and sample.shape == (QUANTISATION_FRAMES, 3, 64, 64)
    half = QUANTISATION_FRAMES // 2

    def rows_of(images):
        return {bytes(image.numpy().tobytes()) for image in images}

    assert rows_of(sample[:half]) <= rows_of(training.images) and rows_of(sample[half:]) <= rows_of(target.images)
    assert torch.equal(sample, quantisation_sample(training, target, seed=0))
    assert not torch.equal(sample, quantisation_sample(training, target, seed=1))
    few = FrameSet.from_demos([square_demo(0, frames=10)], Preprocessing(64))
    assert torch.equal(quantisation_sample(few, None, seed=0), few.images), "fewer frames than asked: all of them"
