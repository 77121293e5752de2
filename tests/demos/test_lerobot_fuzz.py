"""Random and mutated LeRobot metadata and parquet files: a clean TaskSuccessError or a correct read, nothing else.

One small v3.0 dataset (a video camera and an image camera, two episodes) is
written once with uncompressed parquet, so that flipped bytes change values
rather than only break a compressed page. Each example changes one file of a
copy: random bytes, mutated bytes, one JSON value of meta/info.json, or one
column of a parquet file (new values of any type, dropped, renamed, or its rows
reordered or cut), then reads every camera of every episode.
"""

from __future__ import annotations

import io
import json
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from helpers.files import file_digests
from helpers.fuzz import mutated
from helpers.images import image_bytes, smooth_frames
from hypothesis import given, settings
from hypothesis import strategies as st

from tasksuccess.core.errors import TaskSuccessError
from tasksuccess.demos import read_demos
from tasksuccess.demos.video_files import write_video

TOP, WRIST = "observation.images.top", "observation.images.wrist"
LENGTHS = (4, 3)
INFO = "meta/info.json"
DATA = "data/chunk-000/file-000.parquet"
EPISODES = "meta/episodes/chunk-000/file-000.parquet"
TASKS = "meta/tasks.parquet"
PARQUETS = (DATA, EPISODES, TASKS)


def _write(path: Path, columns: dict) -> None:
    pq.write_table(pa.table(columns), path, compression="none")


def write_dataset(root: Path) -> None:
    frames = smooth_frames(sum(LENGTHS), size=16)
    for folder in ("meta/episodes/chunk-000", "data/chunk-000", f"videos/{TOP}/chunk-000"):
        (root / folder).mkdir(parents=True)
    features = {TOP: {"dtype": "video", "shape": [16, 16, 3]}, WRIST: {"dtype": "image", "shape": [16, 16, 3]},
                "next.success": {"dtype": "bool", "shape": [1]}}
    info = {"codebase_version": "v3.0", "fps": 10, "features": features, "chunks_size": 1000, "total_episodes": 2,
            "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
            "video_path": "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"}
    (root / INFO).write_text(json.dumps(info))
    episodes = [index for index, length in enumerate(LENGTHS) for _ in range(length)]
    frame_index = [t for length in LENGTHS for t in range(length)]
    _write(root / DATA, {"episode_index": episodes, "frame_index": frame_index,
                         "timestamp": [t / 10 for t in frame_index], "index": list(range(len(episodes))),
                         "task_index": [0] * len(episodes),
                         "next.success": [t >= 2 for t in frame_index],
                         WRIST: [{"bytes": image_bytes(frame), "path": None} for frame in frames]})
    write_video(root / "videos" / TOP / "chunk-000" / "file-000.mp4", frames, fps=10)
    _write(root / EPISODES, {"episode_index": [0, 1], "length": list(LENGTHS), "data/chunk_index": [0, 0],
                             "data/file_index": [0, 0], f"videos/{TOP}/chunk_index": [0, 0],
                             f"videos/{TOP}/file_index": [0, 0], f"videos/{TOP}/from_timestamp": [0.0, 0.4]})
    _write(root / TASKS, {"task_index": [0], "task": ["fuzz"]})


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("lerobot") / "dataset"
    write_dataset(root)
    demos = read_demos(root, camera="all")  # the unmutated dataset reads
    assert [len(demo) for demo in demos] == list(LENGTHS) and demos[0].cameras == [TOP, WRIST]
    return root


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-(10**30), 10**30) | st.floats() | st.text(max_size=12)
    | st.sampled_from(["v3.0", "v2.1", "../../x", "/etc/passwd", "{chunk_index", "{video_key:99d}", "video", "image"]),
    lambda children: st.lists(children, max_size=3) | st.dictionaries(st.text(max_size=6), children, max_size=3),
    max_leaves=6,
)


