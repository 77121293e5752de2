"""Random and mutated bytes in an RLDS folder: a clean TaskSuccessError or a correct read, nothing else.

Kinds of damage: bytes of the shard (the CRCs must catch them, so a read that
succeeds is the original); a record's payload, or one feature inside it, re-framed
with fresh CRCs (so the protobuf parser itself meets the damage; the features not
damaged must still read as they were); and features.json / dataset_info.json as
bytes or as valid JSON of a changed shape (only features.json may change the camera).
The tests' own encoder builds the records, independent of the reader's.
"""

from __future__ import annotations

import json
import struct
import tempfile
from pathlib import Path

import numpy as np
import pytest
from helpers.fuzz import mutated
from helpers.images import image_bytes
from hypothesis import given, settings
from hypothesis import strategies as st

from tasksuccess.demos import read_demos
from tasksuccess.demos.tfrecord import encode_field, encode_record, encode_varint, parse_example
from tasksuccess.core.errors import TaskSuccessError

SHARD = "toy-train.tfrecord-00000-of-00001"
STEPS = 3
PKG = "tensorflow_datasets.core.features."


def _frames(base: int) -> np.ndarray:
    return np.stack([np.full((8, 8, 3), base + 30 * step, np.uint8) for step in range(STEPS)])


CAMERAS = {"image": [_frames(10), _frames(100)], "wrist_image": [_frames(20), _frames(120)]}  # per episode
SUCCESS = [[False, False, True], [False, True, True]]
TASK = "stack the blocks"


def _episode(number: int) -> dict:
    return {"steps/observation/wrist_image": [image_bytes(frame) for frame in CAMERAS["wrist_image"][number]],
            "steps/observation/image": [image_bytes(frame) for frame in CAMERAS["image"][number]],
            "steps/reward": [0.0, float(number), 1.0],
            "steps/is_terminal": [0, 0, 1],
            "steps/language_instruction": [TASK.encode()] * STEPS}


def _example(features: dict[str, bytes]) -> bytes:
    """An Example from each key's encoded tf.train.Feature, so that one feature alone can be damaged."""
    entries = (encode_field(1, encode_field(1, key.encode()) + encode_field(2, feature)) for key, feature in features.items())
    return encode_field(1, b"".join(entries))


def _feature(values: list) -> bytes:
    """An encoded tf.train.Feature: a bytes, float or int64 list."""
    if isinstance(values[0], bytes):
        return encode_field(1, b"".join(encode_field(1, value) for value in values))
    if isinstance(values[0], float):
        return encode_field(2, encode_field(1, struct.pack(f"<{len(values)}f", *values)))
    return encode_field(3, encode_field(1, b"".join(encode_varint(value) for value in values)))


FEATURES = [{key: _feature(values) for key, values in _episode(number).items()} for number in range(2)]
PAYLOADS = [_example(features) for features in FEATURES]
_IMAGE = {"pythonClassName": PKG + "image_feature.Image", "image": {"dtype": "uint8", "encodingFormat": "png"}}
TREES = {
    "features.json": {"featuresDict": {"features": {"steps": {"sequence": {"feature": {"featuresDict": {"features": {
        "observation": {"featuresDict": {"features": {"image": _IMAGE, "wrist_image": _IMAGE}}},
        "language_instruction": {"text": {}}}}}}}}}},
    "dataset_info.json": {"name": "toy", "version": "1.0.0", "splits": [{"name": "train", "shardLengths": ["2"]}]},
}
VALID = {SHARD: b"".join(encode_record(payload) for payload in PAYLOADS),
         **{name: json.dumps(tree).encode() for name, tree in TREES.items()}}
JSON_VALUES = st.recursive(st.none() | st.booleans() | st.integers(-3, 3) | st.sampled_from(
    ["", "2", "train", "image", "steps", PKG + "image_feature.Image"]) | st.text(max_size=4),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.sampled_from(
        ["image", "sequence", "feature", "featuresDict", "features", "splits", "name", "shardLengths", "x"]),
        inner, max_size=3), max_leaves=6)


