"""Frame and window batches: what a training step may read, and what validation scores."""

import numpy as np
import torch
from helpers.demos import square_demo

from tasksuccess.core.preprocessing import Preprocessing
from tasksuccess.training.frames import FrameSet
from tasksuccess.training.samplers import IGNORED, FrameSampler, WindowSampler


def frame_set(*lengths: int) -> FrameSet:
    demos = [square_demo(index, frames=length, success_from=length - 2) for index, length in enumerate(lengths)]
    return FrameSet.from_demos(demos, Preprocessing(64))


def embeddings_of(frames: FrameSet) -> torch.Tensor:
    """A recognisable embedding per frame: its index in the set."""
    return torch.arange(len(frames), dtype=torch.float32)[:, None].repeat(1, 3)


def test_training_windows_carry_the_label_sequence_and_ignore_padding():
    frames = frame_set(6, 5)
    sampler = WindowSampler(frames, embeddings_of(frames), window=4, device=torch.device("cpu"))
    batch = sampler.training_batch(torch.tensor([0, 5, 7]), torch.Generator())
    assert batch.embeddings.shape == (3, 4, 3)
    assert batch.labels[0].tolist() == [IGNORED, IGNORED, IGNORED, 0]  # the first frame of demo 0
    assert batch.labels[1].tolist() == frames.labels[2:6].tolist()  # the last four frames of demo 0
    assert batch.padding[2].tolist() == [True, True, False, False]  # frame 1 of demo 1
    assert batch.embeddings[2, :, 0].tolist() == [0.0, 0.0, 6.0, 7.0]  # never a frame of demo 0


def test_labels_of_frames_held_out_are_never_read_through_a_window():
    frames = frame_set(8)
    held_out = np.array([3, 4])
    readable = np.setdiff1d(np.arange(8), held_out)
    sampler = WindowSampler(frames, embeddings_of(frames), window=5, device=torch.device("cpu"), readable=readable)
    batch = sampler.training_batch(torch.as_tensor(readable), torch.Generator())
    windows_with_held_out = batch.embeddings[..., 0].long()
    for row in range(len(readable)):
        for step in range(5):
            if not batch.padding[row, step] and int(windows_with_held_out[row, step]) in held_out:
                assert batch.labels[row, step] == IGNORED


def test_validation_windows_score_only_the_current_frame():
    frames = frame_set(6)
    sampler = WindowSampler(frames, embeddings_of(frames), window=3, device=torch.device("cpu"))
    batch = sampler.batch(torch.tensor([4, 5]))
    assert (batch.labels[:, :-1] == IGNORED).all()
    assert batch.labels[:, -1].tolist() == frames.labels[[4, 5]].tolist()


def test_frame_batches_are_augmented_for_training_only():
    frames = frame_set(6)
    sampler = FrameSampler(frames, torch.device("cpu"), augmentation="on")
    indices = torch.arange(6)
    plain = sampler.batch(indices)
    assert torch.equal(plain.images, Preprocessing.scale(frames.images))
    assert not torch.equal(sampler.training_batch(indices, torch.Generator().manual_seed(0)).images, plain.images)