@st.composite
def info_edit(draw, info: dict):
    """meta/info.json with one value (top level, a feature, or a feature's field) replaced or removed."""
    info = json.loads(json.dumps(info))
    where = draw(st.sampled_from(["top", "feature", "field"]))
    if where == "top":
        owner, key = info, draw(st.sampled_from(sorted(info) + ["video_path", "fps", "features"]))
    elif where == "feature":
        owner, key = info["features"], draw(st.sampled_from(sorted(info["features"])))
    else:
        owner, key = info["features"][draw(st.sampled_from([TOP, WRIST]))], draw(st.sampled_from(["dtype", "shape"]))
    if draw(st.integers(0, 4)) == 0:
        owner.pop(key, None)
    else:
        owner[key] = draw(JSON_VALUES)
    return json.dumps(info).encode()


ELEMENTS = (st.integers(-(2**63), 2**63 - 1), st.integers(-3, 12), st.floats(), st.text(max_size=5), st.booleans(),
            st.binary(max_size=8), st.lists(st.integers(0, 3), max_size=2))


@st.composite
def parquet_edit(draw, columns: dict):
    """The parquet's columns with one replaced (values of one type, some missing), dropped, renamed, or rows changed."""
    columns = {key: list(values) for key, values in columns.items()}
    rows = len(next(iter(columns.values())))
    key = draw(st.sampled_from(sorted(columns)))
    action = draw(st.sampled_from(("values", "values", "drop", "rename", "reorder", "cut")))
    if action == "values":
        element = draw(st.sampled_from(ELEMENTS))
        columns[key] = draw(st.lists(element | st.none(), min_size=rows, max_size=rows))
    elif action == "drop":
        del columns[key]
    elif action == "rename":
        columns[draw(st.text(max_size=8).filter(lambda name: name not in columns))] = columns.pop(key)
    elif action == "reorder":
        order = draw(st.permutations(range(rows)))
        columns = {name: [values[row] for row in order] for name, values in columns.items()}
    else:
        kept = draw(st.integers(0, rows - 1))
        columns = {name: values[:kept] for name, values in columns.items()}
    try:
        buffer = io.BytesIO()
        pq.write_table(pa.table(columns), buffer, compression="none")
    except (pa.ArrowException, ValueError, TypeError, OverflowError):  # values pyarrow cannot hold: keep the original
        return None
    return buffer.getvalue()


@st.composite
def dataset_change(draw, base: Path) -> tuple[str, bytes]:
    target = draw(st.sampled_from((INFO, DATA, EPISODES, INFO, DATA, EPISODES, TASKS)))  # tasks only name the task
    original = (base / target).read_bytes()
    kinds = [st.binary(max_size=256), mutated(original)]
    if target == INFO:
        kinds.append(info_edit(json.loads(original)))
        kinds.append(info_edit(json.loads(original)))  # JSON values most often: they reach the checks
    else:
        kinds.append(parquet_edit(pq.read_table(base / target).to_pydict()))
        kinds.append(parquet_edit(pq.read_table(base / target).to_pydict()))
    content = draw(st.one_of(kinds))
    return target, original if content is None else content


@settings(max_examples=200, derandomize=True, deadline=None, database=None)
@given(data=st.data())
def test_the_lerobot_reader_survives_random_and_mutated_metadata_and_parquet(base, data):
    target, content = data.draw(dataset_change(base))
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder) / "dataset"
        shutil.copytree(base, root)
        (root / target).write_bytes(content)
        before = file_digests(root)
        try:
            demos = read_demos(root, camera="all")
        except TaskSuccessError as error:
            assert "\n" not in str(error), str(error)
            demos = None
        assert file_digests(root) == before  # reading changes nothing
    for demo in demos or []:
        assert demo.frames.dtype == np.uint8 and demo.frames.ndim == 4 and demo.frames.shape[-1] == 3
        assert len(demo) >= 1 and demo.cameras[0] in (TOP, WRIST) and set(demo.cameras) <= {TOP, WRIST}
        assert demo.success is None or demo.success.shape == (len(demo),)
        assert demo.fps > 0 and np.isfinite(demo.fps)
        assert demo.metadata["cameras"] == demo.cameras
