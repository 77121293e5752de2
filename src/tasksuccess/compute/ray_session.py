"""A connection to an existing Ray cluster (`--ray ADDRESS`; `pip install 'tasksuccess[ray]'`)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from tasksuccess.core.errors import ConfigError

INSTALL = "pip install 'tasksuccess[ray]'"


def ray_module():
    """Ray, or one line saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ConfigError(f"--ray needs Ray, an optional extra: {INSTALL}") from None
    return ray


@contextmanager
def ray_session(address: str, runtime_env: dict | None = None) -> Iterator:
    """Ray, connected to the cluster at `address` (with `runtime_env` for its tasks) for the block; a Ray session the
    caller had opened before stays theirs, one opened here is shut down at the end."""
    ray = ray_module()
    connected_here = not ray.is_initialized()
    try:
        ray.init(address=address, log_to_driver=False, ignore_reinit_error=True, runtime_env=runtime_env)
    except (ConnectionError, RuntimeError, ValueError) as error:
        raise ConfigError(f"--ray {address}: cannot connect to a Ray cluster there ({error})") from None
    try:
        yield ray
    finally:
        if connected_here:
            ray.shutdown()
