import io
import json
import struct

import numpy as np
import pytest
from PIL import Image
from test_video import smooth_frames

from tasksuccess.demos import detect_format, read_demos
from tasksuccess.demos.rlds import masked_crc, parse_example
from tasksuccess.errors import ConfigError, DataError


def varint(value: int) -> bytes:
    out = b""
    while True:
        byte, value = value & 0x7F, value >> 7
        out += bytes([byte | (0x80 if value else 0)])
        if not value:
            return out


def field(number: int, payload: bytes) -> bytes:
    return varint(number << 3 | 2) + varint(len(payload)) + payload


def feature(values) -> bytes:
    if isinstance(values[0], bytes):
        return field(1, b"".join(field(1, value) for value in values))
    if isinstance(values[0], float):
        return field(2, field(1, struct.pack(f"<{len(values)}f", *values)))
    return field(3, field(1, b"".join(varint(value) for value in values)))


def example(features: dict) -> bytes:
    """A tf.train.Example, encoded as TensorFlow would."""
    entries = b"".join(field(1, field(1, key.encode()) + field(2, feature(values))) for key, values in features.items())
    return field(1, entries)


def record(payload: bytes) -> bytes:
    header = struct.pack("<Q", len(payload))
    return header + struct.pack("<I", masked_crc(header)) + payload + struct.pack("<I", masked_crc(payload))


def png(frame) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(frame).save(buffer, format="PNG")
    return buffer.getvalue()


def episode(length: int, first_reward: int | None, terminal: bool) -> bytes:
    frames = smooth_frames(length)
    return example({"steps/observation/image": [png(frame) for frame in frames],
                    "steps/observation/state": [0.5] * length,
                    "steps/reward": [float(first_reward is not None and t >= first_reward) for t in range(length)],
                    "steps/is_first": [int(t == 0) for t in range(length)],
                    "steps/is_terminal": [int(terminal and t == length - 1) for t in range(length)]})


def write_dataset(root):
    root.mkdir(parents=True)
    (root / "dataset_info.json").write_text(json.dumps({"name": "toy", "version": "1.0.0"}))
    (root / "features.json").write_text(json.dumps({"steps": {}}))
    (root / "toy-train.tfrecord-00000-of-00002").write_bytes(record(episode(6, 4, True)) + record(episode(5, None, False)))
    (root / "toy-train.tfrecord-00001-of-00002").write_bytes(record(episode(7, 2, True)))
    return root


def test_the_protobuf_decoder_reads_what_was_encoded():
    parsed = parse_example(example({"a": [b"x", b"yz"], "b": [1.5, -2.0], "c": [3, 0, 300]}))
    assert parsed == {"a": [b"x", b"yz"], "b": [1.5, -2.0], "c": [3, 0, 300]}


def test_episodes_read_in_shard_order_with_lossless_frames_and_each_label_rule(tmp_path):
    root = write_dataset(tmp_path / "toy" / "1.0.0")
    assert detect_format(root) == "rlds"
    demos = read_demos(root)
    assert [len(demo) for demo in demos] == [6, 5, 7]
    np.testing.assert_array_equal(demos[0].frames, smooth_frames(6))  # PNG: lossless
    assert [demo.success_index for demo in demos] == [4, None, 2]  # reward > 0 from its first step on
    terminal = read_demos(root, labels="terminal")
    assert [demo.success.tolist().count(True) for demo in terminal] == [1, 0, 1] and terminal[0].success[-1]
    assert not read_demos(root, labels="none")[0].labelled
    assert [demo.name for demo in read_demos(root, episodes="2")] == ["episode_000002"]
    assert read_demos(root, fps=5)[0].fps == 5


def test_a_corrupt_or_truncated_tfrecord_is_named(tmp_path):
    root = write_dataset(tmp_path / "toy")
    shard = root / "toy-train.tfrecord-00001-of-00002"
    data = bytearray(shard.read_bytes())
    data[40] ^= 0xFF
    shard.write_bytes(bytes(data))
    with pytest.raises(DataError, match="00001-of-00002: record 0: the payload's CRC does not match"):
        read_demos(root)
    shard.write_bytes(bytes(data[:30]))
    with pytest.raises(DataError, match="cut short"):
        read_demos(root)
    with pytest.raises(ConfigError, match="unknown RLDS label rule"):
        read_demos(root, labels="success")
