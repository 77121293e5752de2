"""Hypothesis strategies the fuzz tests share."""

from __future__ import annotations

from hypothesis import strategies as st


@st.composite
def mutated(draw, original: bytes, fewest: int = 0, most: int = 8) -> bytes:
    """The bytes with `fewest` to `most` of them replaced, inserted or deleted, and perhaps cut short."""
    data = bytearray(original)
    for _ in range(draw(st.integers(fewest, most))):
        position = draw(st.integers(0, max(0, len(data) - 1)))
        action = draw(st.sampled_from(("replace", "insert", "delete")))
        byte = draw(st.integers(0, 255))
        if action == "insert" or not data:
            data.insert(position, byte)
        elif action == "replace":
            data[position] = byte
        else:
            del data[position]
    if draw(st.booleans()):
        data = data[: draw(st.integers(0, len(data)))]
    return bytes(data)
