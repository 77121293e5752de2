"""TFRecord files and `tf.train.Example` protobufs, read (and written, for tests and small tools) without TensorFlow.

A TFRecord record is a uint64 length, the masked CRC32C of the length, the payload
and the masked CRC32C of the payload; both CRCs are checked. An Example maps
feature names to lists of bytes, floats or integers; the protobuf wire format is
parsed here by hand, strictly (a field that runs past its message is an error).
"""

from __future__ import annotations

import itertools
import os
import struct
from pathlib import Path

from tasksuccess.core.errors import DataError

# ---- TFRecord framing --------------------------------------------------------------------------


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


def encode_record(payload: bytes) -> bytes:
    """One TFRecord record around `payload` (the inverse of the reader, for tests and small tools)."""
    header = struct.pack("<Q", len(payload))
    return header + struct.pack("<I", masked_crc(header)) + payload + struct.pack("<I", masked_crc(payload))


def _record(file, path: Path, number: int, size: int) -> bytes | None:
    """The next record's payload from an open TFRecord file of `size` bytes (None at its end), both CRCs checked.

    The length is checked against what is left of the file before anything is read,
    so a corrupt length (2**62) is an error that names the record, not a MemoryError.
    """
    header = file.read(12)
    if not header:
        return None
    if len(header) < 12:
        raise DataError(f"{path}: record {number} is cut short (the file is truncated)")
    (length,) = struct.unpack("<Q", header[:8])
    if masked_crc(header[:8]) != struct.unpack("<I", header[8:])[0]:
        if number == 0 and header.startswith(b"\x1f\x8b"):
            raise DataError(f"{path}: is gzip-compressed; decompress it (gunzip) to read its records")
        raise DataError(f"{path}: record {number}: the length's CRC does not match (the file is corrupt)")
    left = size - file.tell()
    if length + 4 > left:
        raise DataError(f"{path}: record {number} is cut short: its header says {length} bytes, the file has "
                        f"{max(left - 4, 0)} left (the file is truncated or corrupt)")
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
            size = os.fstat(file.fileno()).st_size
            for number in itertools.count():
                offset = file.tell()
                payload = _record(file, path, number, size)
                if payload is None:
                    return
                yield offset, payload
    except OSError as error:
        raise DataError(f"{path}: cannot be read ({error.strerror or error})") from None


def record_at(path: Path, offset: int, number: int) -> bytes:
    try:
        with open(path, "rb") as file:
            size = os.fstat(file.fileno()).st_size
            file.seek(offset)
            payload = _record(file, path, number, size)
    except OSError as error:
        raise DataError(f"{path}: cannot be read ({error.strerror or error})") from None
    if payload is None:
        raise DataError(f"{path}: record {number} is gone (the file changed since it was listed)")
    return payload


# ---- tf.train.Example protobuf -----------------------------------------------------------------


def _varint(data: bytes, offset: int) -> tuple[int, int]:
    value, shift = 0, 0
    while True:
        if offset >= len(data):
            raise ValueError("a varint runs past the end")
        if shift > 63:
            raise ValueError("a varint is longer than 10 bytes")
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
        elif wire in (1, 2, 5):
            if wire == 2:
                length, offset = _varint(data, offset)
            else:
                length = 8 if wire == 1 else 4
            value, offset = data[offset : offset + length], offset + length
            if offset > len(data):
                raise ValueError(f"field {number} runs past the end of its message")
        else:
            raise ValueError(f"unsupported wire type {wire}")
        yield number, wire, value


def _signed(value: int) -> int:
    value &= (1 << 64) - 1
    return value - (1 << 64) if value >= 1 << 63 else value


def _feature(data: bytes) -> list:
    """A tf.train.Feature: its bytes_list (1), float_list (2) or int64_list (3) values (a oneof: the last kind wins)."""
    values, kind = [], None
    for number, wire, inner in _fields(data):
        if number not in (1, 2, 3):
            continue  # an unknown field, skipped as protobuf does
        if wire != 2:
            raise ValueError(f"Feature field {number} has wire type {wire}")
        if number != kind:
            values, kind = [], number
        for field, wire, value in _fields(inner):
            if field != 1:
                continue
            if kind == 1 and wire == 2:
                values.append(bytes(value))
            elif kind == 2 and wire == 2 and len(value) % 4 == 0:
                values += struct.unpack(f"<{len(value) // 4}f", value)
            elif kind == 2 and wire == 5:
                values.append(struct.unpack("<f", value)[0])
            elif kind == 3 and wire == 2:
                offset = 0
                while offset < len(value):
                    item, offset = _varint(value, offset)
                    values.append(_signed(item))
            elif kind == 3 and wire == 0:
                values.append(_signed(value))
            else:
                raise ValueError(f"a {('bytes', 'float', 'int64')[kind - 1]} list holds a value of wire type {wire}"
                                 f"{' and a length that is not a multiple of 4' if wire == 2 else ''}")
    return values


def parse_example(data: bytes) -> dict[str, list]:
    """A tf.train.Example as {key: values}."""
    features = {}
    for number, wire, message in _fields(data):  # Example.features = 1
        if number != 1:
            continue
        if wire != 2:
            raise ValueError(f"Example.features has wire type {wire}")
        for entry_number, entry_wire, entry in _fields(message):  # Features.feature (map entries) = 1
            if entry_number != 1:
                continue
            if entry_wire != 2:
                raise ValueError(f"a Features entry has wire type {entry_wire}")
            key, value = "", b""
            for field, field_wire, content in _fields(entry):
                if field in (1, 2) and field_wire != 2:
                    raise ValueError(f"a Features entry's field {field} has wire type {field_wire}")
                if field == 1:
                    key = content.decode("utf-8")
                elif field == 2:
                    value = content
            features[key] = _feature(value)
    return features


def encode_varint(value: int) -> bytes:
    value &= (1 << 64) - 1
    out = b""
    while True:
        byte, value = value & 0x7F, value >> 7
        out += bytes([byte | (0x80 if value else 0)])
        if not value:
            return out


def encode_field(number: int, payload: bytes) -> bytes:
    return encode_varint(number << 3 | 2) + encode_varint(len(payload)) + payload


def encode_example(features: dict[str, list]) -> bytes:
    """A tf.train.Example holding `features` ({key: bytes, floats or ints}), as TensorFlow encodes it.

    The inverse of `parse_example`, for tests and small tools: a key's values are a
    bytes list, a float list or an int64 list after the type of its first value.
    """
    entries = b""
    for key, values in features.items():
        if values and isinstance(values[0], (bytes, bytearray)):
            feature = encode_field(1, b"".join(encode_field(1, bytes(value)) for value in values))
        elif values and isinstance(values[0], float):
            feature = encode_field(2, encode_field(1, struct.pack(f"<{len(values)}f", *values)))
        else:
            feature = encode_field(3, encode_field(1, b"".join(encode_varint(int(value)) for value in values)))
        entries += encode_field(1, encode_field(1, key.encode("utf-8")) + encode_field(2, feature))
    return encode_field(1, entries)
