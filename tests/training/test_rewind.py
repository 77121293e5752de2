"""Rewound training windows (ReWiND): a demo played forward to a turning point and back, every frame keeping its label."""

import pytest
import torch
from helpers.demos import square_demo

from tasksuccess.core.errors import ConfigError
from tasksuccess.core.preprocessing import Preprocessing
from tasksuccess.training import fit, samplers
from tasksuccess.training.frames import FrameSet
from tasksuccess.training.samplers import IGNORED, WindowSampler

WINDOW = 5


def frame_set() -> FrameSet:
    demos = [square_demo(index, frames=length, success_from=length - 4) for index, length in enumerate((12, 9, 10))]
    return FrameSet.from_demos(demos, Preprocessing(64))


def sampler(frames: FrameSet, rewind: float) -> WindowSampler:
    embeddings = torch.arange(len(frames), dtype=torch.float32)[:, None]  # each frame's embedding is its index
    return WindowSampler(frames, embeddings, WINDOW, torch.device("cpu"), rewind=rewind)


def frames_of(batch) -> torch.Tensor:
    """B x W: which frame each step of each window shows (-1 at padding)."""
    return batch.embeddings[..., 0].long().masked_fill(batch.padding, -1)


def is_rewound(steps: list[int]) -> bool:
    """Forward by one frame up to a turning point, then back by one frame to the window's end."""
    moves = [later - earlier for earlier, later in zip(steps, steps[1:])]
    return -1 in moves and moves == sorted(moves, reverse=True) and set(moves) <= {1, -1}


def test_a_rewound_windows_labels_and_timing_follow_its_frames_step_by_step():
    frames = frame_set()
    ends = torch.arange(len(frames))
    batch = sampler(frames, rewind=1.0).training_batch(ends, torch.Generator().manual_seed(0))
    shown = frames_of(batch)
    rewound = 0
    for row, end in enumerate(ends.tolist()):
        steps = [frame for frame in shown[row].tolist() if frame >= 0]
        assert steps[-1] == end and set(frames.demo_index[steps].tolist()) == {int(frames.demo_index[end])}
        rewound += is_rewound(steps)
        real = ~batch.padding[row]
        assert torch.equal(batch.labels[row][real], frames.labels[steps])
        assert torch.equal(batch.timing[row][real], frames.timing[steps])  # each frame's own t / (T - 1)
        assert (batch.labels[row][~real] == IGNORED).all()
    last_frames = (frames.frame_index[1:] == 0).sum() + 1  # a window that ends its demo can only go forward
    assert rewound == len(frames) - last_frames


def test_rewound_windows_reach_success_and_come_back_to_failure():
    frames = frame_set()
    batch = sampler(frames, rewind=1.0).training_batch(torch.arange(len(frames)), torch.Generator().manual_seed(0))
    labels = batch.labels.masked_fill(batch.padding, 0)
    went_back = (labels[:, :-1] == 1).any(dim=1) & (labels[:, -1] == 0)  # success inside, failure at the end
    assert went_back.any()


def test_a_share_of_each_batch_is_rewound_and_the_rest_forward():
    frames = frame_set()
    ends = torch.tensor([0, 1, 2, 3, 4, 5, 6, 12, 13, 14, 21, 22])  # none ends its demo
    batch = sampler(frames, rewind=0.5).training_batch(ends, torch.Generator().manual_seed(0))
    kinds = []
    for row in range(len(ends)):
        steps = [frame for frame in frames_of(batch)[row].tolist() if frame >= 0]
        forward = steps == list(range(steps[0], steps[0] + len(steps)))
        assert forward or is_rewound(steps)
        kinds.append(forward)
    assert kinds.count(False) == len(ends) // 2


def test_the_same_seed_gives_the_same_windows_and_validation_stays_forward():
    frames = frame_set()
    ends = torch.arange(len(frames))
    rewinding = sampler(frames, rewind=0.5)
    first = frames_of(rewinding.training_batch(ends, torch.Generator().manual_seed(3)))
    assert torch.equal(first, frames_of(rewinding.training_batch(ends, torch.Generator().manual_seed(3))))
    assert not torch.equal(first, frames_of(rewinding.training_batch(ends, torch.Generator().manual_seed(4))))
    assert torch.equal(frames_of(rewinding.batch(ends)), frames_of(sampler(frames, rewind=0.0).batch(ends)))


def test_without_rewind_the_training_windows_and_the_generator_are_as_before():
    frames = frame_set()
    generator = torch.Generator().manual_seed(0)
    batch = sampler(frames, rewind=0.0).training_batch(torch.arange(len(frames)), generator)
    assert torch.equal(frames_of(batch), frames_of(sampler(frames, rewind=0.0).batch(torch.arange(len(frames)))))
    assert torch.equal(generator.get_state(), torch.Generator().manual_seed(0).get_state())  # nothing drawn


@pytest.mark.parametrize("model", ["fcn", "t-fcn"])
def test_a_frame_model_refuses_rewind(model):
    demos = [square_demo(index, frames=8) for index in range(2)]
    with pytest.raises(ConfigError, match=f"rewind=0.5 .*{model} reads single frames") as refused:
        fit(model, demos, rewind=0.5, image_size=64, epochs=1, progress=False)
    assert "\n" not in str(refused.value) and "attention-rnn" in str(refused.value)


def test_a_sequence_model_trains_on_rewound_windows(monkeypatch):
    turns_seen = []

    def recording(ends, frame_index, window, turns=None):
        turns_seen.append(0 if turns is None else int(turns.max()))
        return window_indices(ends, frame_index, window, turns)

    window_indices = samplers.window_indices
    monkeypatch.setattr(samplers, "window_indices", recording)
    demos = [square_demo(index, frames=10) for index in range(3)]
    classifier = fit("transformer", demos, rewind=0.5, window=4, image_size=64, epochs=1, folds=2, progress=False)
    assert max(turns_seen) > 0 and classifier.training.config["rewind"] == 0.5
