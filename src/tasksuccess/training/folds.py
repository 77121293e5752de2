"""Out-of-fold validation over whole demos.

With five demos, holding one out to validate on loses a fifth of the data and
judges every choice on one episode. Folds fix both: each demo is held out by
exactly one fold network, which never trains on it, and the held-out
predictions of all folds are pooled, so every demo is validated once and every
demo trains all but one network.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tasksuccess.demos.demo import Demo
from tasksuccess.core.errors import ConfigError

DEFAULT_MAXIMUM_FOLDS = 10


@dataclass(frozen=True)
class Split:
    """Frame indices (into FrameSet.from_demos(demos)) to train on and to validate on."""

    train_indices: np.ndarray
    validation_indices: np.ndarray
    held_out: tuple[str, ...]  # names of the held-out demos ("" for held-out frames)
    held_out_demos: tuple[int, ...]  # their positions in the demo list


def fold_count(demos: list[Demo], folds: int) -> int:
    """`folds` (at most one per demo), or with 0 one fold per demo up to DEFAULT_MAXIMUM_FOLDS."""
    if folds == 0:
        return min(len(demos), DEFAULT_MAXIMUM_FOLDS)
    if folds < 2:
        raise ConfigError(f"folds={folds}: out-of-fold validation needs at least 2 folds")
    return min(folds, len(demos))


def make_folds(demos: list[Demo], folds: int, seed: int, extra: list[Demo] = ()) -> list[Split]:
    """Demos shuffled by `seed` and dealt into `folds` groups; fold i holds group i out.

    `extra` episodes (labelled rollouts, indexed after the demos) are dealt into the
    same folds after them, the folds with fewer demos first, so that each is held out
    once while the folds' number and the demos' groups stay what they are without them.
    """
    count = fold_count(demos, folds)
    episodes = [*demos, *extra]
    demo_of_frame = np.concatenate([np.full(len(demo), index) for index, demo in enumerate(episodes)])
    generator = np.random.default_rng(seed)
    demo_groups = np.array_split(generator.permutation(len(demos)), count)
    extra_groups = np.array_split(len(demos) + generator.permutation(len(extra)), count)[::-1]
    splits = []
    for group in map(np.concatenate, zip(demo_groups, extra_groups)):
        group = np.sort(group)
        held = np.isin(demo_of_frame, group)
        splits.append(Split(np.flatnonzero(~held), np.flatnonzero(held),
                            tuple(episodes[index].name for index in group), tuple(int(index) for index in group)))
    return splits
