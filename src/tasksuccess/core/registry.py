"""`Registry`: the one type behind every extension point (models, objectives, data formats, backends, decoders,
threshold rules, reward shapes, experiment data sources).

An extension is one file that registers one thing under a name, with a call or a decorator:

    DECODERS = Registry[Decoder]("decoder")

    @DECODERS.register("frame")
    class EachFrame(Decoder): ...

Looking a name up that is not there, or registering one twice, is one `ConfigError` whose message names the kind
of thing, the name and the names known (`unknown decoder 'x'; known: frame, filter`), so a typo in a CLI flag, a
plan or a saved model reads the same everywhere. Where order matters (which data format `format="auto"` tries
first), an entry says so with `priority=` (lower first) instead of relying on the order files are imported in.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Generic, TypeVar, overload

from tasksuccess.core.errors import ConfigError

T = TypeVar("T")
_ABSENT = object()


class Registry(Generic[T]):
    """Names to things of one kind.

    `kind` is the word messages use ("model", "data format" ...). `reserved` are names the callers answer themselves
    (such as "auto"): they cannot be registered and are listed first among the known names. The order of
    `names()` is explicit: entries with a `priority` first, lower first, then those without one; entries of equal
    priority (or none) in the order they registered.
    """

    def __init__(self, kind: str, *, reserved: tuple[str, ...] = ()) -> None:
        self.kind = kind
        self.reserved = tuple(reserved)
        self._entries: dict[str, tuple[T, float | None]] = {}

    @overload
    def register(self, name: str, *, priority: float | None = None) -> Callable[[T], T]: ...

    @overload
    def register(self, name: str, item: T, *, priority: float | None = None) -> T: ...

    def register(self, name, item=_ABSENT, *, priority=None):
        """Register `item` under `name` and return it; without `item`, a decorator that does so."""
        if item is _ABSENT:
            return lambda decorated: self.register(name, decorated, priority=priority)
        if not isinstance(name, str) or not name:
            raise ConfigError(f"a {self.kind} must be registered under a non-empty name, got {name!r}")
        if name in self._entries or name in self.reserved:
            reserved = f" ({name!r} is a name the callers answer themselves)" if name in self.reserved else ""
            raise ConfigError(f"{self.kind} {name!r} is registered twice{reserved}")
        if priority is not None and (isinstance(priority, bool) or not isinstance(priority, (int, float))):
            raise ConfigError(f"{self.kind} {name!r}: priority must be a number (lower first), got {priority!r}")
        self._entries[name] = (item, priority)
        return item

    def get(self, name: str) -> T:
        """The entry registered under `name`; an unknown name is a `ConfigError` naming the ones known."""
        try:
            return self._entries[name][0]
        except (KeyError, TypeError):  # TypeError: an unhashable name (a list from a JSON file) is unknown too
            raise ConfigError(f"unknown {self.kind} {name!r}; known: {self.known()}") from None

    def known(self) -> str:
        """The names a caller may give, for a message: the reserved ones, then the registered ones in order."""
        return ", ".join((*self.reserved, *self.names())) or "none registered"

    def names(self) -> list[str]:
        """The registered names in their explicit order (see the class)."""
        order = {name: index for index, name in enumerate(self._entries)}
        return sorted(self._entries, key=lambda name: (self._entries[name][1] is None, self._entries[name][1] or 0,
                                                       order[name]))

    def items(self) -> list[tuple[str, T]]:
        """(name, entry) pairs in the order of `names()`."""
        return [(name, self._entries[name][0]) for name in self.names()]

    def priority(self, name: str) -> float | None:
        """The priority `name` registered with (None: none given)."""
        self.get(name)
        return self._entries[name][1]

    def __contains__(self, name: object) -> bool:
        try:
            return name in self._entries
        except TypeError:
            return False

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}: {', '.join(self.names())})"
