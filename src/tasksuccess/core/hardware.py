"""Choosing the device and numeric precision that training and inference run in."""

from __future__ import annotations

import numbers
import os
import time
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path

import torch

from tasksuccess.core.errors import ConfigError

BF16_AGREEMENT = 0.995  # share of frames whose decision bf16 must keep for precision="auto" to use it (and INT8's bar)


def resolve_device(device: str) -> torch.device:
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError(f"device={device!r} asked for, but no CUDA GPU is available")
    return torch.device(device)


@lru_cache(maxsize=1)
def cpu_has_fast_bf16() -> bool:
    """AMX or AVX-512-BF16: bf16 autocast runs our convolutions 2-3x faster than fp32 there."""
    try:
        flags = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    return "amx_bf16" in flags or "avx512_bf16" in flags


def resolve_precision(precision: str, device: torch.device) -> torch.dtype | None:
    """The autocast dtype, or None for plain fp32."""
    if precision == "fp32":
        return None
    if precision == "bf16":
        return torch.bfloat16
    if device.type == "cuda":
        return torch.bfloat16 if torch.cuda.is_bf16_supported() else None
    return torch.bfloat16 if cpu_has_fast_bf16() else None


def autocast(device: torch.device, dtype: torch.dtype | None):
    return torch.autocast(device_type=device.type, dtype=dtype or torch.float32, enabled=dtype is not None)


def usable_cores() -> int:
    """The cores this process may run on: its CPU affinity, capped by a cgroup CPU quota (a container's limit)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    quota = cgroup_cpu_quota()
    return max(1, min(cores, int(quota)) if quota else cores)


def cgroup_cpu_quota(root: Path = Path("/sys/fs/cgroup")) -> float | None:
    """Cores' worth of CPU time the cgroup allows (cgroup v2 `cpu.max`, or v1's quota and period), None if unlimited."""
    try:
        quota, period = (root / "cpu.max").read_text().split()[:2]
        return None if quota == "max" else float(quota) / float(period)
    except (OSError, ValueError):
        pass
    try:
        quota = float((root / "cpu" / "cpu.cfs_quota_us").read_text())
        period = float((root / "cpu" / "cpu.cfs_period_us").read_text())
        return None if quota <= 0 else quota / period
    except (OSError, ValueError):
        return None


def free_cores(load: float | None = None) -> int:
    """What threads="auto" uses: the usable cores less those other processes keep busy now, at least one.
    Threads beyond the free cores spin against the busy ones and slow every frame (benchmarks/README.md,
    "Inference backends": 27 -> 0.3 frames/s beside two busy loops)."""
    cores = usable_cores()
    return max(1, min(cores, round(cores - (busy_elsewhere() if load is None else load))))


def busy_elsewhere(samples: int = 5, interval: float = 0.01, loadavg: Path = Path("/proc/loadavg")) -> float:
    """Threads of other processes running now: the median of a few readings of the kernel's runnable count (this
    process's reading thread less), so that a job started a second ago counts; the one-minute load average where
    the kernel does not say."""
    readings = []
    for index in range(samples):
        try:
            running = int(loadavg.read_text().split()[3].split("/")[0])
        except (OSError, ValueError, IndexError):
            break
        readings.append(max(0, running - 1))
        if index + 1 < samples:
            time.sleep(interval)
    if readings:
        return float(sorted(readings)[len(readings) // 2])
    try:
        return os.getloadavg()[0]
    except OSError:
        return 0.0


AUTO_THREADS = "auto"


def check_threads(threads) -> None:
    """Refuse `threads` unless it is None, "auto" or a whole number of cores, before a backend quietly drops it
    (0, True) or fails deep inside a runtime (-1, "two")."""
    whole = isinstance(threads, numbers.Integral) and not isinstance(threads, bool)
    if threads is not None and threads != AUTO_THREADS and not (whole and threads >= 1):
        raise ConfigError(f"threads must be a whole number of cores, at least 1, or 'auto', got {threads!r}")


def resolve_threads(threads) -> int | None:
    """The cores to compute on: None (the runtime's own default, every core), "auto" (`free_cores` now) or a number."""
    check_threads(threads)
    return free_cores() if threads == AUTO_THREADS else None if threads is None else int(threads)


@contextmanager
def torch_threads(threads: int | None):
    """PyTorch on `threads` cores inside the block only: its thread count is one setting per process, and a backend
    or a fit that set it for good would change every other user's (a learner's, another classifier's)."""
    if threads is None:
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        yield
    finally:
        torch.set_num_threads(before)
