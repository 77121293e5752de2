"""`labels.csv`: where success starts in each demo of a folder, one row per demo.

The file is how a person labels recordings by hand (or with `tasksuccess label`):
columns `demo` and `first_success_frame` (or `first_success_s`), an empty cell
for a demo that never succeeds. A demo with no row is unlabelled, so a folder can
be labelled a few demos at a time. The video layout and a folder of image folders
read it; `set_first_success` writes one demo's row and keeps every other row and
column as the user left them.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

from tasksuccess.errors import DataError
from tasksuccess.outputs import write_text_atomically

LABELS_FILE = "labels.csv"
SECONDS, FRAME = "first_success_s", "first_success_frame"


@dataclass(frozen=True)
class FirstSuccess:
    """One demo's row of labels.csv: where its success starts ('' in `value`: never)."""

    line: int
    column: str  # SECONDS or FRAME ('' when the row gives neither)
    value: str


def csv_rows(path: Path) -> list[tuple[int, list[str]]]:
    """(line number, stripped cells) of every non-blank row; a byte-order mark (Excel) is dropped."""
    try:
        with open(path, newline="", encoding="utf-8-sig") as file:
            rows = [(number, [cell.strip() for cell in row]) for number, row in enumerate(csv.reader(file), start=1)]
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise DataError(f"{path}: cannot be read ({error})") from None
    return [(number, row) for number, row in rows if any(row)]


def csv_header(path: Path, rows: list[tuple[int, list[str]]], needs: str) -> list[str]:
    if not rows:
        raise DataError(f"{path}: is empty; it needs a header row {needs}")
    header = rows[0][1]
    repeated = sorted({name for name in header if name and header.count(name) > 1})
    if repeated:
        raise DataError(f"{path}: the header names column {repeated[0]!r} twice")
    return header


def row_cells(path: Path, header: list[str], number: int, row: list[str]) -> dict[str, str]:
    """A row as column -> cell; a row with more filled cells than columns (a decimal comma?) is refused."""
    if any(row[len(header):]):
        raise DataError(f"{path}: line {number} has {len(row)} cells for {len(header)} columns "
                        f"({','.join(row)!r}; a decimal comma? write 1.5, not 1,5)")
    return dict(zip(header, row + [""] * (len(header) - len(row))))


def read_labels_table(folder: Path) -> dict[str, FirstSuccess] | None:
    """demo -> its first success from `folder`/labels.csv, or None without the file; bad or repeated rows are errors."""
    path = folder / LABELS_FILE
    if not path.is_file():
        return None
    rows = csv_rows(path)
    header = csv_header(path, rows, f"demo,{SECONDS} (or demo,{FRAME})")
    if "demo" not in header or not {SECONDS, FRAME} & set(header):
        raise DataError(f"{path}: needs a 'demo' column and '{SECONDS}' or '{FRAME}' (its header: {','.join(header)})")
    table: dict[str, FirstSuccess] = {}
    for number, row in rows[1:]:
        cells = row_cells(path, header, number, row)
        demo = cells["demo"]
        if not demo:
            raise DataError(f"{path}: line {number} names no demo")
        if demo in table:
            raise DataError(f"{path}: names demo {demo!r} twice (lines {table[demo].line} and {number}); keep one row")
        given = [(column, cells[column]) for column in (SECONDS, FRAME) if cells.get(column)]
        if len(given) > 1:
            raise DataError(f"{path}: demo {demo!r} has both {SECONDS} {given[0][1]!r} and {FRAME} {given[1][1]!r} "
                            f"(line {number}); fill in one of them")
        column, value = given[0] if given else ("", "")
        table[demo] = FirstSuccess(number, column, value)
    return table


def first_success_frame(label: FirstSuccess, frames: int, where: Path, demo: str) -> int | None:
    """A row's first success as a frame number checked against the demo's `frames`; None: never succeeds."""
    if not label.value:
        return None
    if label.column != FRAME or not (label.value.isascii() and label.value.isdigit()):
        raise DataError(f"{where}: demo {demo!r}: {FRAME} must be a whole frame number from 0 or empty, "
                        f"got {label.column} {label.value!r}")
    first = int(label.value)
    if first >= frames:
        raise DataError(f"{where}: demo {demo!r}: {FRAME} {label.value} is past the demo's last frame "
                        f"(it has {frames} frames, 0 to {frames - 1})")
    return first


UNLABELLED = "unlabelled"  # `set_first_success(..., UNLABELLED)`: the demo's row is removed


def set_first_success(folder: Path, demo: str, first: int | None | str) -> Path:
    """Write `demo`'s row of labels.csv (a frame number, None: never succeeds, UNLABELLED: no row), atomically.

    Every other row, every other column and the order of rows stay as they were,
    so a file a person typed keeps what they typed.
    """
    path = folder / LABELS_FILE
    rows = [row for _, row in csv_rows(path)] if path.is_file() else [["demo", FRAME]]
    header = csv_header(path, list(enumerate(rows, 1)), f"demo,{FRAME}")
    if "demo" not in header:
        raise DataError(f"{path}: has no 'demo' column (its header: {','.join(header)}); fix or move it to label here")
    if FRAME not in header:
        header.append(FRAME)
    body = [row + [""] * (len(header) - len(row)) for row in rows[1:]]
    mine = [row for row in body if row[header.index("demo")] == demo]
    if not mine and first != UNLABELLED:
        mine = [[demo if name == "demo" else "" for name in header]]
        body.append(mine[0])
    for row in mine:
        if first == UNLABELLED:
            body.remove(row)
            continue
        row[header.index(FRAME)] = "" if first is None else str(int(first))
        if SECONDS in header:
            row[header.index(SECONDS)] = ""
    text = io.StringIO()
    csv.writer(text, lineterminator="\n").writerows([header, *body])
    write_text_atomically(path, text.getvalue())
    return path
