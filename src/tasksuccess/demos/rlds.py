"""RLDS / Open X-Embodiment episodes from TFDS folders, read without TensorFlow.

A TFDS folder holds `dataset_info.json`, `features.json` and shards named
`<name>-<split>.tfrecord-NNNNN-of-MMMMM`. Each record is one episode: the
TFRecord framing (uint64 length, masked CRC32C of the length, the payload, masked
CRC32C of the payload; both checked) around a `tf.train.Example` protobuf, parsed
here by hand, whose flattened keys hold the steps (`steps/observation/image`:
encoded PNG/JPEG per step, `steps/reward`, `steps/is_terminal`, ...).

Options: `camera` (the image key; default the first `steps/observation/...` key
holding encoded images), `episodes` (comma-separated indices in shard order) and
`labels`: `reward` (success from the first step with reward > 0; the default),
`terminal` (the last step of an episode that ended in a terminal state), or `none`;
`fps`, the rate the steps were recorded at (RLDS does not record one; 10 unless given).
"""

from __future__ import annotations

import functools
import io
import itertools
import struct
from pathlib import Path

import numpy as np

from tasksuccess.demos.demo import Demo
from tasksuccess.demos.formats import episode_indices, register_format
from tasksuccess.demos.lazy import DemoEntry, FrameCollector
from tasksuccess.errors import ConfigError, DataError

INFO_FILE = "dataset_info.json"
IMAGE_MAGIC = (b"\x89PNG\r\n\x1a\n", b"\xff\xd8")  # PNG, JPEG
DEFAULT_FPS = 10.0  # RLDS does not record a frame rate
LABEL_RULES = ("reward", "terminal", "none")


def _crc32c_table() -> list[int]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0x82F63B78 if crc & 1 else crc >> 1
        table.append(crc)
    return table


_TABLE = _crc32c_table()


def crc32c(data: bytes) -> int:
    try:
        import google_crc32c

        return int(google_crc32c.value(data))
    except ImportError:
        crc = 0xFFFFFFFF
        for byte in data:
            crc = _TABLE[(crc ^ byte) & 0xFF] ^ (crc >> 8)
        return crc ^ 0xFFFFFFFF


def masked_crc(data: bytes) -> int:
    crc = crc32c(data)
    return (((crc >> 15) | (crc << 17)) + 0xA282EAD8) & 0xFFFFFFFF


def _record(file, path: Path, number: int) -> bytes | None:
    """The next record's payload from an open TFRecord file (None at its end), with both CRCs checked."""
    header = file.read(12)
    if not header:
        return None
    if len(header) < 12:
        raise DataError(f"{path}: record {number} is cut short (the file is truncated)")
    (length,) = struct.unpack("<Q", header[:8])
    if masked_crc(header[:8]) != struct.unpack("<I", header[8:])[0]:
        raise DataError(f"{path}: record {number}: the length's CRC does not match (the file is corrupt)")
    payload, crc = file.read(length), file.read(4)
    if len(payload) < length or len(crc) < 4:
        raise DataError(f"{path}: record {number} is cut short (the file is truncated)")
    if masked_crc(payload) != struct.unpack("<I", crc)[0]:
        raise DataError(f"{path}: record {number}: the payload's CRC does not match (the file is corrupt)")
    return payload


def tfrecords(path: Path):
    """(offset, payload) of each record of a TFRecord file, read one record at a time."""
    try:
        with open(path, "rb") as file:
            for number in itertools.count():
                offset = file.tell()
                payload = _record(file, path, number)
                if payload is None:
                    return
                yield offset, payload
    except OSError as error:
        raise DataError(f"{path}: cannot be read ({error.strerror or error})") from None


def record_at(path: Path, offset: int, number: int) -> bytes:
    try:
        with open(path, "rb") as file:
            file.seek(offset)
            payload = _record(file, path, number)
    except OSError as error:
        raise DataError(f"{path}: cannot be read ({error.strerror or error})") from None
    if payload is None:
        raise DataError(f"{path}: record {number} is gone (the file changed since it was listed)")
    return payload


def _varint(data: bytes, offset: int) -> tuple[int, int]:
    value, shift = 0, 0
    while True:
        if offset >= len(data):
            raise ValueError("a varint runs past the end")
        byte = data[offset]
        value |= (byte & 0x7F) << shift
        offset += 1
        if not byte & 0x80:
            return value, offset
        shift += 7


def _fields(data: bytes):
    """(field number, wire type, value) of a protobuf message: bytes for length-delimited fields."""
    offset = 0
    while offset < len(data):
        tag, offset = _varint(data, offset)
        number, wire = tag >> 3, tag & 7
        if wire == 0:
            value, offset = _varint(data, offset)
        elif wire == 1:
            value, offset = data[offset : offset + 8], offset + 8
        elif wire == 2:
            length, offset = _varint(data, offset)
            value, offset = data[offset : offset + length], offset + length
        elif wire == 5:
            value, offset = data[offset : offset + 4], offset + 4
        else:
            raise ValueError(f"unsupported wire type {wire}")
        yield number, wire, value


