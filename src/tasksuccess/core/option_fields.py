"""Options of a config dataclass: help, choices and range in the field, checked in one place.

Training options (`TrainConfig`) and model options (each model's config) are
dataclasses whose fields carry their help text, choices and bounds; the CLI
generates flags from them and `check_options` enforces them, so a flag's help,
its checks and its error message never disagree.
"""

from __future__ import annotations

import math
from dataclasses import field, fields

from tasksuccess.core.errors import ConfigError

MAX_SEED = 2**32 - 1  # numpy's legacy seeding and most simulators take 32-bit seeds


def option(default, help: str, choices: tuple | None = None, minimum: float | None = None,
           maximum: float | None = None, above: float | None = None, below: float | None = None):
    """A field with the help text, choices and range (inclusive minimum/maximum, exclusive above/below)."""
    bounds = {"minimum": minimum, "maximum": maximum, "above": above, "below": below}
    return field(default=default, metadata={"help": help, "choices": choices, **bounds})


def _bounds_text(metadata: dict) -> str:
    parts = []
    for key, words in (("minimum", "at least"), ("above", "above"), ("maximum", "at most"), ("below", "below")):
        if metadata.get(key) is not None:
            parts.append(f"{words} {metadata[key]}")
    return " and ".join(parts)


def _in_bounds(value, metadata: dict) -> bool:
    checks = {"minimum": lambda bound: value >= bound, "maximum": lambda bound: value <= bound,
              "above": lambda bound: value > bound, "below": lambda bound: value < bound}
    return all(check(metadata[key]) for key, check in checks.items() if metadata.get(key) is not None)


def check_options(config, what: str) -> None:
    """Type, choices and range of every field of a config dataclass, from its field metadata."""
    for item in fields(config):
        default, value = item.default, getattr(config, item.name)
        if isinstance(default, bool):
            valid, kind = isinstance(value, bool), "true or false"
        elif isinstance(default, int):
            valid, kind = isinstance(value, int) and not isinstance(value, bool), "a whole number"
        elif isinstance(default, float):
            valid = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
            kind = "a finite number"
        else:
            valid, kind = True, ""
        if not valid:
            raise ConfigError(f"invalid {what} {item.name}={value!r}; it must be {kind}")
        choices = item.metadata.get("choices")
        if choices and value not in choices:
            raise ConfigError(f"invalid {what} {item.name}={value!r}; it must be one of {', '.join(map(str, choices))}")
        if not _in_bounds(value, item.metadata):
            raise ConfigError(f"invalid {what} {item.name}={value!r}; it must be {_bounds_text(item.metadata)}")


def help_text(item) -> str:
    """The help of a field's flag: its help, its bounds and its default."""
    bounds = _bounds_text(item.metadata)
    return f"{item.metadata.get('help', '')}{f' ({bounds})' if bounds else ''} (default: {item.default})".replace("%", "%%")
