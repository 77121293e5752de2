"""How much memory training's frames take, said before any is decoded.

Training keeps every frame resized to the model's input as uint8 (`FrameSet`),
and while it is built the demos at that size are in memory too: two copies.
A data set too large for that is refused up front with the figures, instead of
the machine swapping or the process dying hours in.
"""

from __future__ import annotations

import os

from tasksuccess.demos.lazy import LazyDemos
from tasksuccess.core.errors import DataError

GIB = 1024**3
HEADROOM_BYTES = 2 * GIB  # networks, optimiser state, batches, Python itself


def available_memory_bytes() -> int | None:
    """Memory the system can give without swapping (Linux MemAvailable), None when unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as file:
            for line in file:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def frame_count(demos) -> int | None:
    """Frames in `demos` without decoding them (None when a lazy format does not say)."""
    if isinstance(demos, LazyDemos):
        return demos.frame_count()
    return int(sum(len(demo) for demo in demos))


def training_memory(groups: dict[str, object], image_size: int, views: int) -> dict:
    """The bytes training's frames need, per role ('training', 'target', ...) and in all, against what is free."""
    frame_bytes = 3 * image_size * image_size * views
    frames = {role: frame_count(demos) for role, demos in groups.items() if demos}
    known = {role: count for role, count in frames.items() if count is not None}
    copies = {role: 2 if isinstance(groups[role], LazyDemos) else 1 for role in known}
    needed = sum(count * frame_bytes * copies[role] for role, count in known.items())
    return {"frames": frames, "image_size": image_size, "views": views, "bytes": int(needed),
            "available_bytes": available_memory_bytes()}


def _frames_text(estimate: dict) -> str:
    counts = {role: count for role, count in estimate["frames"].items() if count}
    frames = sum(counts.values())
    size = estimate["image_size"]
    roles = f" ({' + '.join(f'{count:,} {role}' for role, count in counts.items())})" if len(counts) > 1 else ""
    return (f"{frames:,} frames{roles} at {size}x{size}"
            + (f" from {estimate['views']} cameras" if estimate["views"] > 1 else ""))


def describe_memory(estimate: dict) -> str:
    available = estimate["available_bytes"]
    unknown = [role for role, count in estimate["frames"].items() if count is None]
    return (f"frames in memory for training: {_frames_text(estimate)}, about {estimate['bytes'] / GIB:.2f} GiB"
            + (f" ({available / GIB:.1f} GiB free)" if available is not None else "")
            + (f"; the {' and '.join(unknown)} demos' frame counts are known only once decoded" if unknown else ""))


def check_training_memory(estimate: dict) -> None:
    available = estimate["available_bytes"]
    if available is None or estimate["bytes"] + HEADROOM_BYTES <= available:
        return
    raise DataError(
        f"training on {_frames_text(estimate)} needs about {estimate['bytes'] / GIB:.1f} GiB for its frames (plus "
        f"{HEADROOM_BYTES / GIB:.0f} GiB to train), and {available / GIB:.1f} GiB is free; use fewer demos, a "
        "smaller --image-size, or a lower --fps"
    )

