"""Random and hand-shaped labels.csv beside two videos: a clean TaskSuccessError or exactly the labels it gives."""

from __future__ import annotations

import csv
import math
import shutil
import tempfile
from pathlib import Path

import pytest
from helpers.images import smooth_frames
from hypothesis import event, given, settings
from hypothesis import strategies as st

from tasksuccess.demos import read_demos
from tasksuccess.demos.video_files import write_video
from tasksuccess.core.errors import TaskSuccessError

LENGTHS = {"demo_0": 20, "demo_1": 24}  # frames at 10 fps: frame i is at i / 10 s
NAMES = (*LENGTHS, "demo_9", "Demo_0", "")
FRAME_CELLS = ("", "0", "7", " 7 ", "7.0", "7.5", "19", "20", "23", "24", "100", "-1", "1e3", "abc", "nan", "inf")
SECOND_CELLS = ("", "0", "0.04", "0.07", " 1.5 ", "1.93", "1.96", "2.03", "2.5", "-0.1", "nan", "inf", "abc", "1e-9")
HEADERS = (("demo", "first_success_s"), ("demo", "first_success_frame"),
           ("demo", "first_success_s", "first_success_frame"), ("first_success_frame", "demo"))


@pytest.fixture(scope="module")
def videos(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("videos")
    for name, count in LENGTHS.items():
        write_video(folder / f"{name}.mp4", smooth_frames(count, size=32), fps=10)
    return folder


def cell(column: str):
    """Mostly cells that read (so reads are checked), often one that must be refused."""
    cells = FRAME_CELLS if column == "first_success_frame" else SECOND_CELLS
    return st.one_of(st.just(""), st.sampled_from(cells[:6]), st.sampled_from(cells))


@st.composite
def structured_rows(draw) -> tuple[tuple[str, ...], list[list[str]]]:
    """A header and one row per video in any order, sometimes with a row too many, too few or blank."""
    header = draw(st.sampled_from(HEADERS))
    rows = []
    for name in draw(st.permutations(list(LENGTHS))):
        row = {column: name if column == "demo" else draw(cell(column)) for column in header}
        if len(header) == 3 and draw(st.booleans()):
            row[draw(st.sampled_from(header[1:]))] = ""  # one of the two columns, as a user fills it in
        rows.append([row[column] for column in header])
    for _ in range(draw(st.integers(0, 1))):
        extra = [draw(st.sampled_from(NAMES)) if column == "demo" else draw(cell(column)) for column in header]
        rows.insert(draw(st.integers(0, len(rows))), extra)
    if draw(st.integers(0, 5)) == 0:
        rows.pop(draw(st.integers(0, len(rows) - 1)))
    return header, rows


UNLABELLED = "unlabelled"


def expected_first_success(header, rows, fps) -> dict[str, int | None] | None:
    """Each demo's first success frame (None: never, UNLABELLED: no row) as the layout defines it, or None where it
    must be refused."""
    table = {}
    for row in rows:
        cells = {column: cell.strip() for column, cell in zip(header, row)}
        if not any(cells.values()):
            continue  # a blank row
        if cells["demo"] not in LENGTHS or cells["demo"] in table:
            return None  # no demo, one without a video, or a second row for it
        given = [(column, cells[column]) for column in ("first_success_s", "first_success_frame") if cells.get(column)]
        if len(given) > 1:
            return None
        table[cells["demo"]] = given[0] if given else None
    first = {demo: UNLABELLED for demo in LENGTHS if demo not in table}  # no row: unlabelled (labelled part-way)
    for demo, given in table.items():
        count = LENGTHS[demo]
        if given is None:
            first[demo] = None
            continue
        column, cell = given
        try:
            number = float(cell)
        except ValueError:
            return None
        if not math.isfinite(number) or number < 0:
            return None
        if column == "first_success_frame":
            if not number.is_integer() or number >= count:
                return None
            source = int(number)
        else:
            source = next((index for index in range(count) if index / 10 >= number - 0.05), None)
            if source is None:
                return None
        if fps is not None and source > 2 * (count // 2 - 1):
            return None  # no tick at 5 fps shows it (tick k shows source frame 2k): refused, not read as never
        first[demo] = source if fps is None else math.ceil(source / 2)
    return first


@settings(max_examples=200, derandomize=True, deadline=None, database=None)
@given(table=st.one_of(structured_rows(), st.text(max_size=120), st.binary(max_size=120)),
       fps=st.sampled_from([None, 5]))
def test_labels_csv_is_read_exactly_or_refused(videos, table, fps):
    with tempfile.TemporaryDirectory() as root:
        shutil.copytree(videos, root, dirs_exist_ok=True)
        labels = Path(root) / "labels.csv"
        if isinstance(table, tuple):
            header, rows = table
            with open(labels, "w", newline="", encoding="utf-8") as file:
                csv.writer(file).writerows([header, *rows])
            expected = expected_first_success(header, rows, fps)
        else:
            labels.write_bytes(table if isinstance(table, bytes) else table.encode("utf-8"))
            expected = "unknown"
        try:
            demos = read_demos(root, fps=fps)
        except TaskSuccessError:
            event("refused")
            assert expected is None or expected == "unknown", (table, expected)
            return
        event("read")
        assert expected is not None, (table, "was read, but must be refused")
        assert [demo.name for demo in demos] == list(LENGTHS)
        for demo in demos:
            count = LENGTHS[demo.name] if fps is None else LENGTHS[demo.name] // 2
            assert len(demo) == count
            if demo.success is None:
                assert expected == "unknown" or expected[demo.name] == UNLABELLED, (table, demo.name, expected)
                continue
            assert demo.success.dtype == bool
            first = demo.success_index
            assert first is None or demo.success[first:].all()  # success, once reached, stays
            if expected != "unknown":
                assert first == expected[demo.name], (table, demo.name, first, expected)
