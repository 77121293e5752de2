"""Jobs one after another in this process, or in local worker processes; results in the order they finish.

Both pools offer `map(function, jobs)`, which yields (job, result, error) per job: a job
that raises an `Exception` gives its error and the others go on; anything else (a
KeyboardInterrupt) stops the run.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from multiprocessing import get_context


def cores() -> int:
    """The cores this process may run on (its CPU affinity where the system has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


class Inline:
    """Jobs one after another in this process."""

    def __enter__(self):
        return self

    def __exit__(self, *exc_info) -> None:
        pass

    def map(self, function, jobs) -> Iterator[tuple[object, object, BaseException | None]]:
        for job in jobs:
            try:
                yield job, function(job), None
            except Exception as error:  # noqa: BLE001 - one failed job does not stop the others
                yield job, None, error


class Processes:
    """Jobs in `workers` local processes (spawned, so nothing of this process's state is shared), each started with
    `initializer(*initargs)`. On leaving, the pool waits for its processes, unless an error ends the block and
    `wait_on_error` is false."""

    def __init__(self, workers: int, initializer: Callable | None = None, initargs: tuple = (),
                 wait_on_error: bool = False) -> None:
        self.pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"),
                                        initializer=initializer, initargs=initargs)
        self.wait_on_error = wait_on_error

    def __enter__(self):
        return self

    def __exit__(self, *exc_info) -> None:
        self.pool.shutdown(wait=self.wait_on_error or exc_info[0] is None, cancel_futures=True)

    def map(self, function, jobs):
        futures: dict[Future, object] = {self.pool.submit(function, job): job for job in jobs}
        yield from as_finished(futures)


def as_finished(futures: dict[Future, object]):
    """(job, result, error) of each future (`futures` maps each to its job), in the order they finish."""
    pending = set(futures)
    while pending:
        done, pending = wait(pending, return_when=FIRST_COMPLETED)
        for future in done:
            error = future.exception()
            if error is not None and not isinstance(error, Exception):
                raise error
            yield futures[future], None if error else future.result(), error
