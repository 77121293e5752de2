"""Condition names: which look a demo is recorded in, one set of names for the simulator and the synthetic demos.

A condition is `train`, `unseen`, a preset that changes one factor of the train look
(`textures`, `colours`, `lighting`, `camera`, `distractors`) or `random:SEED`, a look
drawn from SEED alone (a bare SEED, such as `7`, means `random:7`). `parse_condition`
reads and checks a name in one place, with one error message, so the two makers of
demos accept and refuse the same names; each turns a parsed condition into a look of
its own (sim/conditions.py: Meta-World's scene; demos/synthetic.py: the numpy table).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from tasksuccess.core.errors import ConfigError

TRAIN = "train"
UNSEEN = "unseen"
PRESETS = ("textures", "colours", "lighting", "camera", "distractors")
RANDOM = "random"
RANDOM_PREFIX = "random:"
CONDITIONS = (TRAIN, UNSEEN, *PRESETS, f"{RANDOM_PREFIX}SEED")  # as users write them


class ParsedCondition(NamedTuple):
    """`kind` is "train", "unseen", a preset's name or "random"; `look_seed` is set for random looks only."""

    kind: str
    look_seed: int | None

    @property
    def name(self) -> str:
        """The condition as written in full: 'random:7' for the bare seed '7'."""
        return self.kind if self.look_seed is None else f"{RANDOM_PREFIX}{self.look_seed}"


def parse_condition(condition: str | int) -> ParsedCondition:
    """A condition name (any case, spaces around it ignored), or an integer seed for a random look."""
    if isinstance(condition, (int, np.integer)) and not isinstance(condition, bool):
        text = str(int(condition))
    elif isinstance(condition, str):
        text = condition.strip().lower()
    else:
        raise ConfigError(f"a condition must be a name or an integer seed, got {type(condition).__name__}")
    if text in (TRAIN, UNSEEN, *PRESETS):
        return ParsedCondition(text, None)
    try:
        look_seed = int(text.removeprefix(RANDOM_PREFIX))
    except ValueError:
        look_seed = None
    if look_seed is None or look_seed < 0:
        raise ConfigError(f"unknown condition {condition!r}; use {TRAIN}, {UNSEEN}, a preset ({', '.join(PRESETS)}) "
                          f"or {RANDOM_PREFIX}SEED, SEED a non-negative integer (a bare SEED such as 7 means "
                          f"{RANDOM_PREFIX}7)")
    return ParsedCondition(RANDOM, look_seed)
