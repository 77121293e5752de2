"""Plain-text tables and JSON files, shared by evaluation reports and benchmark tables."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from tasksuccess.core.safe_outputs import write_text_atomically

MISSING = "n/a"


def format_value(value, digits: int = 3) -> str:
    """One cell: floats to a fixed number of digits, None as "n/a", everything else as str."""
    if value is None:
        return MISSING
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        if math.isnan(value):
            return MISSING
        return f"{float(value):.{digits}f}"
    return str(value)


def _is_number(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def format_table(
    rows: Sequence[Mapping | Sequence],
    columns: Sequence[str],
    *,
    digits: int = 3,
    title: str | None = None,
) -> str:
    """An aligned text table for a terminal or a text file.

    Each row is a mapping from column name to value (a missing key is "n/a") or a
    sequence with one value per column. Numbers are right-aligned so that their
    decimal points line up; text is left-aligned.
    """
    columns = list(columns)
    cells: list[list[str]] = []
    numeric: list[list[bool]] = []
    for row in rows:
        values = [row.get(column) for column in columns] if isinstance(row, Mapping) else list(row)
        if len(values) != len(columns):
            raise ValueError(f"a row has {len(values)} values for {len(columns)} columns: {values!r}")
        cells.append([format_value(value, digits) for value in values])
        numeric.append([_is_number(value) or value is None for value in values])
    widths = [max([len(column)] + [len(row[i]) for row in cells]) for i, column in enumerate(columns)]
    # A column is right-aligned when every value in it is a number (or missing).
    right = [bool(cells) and all(row[i] for row in numeric) for i in range(len(columns))]

    def line(values: Sequence[str]) -> str:
        return "  ".join(
            value.rjust(width) if align_right else value.ljust(width)
            for value, width, align_right in zip(values, widths, right)
        ).rstrip()

    lines = [title] if title else []
    lines.append(line(columns))
    lines.append("  ".join("-" * width for width in widths))
    lines.extend(line(row) for row in cells)
    return "\n".join(lines)


def json_safe(value):
    """A copy of value that json.dump accepts: numpy scalars and arrays become Python
    numbers and lists, NaN and infinity become None, Paths become strings."""
    if isinstance(value, Mapping):
        return {str(key): json_safe(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(item) for item in value]
    if isinstance(value, np.ndarray):
        return [json_safe(item) for item in value.tolist()]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, Path):
        return str(value)
    return value


def write_json(data, path: str | Path) -> Path:
    """Write data as indented JSON, atomically, so a crash never leaves half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomically(path, json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n")
    return path
