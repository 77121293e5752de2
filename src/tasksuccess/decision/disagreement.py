"""Where the members decide differently: the frames a model says it is unsure of.

The fold networks learned from different demos. Where one calls success and
another does not, the decision rests on which demos a network saw more than on
the frame, and those are the frames to label first. On the reliability benchmark
(t-fcn, 28 cells) they are 3-4% of the test frames, decided right 66-73% of the
time against 99% elsewhere (benchmarks/README.md, "Saying when it is unsure").
"""

from __future__ import annotations

import numpy as np

from tasksuccess.decision.decoders import registered_decoder

# A share of target frames above this, with the members deciding differently, makes fit and adapt warn: on the
# chosen-on split it marked the two cells below 0.955 accuracy of 14 (benchmarks/README.md).
UNSURE_TARGET_SHARE = 0.10


def members_disagree(member_probabilities: np.ndarray, decoder: str, state, threshold: float) -> np.ndarray:
    """Boolean per frame: the members, each decoded as the model decodes one episode (by `decoder` with its fitted
    `state`), fall on both sides of `threshold`. Never true for one network."""
    found = registered_decoder(decoder)
    decisions = np.stack([found.episode(np.asarray(member, dtype=np.float64), state)
                          for member in np.atleast_2d(member_probabilities)]) >= threshold
    return decisions.any(axis=0) & ~decisions.all(axis=0)


def unsure_warning(share: float, members: int, frames: int) -> str | None:
    """The warning fit and adapt give when the members decide differently on many target frames, else None."""
    if members < 2 or share <= UNSURE_TARGET_SHARE:
        return None
    return (f"the {members} networks decide differently on {share:.0%} of the {frames} target frames (more than "
            f"{UNSURE_TARGET_SHARE:.0%}): decisions in this scene are unsure. Label a few target frames "
            "(--target-validation, or the labelling page: tasksuccess label) before trusting them as a reward")