def _feature(data: bytes) -> list:
    """A tf.train.Feature: its bytes_list (1), float_list (2) or int64_list (3) values."""
    for kind, _, inner in _fields(data):
        values = []
        for _, wire, value in _fields(inner):
            if kind == 1:
                values.append(value)
            elif kind == 2:
                values += (list(struct.unpack(f"<{len(value) // 4}f", value)) if wire == 2
                           else [struct.unpack("<f", value)[0]])
            elif kind == 3:
                if wire == 2:
                    offset = 0
                    while offset < len(value):
                        number, offset = _varint(value, offset)
                        values.append(number - (1 << 64) if number >= 1 << 63 else number)
                else:
                    values.append(value - (1 << 64) if value >= 1 << 63 else value)
        return values
    return []


def parse_example(data: bytes) -> dict[str, list]:
    """A tf.train.Example as {key: values}."""
    features = {}
    for number, _, message in _fields(data):  # Example.features = 1
        if number != 1:
            continue
        for entry_number, _, entry in _fields(message):  # Features.feature (map entries) = 1
            if entry_number != 1:
                continue
            key, value = None, b""
            for field, _, content in _fields(entry):
                if field == 1:
                    key = content.decode("utf-8")
                elif field == 2:
                    value = content
            if key is not None:
                features[key] = _feature(value)
    return features


def shards(path: Path) -> list[Path]:
    from tasksuccess.demos.folder import natural_key

    return sorted((child for child in path.iterdir() if ".tfrecord" in child.name and child.is_file()),
                  key=lambda child: natural_key(child.name))


def holds_rlds(path: Path) -> bool:
    return path.is_dir() and (path / INFO_FILE).is_file() and bool(shards(path))


def _decode_images(values: list[bytes], key: str, where: str, image_size: int | None) -> np.ndarray:
    from PIL import Image

    frames = FrameCollector(image_size)
    for step, value in enumerate(values):
        try:
            frames.add(np.asarray(Image.open(io.BytesIO(value)).convert("RGB")))
        except Exception:  # noqa: BLE001 - any undecodable image
            raise DataError(f"{where}: {key} of step {step} is not a decodable image") from None
    return frames.stack()


def _labels(example: dict, steps: int, rule: str, where: str) -> np.ndarray | None:
    if rule == "none":
        return None
    labels = np.zeros(steps, dtype=bool)
    if rule == "reward":
        if "steps/reward" not in example:
            raise DataError(f"{where}: has no steps/reward; use labels='terminal' or 'none'")
        positive = np.flatnonzero(np.asarray(example["steps/reward"], dtype=np.float64) > 0)
        if len(positive):
            labels[positive[0]:] = True
    elif rule == "terminal":
        if example.get("steps/is_terminal", [0])[-1]:
            labels[-1] = True
    else:
        raise ConfigError(f"unknown RLDS label rule {rule!r}; rules: {', '.join(LABEL_RULES)}")
    return labels


def _example(payload: bytes, where: str) -> dict:
    try:
        return parse_example(payload)
    except (ValueError, UnicodeDecodeError, struct.error) as error:
        raise DataError(f"{where}: not a tf.train.Example ({error})") from None


@register_format("rlds", detect=holds_rlds,
                 description="RLDS / Open X-Embodiment TFDS folder: dataset_info.json and *.tfrecord-* shards")
def find_rlds(path: Path, camera: str | None = None, episodes: str | None = None, labels: str = "reward",
              fps: float | None = None) -> list[DemoEntry]:
    """Every episode (or those chosen) as a demo; `fps` is the rate the steps were recorded at (RLDS does not say)."""
    if labels not in LABEL_RULES:
        raise ConfigError(f"unknown RLDS label rule {labels!r}; rules: {', '.join(LABEL_RULES)}")
    chosen = episode_indices(episodes)
    entries, index = [], 0

    def load(shard: Path, offset: int, number: int, index: int, key: str, image_size: int | None) -> Demo:
        where = f"{shard} episode {index}"
        example = _example(record_at(shard, offset, number), where)
        frames = _decode_images(example[key], key, where, image_size)
        return Demo(frames, _labels(example, len(frames), labels, where), fps=fps or DEFAULT_FPS,
                    name=f"episode_{index:06d}", source=where, camera=key.removeprefix("steps/observation/"),
                    metadata={"format": "rlds", "labels": labels,
                              "terminal": bool(example.get("steps/is_terminal", [0])[-1])})

    for shard in shards(path):
        for number, (offset, payload) in enumerate(tfrecords(shard)):
            if chosen is None or index in chosen:
                where = f"{shard} episode {index}"
                example = _example(payload, where)
                images = [key for key, values in example.items() if key.startswith("steps/observation/")
                          and values and isinstance(values[0], bytes) and values[0].startswith(IMAGE_MAGIC)]
                key = camera or (images[0] if images else None)
                if key is None or key not in example:
                    raise ConfigError(f"{where}: no image key {camera!r}; image keys: {', '.join(images) or 'none'}")
                _labels(example, len(example[key]), labels, where)  # a missing reward is an error now, not later
                entries.append(DemoEntry(f"episode_{index:06d}", where,
                                         functools.partial(load, shard, offset, number, index, key),
                                         frames=len(example[key])))
            index += 1
    if chosen is not None and index and max(chosen) >= index:
        raise ConfigError(f"no episode {max(chosen)} in {path} ({index} episodes)")
    if not entries:
        raise DataError(f"{path}: holds no episodes")
    return entries