@st.composite
def json_mutated(draw, tree):
    """Valid JSON of a changed shape: one node of the tree (or a key's name) replaced."""
    if isinstance(tree, (dict, list)) and tree and draw(st.integers(0, 3)):
        keys = list(tree) if isinstance(tree, dict) else list(range(len(tree)))
        key = draw(st.sampled_from(keys))
        changed = dict(tree) if isinstance(tree, dict) else list(tree)
        if isinstance(tree, dict) and draw(st.integers(0, 4)) == 0:
            changed[draw(st.sampled_from(["image", "wrist_image", "state", "steps", "x"]))] = changed.pop(key)
        else:
            changed[key] = draw(json_mutated(tree[key]))
        return changed
    return draw(JSON_VALUES)


@st.composite
def damaged_folder(draw) -> tuple[str, int | None, str | None, dict[str, bytes]]:
    """(what was damaged, the episode and feature damaged if one was, the folder's files)."""
    files = dict(VALID)
    kind = draw(st.sampled_from(("shard", "payload", "feature", "features.json", "dataset_info.json")))
    number = key = None
    if kind in ("payload", "feature"):
        number = draw(st.integers(0, 1))
        payloads = list(PAYLOADS)
        if kind == "payload":
            payloads[number] = draw(st.one_of(st.binary(max_size=256), mutated(PAYLOADS[number])))
        else:
            key = draw(st.sampled_from(sorted(FEATURES[number])))
            original = FEATURES[number][key]
            payloads[number] = _example({**FEATURES[number], key: draw(st.one_of(st.binary(max_size=64),
                                                                                 mutated(original)))})
        files[SHARD] = b"".join(encode_record(payload) for payload in payloads)
    elif kind == "shard":
        files[SHARD] = draw(st.one_of(st.binary(max_size=256), mutated(VALID[SHARD])))
    else:
        files[kind] = draw(st.one_of(st.binary(max_size=256), mutated(VALID[kind]),
                                     json_mutated(TREES[kind]).map(lambda tree: json.dumps(tree).encode())))
    return kind, number, key, files


@pytest.mark.filterwarnings("ignore:.*cameras image, wrist_image; reading:tasksuccess.core.errors.DataWarning")
def test_the_fuzzed_folder_reads_as_built():
    assert [parse_example(payload) for payload in PAYLOADS] == [_episode(number) for number in range(2)]
    demos = _read(VALID)
    assert [demo.success.tolist() for demo in demos] == SUCCESS and {demo.task for demo in demos} == {TASK}


def _read(files: dict[str, bytes]):
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder) / "toy" / "1.0.0"
        root.mkdir(parents=True)
        for name, data in files.items():
            (root / name).write_bytes(data)
        return read_demos(root)


@pytest.mark.filterwarnings("ignore:.*cameras image, wrist_image; reading:tasksuccess.core.errors.DataWarning")
@settings(max_examples=200, derandomize=True, deadline=None, database=None)
@given(damaged_folder())
def test_the_rlds_reader_survives_random_and_mutated_bytes(damage):
    kind, damaged, key, files = damage
    try:
        demos = _read(files)
    except TaskSuccessError:
        return
    for demo in demos:
        assert demo.frames.dtype == np.uint8 and demo.frames.ndim == 4 and demo.frames.shape[-1] == 3
        assert demo.success is None or demo.success.shape == (len(demo),)
        assert isinstance(demo.task, str) and demo.camera in CAMERAS
    if kind == "payload":  # the parser read whatever the damaged protobuf holds: only its shape is known
        return
    assert len(demos) == 2  # the CRCs and dataset_info.json's shard lengths let no lost or changed record through
    for number, demo in enumerate(demos):
        hit = set() if number != damaged else {key}  # a damaged feature: every other one must read as it was
        assert kind == "features.json" or demo.camera == "image"  # only features.json may change the camera
        if f"steps/observation/{demo.camera}" not in hit:
            np.testing.assert_array_equal(demo.frames, CAMERAS[demo.camera][number])
        if not hit & {"steps/reward", "steps/is_terminal"}:
            assert demo.success.tolist() == SUCCESS[number]
        if "steps/language_instruction" not in hit:
            assert demo.task == TASK
