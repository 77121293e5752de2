"""Random and mutated bytes in a demo folder: a clean TaskSuccessError or a correct read, nothing else."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
from helpers.fuzz import mutated
from helpers.images import image_bytes
from hypothesis import given, settings
from hypothesis import strategies as st

from tasksuccess.demos import read_demos
from tasksuccess.core.errors import TaskSuccessError


VALID = {
    "png": image_bytes(np.full((16, 16, 3), 40, np.uint8)),
    "jpg": image_bytes(np.full((16, 16, 3), 200, np.uint8), "JPEG"),
    "json": json.dumps({"fps": 10, "task": "fuzz", "condition": "train", "note": [1, 2]}).encode(),
}
TARGETS = ("Non-success/Im0001.png", "Success/Im0003.jpg", "demo.json")


@st.composite
def demo_folder_contents(draw) -> tuple[str, bytes]:
    target = draw(st.sampled_from(TARGETS))
    original = VALID[target.rsplit(".", 1)[1]]
    content = draw(st.one_of(st.binary(max_size=256), mutated(original)))
    return target, content


@settings(max_examples=600, derandomize=True, deadline=None, database=None)
@given(demo_folder_contents())
def test_readers_survive_random_and_mutated_files(contents):
    target, content = contents
    with tempfile.TemporaryDirectory() as root:
        demo = Path(root) / "demo_000"
        files = {"Non-success/Im0001.png": VALID["png"], "Non-success/Im0002.png": VALID["png"],
                 "Success/Im0003.jpg": VALID["jpg"], "demo.json": VALID["json"], target: content}
        for name, data in files.items():
            (demo / name).parent.mkdir(parents=True, exist_ok=True)
            (demo / name).write_bytes(data)
        try:
            demos = read_demos(root)
        except TaskSuccessError:
            return
        (read,) = demos
        assert read.frames.dtype == np.uint8 and read.frames.shape[0] == 3 and read.frames.shape[-1] == 3
        assert list(read.success) == [False, False, True]
        assert read.fps > 0 and np.isfinite(read.fps)
