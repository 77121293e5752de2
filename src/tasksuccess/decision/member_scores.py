"""What one pass of a classifier's members gives of some frames: their P(success) and, as they have one, their timing.

A network with a timing path (T-FCN: `timing`, trained to regress t/(T-1) of a demo)
gives it in the same forward pass as its class logits, so the progress of a frame
costs no second pass: the backends return both (inference/backends.py, `FrameOutputs`)
and the batch API and the streams read both from one `MemberScores`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MemberScores:
    """Every member's numbers of the same frames: members x T arrays, or members-long ones for a stream's frame."""

    probabilities: np.ndarray  # float64, calibrated P(success)
    timing: np.ndarray | None  # float64, the timing path's t/(T-1); None: the networks have no timing path

    @property
    def progress(self) -> np.ndarray | None:
        """The members' mean timing, clipped to [0, 1] (the timing path regresses a share of the episode, which its
        raw output may overshoot); None without a timing path."""
        return None if self.timing is None else np.clip(self.timing.mean(axis=0), 0.0, 1.0)

    def frame(self, index: int) -> MemberScores:
        """The scores of frame `index` of these (members x T) ones: what a stream advances with."""
        return MemberScores(self.probabilities[:, index], None if self.timing is None else self.timing[:, index])

    @staticmethod
    def concatenate(scores: list[MemberScores]) -> MemberScores:
        """The members of several classifiers of the same frames pooled, as an ensemble pools them; a timing only
        where every one of them has it."""
        timing = [score.timing for score in scores]
        return MemberScores(np.concatenate([score.probabilities for score in scores]),
                            None if any(item is None for item in timing) else np.concatenate(timing))


def progress_or_success(progress, probability, threshold: float):
    """The progress, taken to 1 on the frames called success (P(success) >= `threshold`): what the `progress` reward
    is worth per frame and what evaluation sums as an episode's return (numbers or arrays alike)."""
    return np.where(np.asarray(probability) >= threshold, 1.0, progress)
