"""Progress of long work: a live bar on a terminal, a few plain lines in a log.

tqdm redraws its bar many times a second; written to a file or a CI log that is
a flood of carriage-return-joined updates. Off a terminal, `progress_bar` gives
the same interface printing one plain line at each quarter of the work and one
at the end, so a log of a whole training run stays readable.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable, Iterator

from tqdm.auto import tqdm

PLAIN_LINES = 4  # plain lines per bar off a terminal, besides the last one


def progress_bar(iterable: Iterable | None = None, *, total: int | None = None, desc: str = "", unit: str = "it",
                 enabled: bool = True, file=None, initial: int = 0):
    """A tqdm bar when `file` (standard error by default) is a terminal; plain lines when not.

    `initial` counts work done before (a resumed run), left out of the bar's rate."""
    file = file or sys.stderr
    if enabled and not _is_terminal(file):
        return PlainProgress(iterable, total=total, desc=desc, unit=unit, file=file, initial=initial)
    return tqdm(iterable, total=total, desc=desc, unit=unit, disable=not enabled, file=file, initial=initial)


def _is_terminal(file) -> bool:
    try:
        return file.isatty()
    except (AttributeError, ValueError):
        return False


class PlainProgress:
    """The part of tqdm's interface this project uses, printing a line per quarter of the work."""

    def __init__(self, iterable: Iterable | None = None, *, total: int | None = None, desc: str = "",
                 unit: str = "it", file=None, initial: int = 0) -> None:
        self.iterable = iterable
        self.total = total if total is not None else (len(iterable) if hasattr(iterable, "__len__") else None)
        self.desc, self.unit, self.file = desc, unit, file or sys.stderr
        self.n, self.postfix, self.closed = initial, "", False
        self.started = time.perf_counter()
        self._printed_at = initial * PLAIN_LINES // self.total if self.total else 0

    def __iter__(self) -> Iterator:
        started = 0
        try:
            for item in self.iterable:
                started += 1
                yield item
                self.update(1)
        finally:  # a loop left by `break` ends after the work on its last item: count that item
            self.n = max(self.n, started)
            self.close()

    def __enter__(self) -> PlainProgress:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def update(self, count: int = 1) -> None:
        self.n += count
        if self.total and self.n < self.total and self.n * PLAIN_LINES // self.total > self._printed_at:
            self._printed_at = self.n * PLAIN_LINES // self.total
            self._print()

    def set_postfix(self, values: dict | None = None, **more) -> None:
        self.postfix = ", ".join(f"{key}={value}" for key, value in {**(values or {}), **more}.items())

    def set_postfix_str(self, text: str) -> None:
        self.postfix = text

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self._print()

    def _print(self) -> None:
        done = f"{self.n}/{self.total}" if self.total else f"{self.n}"
        share = f" ({100 * self.n / self.total:.0f}%)" if self.total else ""
        extra = f", {self.postfix}" if self.postfix else ""
        print(f"{self.desc}: {done} {self.unit}{share}, {time.perf_counter() - self.started:.0f} s{extra}",
              file=self.file, flush=True)
