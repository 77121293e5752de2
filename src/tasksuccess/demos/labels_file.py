"""`labels.csv`: where success starts in each demo of a folder, and where it ends, one row per demo.

The file is how a person labels recordings by hand (or with `tasksuccess label`):
columns `demo` and `first_success_frame` (or `first_success_s`), an empty cell
for a demo that never succeeds. An expert demo keeps its success to the end, but a
policy's rollout may succeed and then undo the task, so an optional
`success_ends_frame` (or `success_ends_s`, in the row's unit) gives the first frame
after the success: success holds on [first success, end). Empty or absent: to the
end. A demo with no row is unlabelled, so a folder can be labelled a few demos at a
time. The video layout and a folder of image folders read it; `set_first_success`
writes one demo's row and keeps every other row and column as the user left them.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

from tasksuccess.demos.formats import non_negative_number
from tasksuccess.core.errors import DataError
from tasksuccess.core.safe_outputs import write_text_atomically

LABELS_FILE = "labels.csv"
SECONDS, FRAME = "first_success_s", "first_success_frame"
END_SECONDS, END_FRAME = "success_ends_s", "success_ends_frame"
END_OF = {SECONDS: END_SECONDS, FRAME: END_FRAME}  # a row gives its end in its start's unit


@dataclass(frozen=True)
class FirstSuccess:
    """One demo's row of labels.csv: where its success starts ('' in `value`: never) and ends ('': at the end)."""

    line: int
    column: str  # SECONDS or FRAME ('' when the row gives neither)
    value: str
    end_column: str = ""  # END_SECONDS or END_FRAME ('' when the row gives neither)
    end_value: str = ""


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
        end_column, end_value = _success_end_cell(path, number, demo, cells, column, value)
        table[demo] = FirstSuccess(number, column, value, end_column, end_value)
    return table


def _success_end_cell(path: Path, number: int, demo: str, cells: dict[str, str], column: str,
                      value: str) -> tuple[str, str]:
    """The row's end (column, cell), or ('', '') without one; an end beside no start or in another unit is refused."""
    given = [(name, cells[name]) for name in (END_SECONDS, END_FRAME) if cells.get(name)]
    if not given:
        return "", ""
    where = f"{path}: line {number}, demo {demo!r}"
    if len(given) > 1:
        raise DataError(f"{where} has both {END_SECONDS} {given[0][1]!r} and {END_FRAME} {given[1][1]!r}; "
                        "fill in one of them")
    end_column, end_value = given[0]
    if not value:
        raise DataError(f"{where}: {end_column} {end_value} ends a success that never starts "
                        f"(its {SECONDS}/{FRAME} is empty); give the start or leave the end empty")
    if END_OF[column] != end_column:
        raise DataError(f"{where}: gives its start as {column} and its end as {end_column}; "
                        "give both in frames or both in seconds")
    return end_column, end_value


def end_number(label: FirstSuccess, where: Path, demo: str) -> float:
    """The row's end as a number (a whole one for END_FRAME), before it is placed in the demo's frames."""
    number, _ = non_negative_number(label.end_value)
    whole = label.end_column != END_FRAME or (number is not None and number.is_integer())
    if number is None or not whole:
        unit = "a whole frame number" if label.end_column == END_FRAME else "a number of seconds"
        raise DataError(f"{where}: line {label.line}, demo {demo!r}: {label.end_column} must be {unit} or empty, "
                        f"got {label.end_value!r}")
    return number


def checked_end(label: FirstSuccess, first: int, end: int, frames: int, where: Path, demo: str) -> int:
    """`end` (the row's end as a frame) when it comes after the start `first` and at most at the demo's `frames`."""
    at = f"{where}: line {label.line}, demo {demo!r}: {label.end_column} {label.end_value}"
    if end <= first:
        raise DataError(f"{at} is at or before the start ({label.column} {label.value}); it ends at frame {end}, "
                        f"which must come after frame {first}")
    if end > frames:
        raise DataError(f"{at} is past the demo's end (it has {frames} frames: {frames} at most)")
    return end


def success_end_frame(label: FirstSuccess, first: int, frames: int, where: Path, demo: str) -> int:
    """A frame-numbered row's end checked against its start and the demo's `frames`; `frames` when it gives none."""
    if not label.end_value:
        return frames
    return checked_end(label, first, int(end_number(label, where, demo)), frames, where, demo)


def first_success_frame(label: FirstSuccess, frames: int, where: Path, demo: str) -> int | None:
    """A row's first success as a frame number checked against the demo's `frames`; None: never succeeds."""
    if not label.value:
        return None
    number, _ = non_negative_number(label.value) if label.column == FRAME else (None, "")
    if number is None or not number.is_integer():  # "7" and "7.0" alike, as the end reads them
        raise DataError(f"{where}: demo {demo!r}: {FRAME} must be a whole frame number from 0 or empty, "
                        f"got {label.column} {label.value!r}")
    first = int(number)
    if first >= frames:
        raise DataError(f"{where}: demo {demo!r}: {FRAME} {label.value} is past the demo's last frame "
                        f"(it has {frames} frames, 0 to {frames - 1})")
    return first


UNLABELLED = "unlabelled"  # `set_first_success(..., UNLABELLED)`: the demo's row is removed


def set_first_success(folder: Path, demo: str, first: int | None | str, success_ends: int | None = None) -> Path:
    """Write `demo`'s row of labels.csv (a frame number, None: never succeeds, UNLABELLED: no row), atomically.

    `success_ends` (with a start frame only) is the first frame after the success; None: it lasts to the end.
    Every other row, every other column and the order of rows stay as they were,
    so a file a person typed keeps what they typed. The success_ends_frame column is
    there while some row has an end, so a folder without ends keeps the file of before.
    """
    if success_ends is not None and not isinstance(first, int):
        raise ValueError(f"an end needs a start frame; got first {first!r} with success_ends {success_ends}")
    path = folder / LABELS_FILE
    rows = [row for _, row in csv_rows(path)] if path.is_file() else [["demo", FRAME]]
    header = csv_header(path, list(enumerate(rows, 1)), f"demo,{FRAME}")
    if "demo" not in header:
        raise DataError(f"{path}: has no 'demo' column (its header: {','.join(header)}); fix or move it to label here")
    for column in (FRAME, END_FRAME):
        if column not in header:
            header.append(column)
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
        row[header.index(END_FRAME)] = "" if success_ends is None else str(int(success_ends))
        for column in (SECONDS, END_SECONDS):
            if column in header:
                row[header.index(column)] = ""
    end = header.index(END_FRAME)
    if not any(row[end] for row in body):
        header.pop(end)
        body = [row[:end] + row[end + 1:] for row in body]
    text = io.StringIO()
    csv.writer(text, lineterminator="\n").writerows([header, *body])
    write_text_atomically(path, text.getvalue())
    return path
