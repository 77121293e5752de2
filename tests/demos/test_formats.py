"""Every registered data format, looped over: bad paths get errors that name them, every option is documented,
and every writer's output is detected and read back as that format."""

import numpy as np
import pytest

from tasksuccess.demos import format_names, read_demos, synthesize, write_demos
from tasksuccess.demos.formats import demo_format, detect_format, writer_names
from tasksuccess.core.errors import DataError


@pytest.mark.parametrize("name", format_names())
def test_a_missing_path_and_an_empty_folder_are_refused_by_name(tmp_path, name):
    (tmp_path / "empty").mkdir()
    for path in (tmp_path / "missing", tmp_path / "empty"):
        with pytest.raises(DataError, match=str(path)):
            read_demos(path, format=name)


@pytest.mark.parametrize("name", format_names())
def test_every_reader_option_is_documented(name):
    entry = demo_format(name)
    assert set(entry.options(entry.read)) <= set(entry.option_help) and entry.description


@pytest.mark.parametrize("name", writer_names())
def test_what_a_format_writes_is_detected_and_read_back_as_that_format(tmp_path, name):
    demos = synthesize(num_demos=2, seed=3, size=32, min_frames=20, max_frames=24)
    write_demos(demos, tmp_path / "written", format=name)
    assert detect_format(tmp_path / "written") == name
    read = sorted(read_demos(tmp_path / "written"), key=lambda demo: demo.name)
    assert len(read) == 2
    for original, again in zip(sorted(demos, key=lambda demo: demo.name), read):
        np.testing.assert_array_equal(again.success, original.success)
        assert again.frames.shape == original.frames.shape
        assert np.abs(again.frames.astype(int) - original.frames).mean() < 8  # lossless, or one video codec pass
