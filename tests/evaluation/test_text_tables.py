"""Text tables and JSON writing."""

import json

import numpy as np
import pytest

from tasksuccess.evaluation.text_tables import format_table, format_value, json_safe, write_json


def test_table_aligns_numbers_right_and_text_left():
    table = format_table(
        [{"Model": "fcn", "ACC": 0.8241, "Frames": 12}, {"Model": "t-fcn-adda", "ACC": 0.973, "Frames": 1200}],
        ["Model", "ACC", "Frames"],
        title="Results",
    )
    lines = table.splitlines()
    assert lines[0] == "Results"
    assert lines[1].split() == ["Model", "ACC", "Frames"]
    assert set(lines[2].replace(" ", "")) == {"-"}
    assert lines[3].startswith("fcn ")
    assert "0.824" in lines[3] and "0.973" in lines[4]
    # Right-aligned numbers end in the same column.
    assert lines[3].index("0.824") == lines[4].index("0.973")
    assert len(lines[3]) == len(lines[4])


def test_table_takes_sequences_and_shows_missing_values():
    table = format_table([["a", None, 1.5], ["b", 2, float("nan")]], ["name", "x", "y"], digits=1)
    assert "n/a" in table.splitlines()[2]
    assert "1.5" in table and "n/a" in table.splitlines()[3]
    # A mapping without a column's key shows n/a too.
    assert "n/a" in format_table([{"name": "a"}], ["name", "x"])


def test_table_rejects_rows_of_the_wrong_length():
    with pytest.raises(ValueError, match="2 values for 3 columns"):
        format_table([[1, 2]], ["a", "b", "c"])


def test_empty_table_has_header():
    assert format_table([], ["a", "b"]).splitlines()[0].split() == ["a", "b"]


def test_format_value():
    assert format_value(None) == "n/a"
    assert format_value(np.float32(0.5), digits=2) == "0.50"
    assert format_value(np.int64(3)) == "3"
    assert format_value(True) == "yes"
    assert format_value("x") == "x"


def test_write_json_converts_numpy_and_nan(tmp_path):
    data = {"a": np.float32(0.25), "b": np.arange(3), "c": float("nan"), "d": [np.bool_(True), None], 1: tmp_path}
    path = write_json(data, tmp_path / "nested" / "out.json")
    loaded = json.loads(path.read_text())
    assert loaded == {"a": 0.25, "b": [0, 1, 2], "c": None, "d": [True, None], "1": str(tmp_path)}
    assert [p.name for p in path.parent.iterdir()] == ["out.json"]
    assert json_safe({"x": np.inf}) == {"x": None}
