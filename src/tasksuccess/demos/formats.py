"""One entry point for every on-disk format: `read_demos(path, format="auto", **options)`.

Each format is a reader in its own file under `demos/`, registered by name with
`@register_format(name, detect=..., priority=...)` in the `FORMATS` registry, as
models register themselves: a new format is one new file, imported in
`demos/__init__.py`. `format="auto"` asks each format, lowest `priority` first,
whether the path is one of its own: the more specific layouts first (a MIME demo
folder also holds videos), the Kitchen folder layout (priority 100) last, since it
accepts any folder; the order files are imported in plays no part. A reader's
options are its keyword parameters with defaults; each needs a line in
`option_help=` when it registers (an undocumented one fails there), and the CLI's
reader flags come from them. tests/demos/test_formats.py loops over every
registered format.

A reader scans its layout and returns one `DemoEntry` per demo, decoded only when
loaded: `read_demos(..., lazy=True)` hands them back as `LazyDemos` (one demo in
memory at a time), and `image_size=` decodes every frame straight to the size a
model reads.
"""

from __future__ import annotations

import inspect
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from tasksuccess.demos.demo import Demo
from tasksuccess.demos.lazy import DemoEntry, LazyDemos
from tasksuccess.core.errors import ConfigError, DataError
from tasksuccess.core.registry import Registry

AUTO = "auto"
DEFAULT_PRIORITY = 50  # a format that gives none: after the built-in specific layouts, before the Kitchen folder (100)
CARRIED_OPTIONS = ("fps", "camera", "labels", "success_rule")  # how frames and labels are read, not which demos


@dataclass(frozen=True)
class DemoFormat:
    name: str
    read: Callable[..., list[DemoEntry]]  # (path, **options) -> the demos found, not yet decoded
    detect: Callable[[Path], bool]  # whether a path holds this format
    description: str
    write: Callable[..., object] | None = None  # (demos, path, **options)
    reads_every_camera: bool = False  # whether its reader takes camera="all" (a model that reads every view)
    option_help: dict[str, str] = field(default_factory=dict)  # reader option -> what it does in this format

    @staticmethod
    def options(function: Callable) -> list[str]:
        """A reader's or writer's options: its parameters that have defaults."""
        return [name for name, parameter in inspect.signature(function).parameters.items()
                if parameter.default is not parameter.empty]


FORMATS = Registry[DemoFormat]("format", reserved=(AUTO,))


def register_format(name: str, *, detect: Callable[[Path], bool], description: str, write: Callable | None = None,
                    reads_every_camera: bool = False, option_help: dict[str, str] | None = None,
                    priority: float = DEFAULT_PRIORITY):
    """Decorator for a format file's reader: `read(path, option=default, ...) -> list[DemoEntry]`.

    `option_help` says what each reader option does in this format; the CLI's flags are made from it.
    `priority` says when `format="auto"` asks this format's `detect` (lower first): a layout that another
    format's detector would also accept needs a lower number than that format.
    """

    def register(read: Callable[..., list[DemoEntry]]):
        entry = DemoFormat(name, read, detect, description, write, reads_every_camera, dict(option_help or {}))
        undocumented = sorted(set(entry.options(read)) - set(entry.option_help))
        if undocumented:
            raise ValueError(f"format {name!r}: reader option(s) {', '.join(undocumented)} have no option_help")
        FORMATS.register(name, entry, priority=priority)
        return read

    return register


@dataclass(frozen=True)
class ReaderOption:
    """One reader option as the CLI offers it: the type of its value and what it does in each format that takes it."""

    name: str
    type: type
    help: str


def reader_options() -> list[ReaderOption]:
    """Every option of every registered reader; formats that say the same about an option share one sentence."""
    found: dict[str, dict[str, list[str]]] = {}
    types: dict[str, type] = {}
    for _, entry in FORMATS.items():
        hints = typing.get_type_hints(entry.read)
        for option in entry.options(entry.read):
            found.setdefault(option, {}).setdefault(entry.option_help[option], []).append(entry.name)
            hint = hints.get(option, str)
            types[option] = next((kind for kind in (float, int) if hint is kind or kind in typing.get_args(hint)), str)
    return [ReaderOption(option, types[option], "; ".join(f"{', '.join(names)}: {text}" for text, names in texts.items()))
            for option, texts in found.items()]


def writer_names() -> list[str]:
    return [name for name, entry in FORMATS.items() if entry.write is not None]


def format_names() -> list[str]:
    """The registered formats in the order `format="auto"` tries them."""
    return FORMATS.names()


def demo_format(name: str) -> DemoFormat:
    """The format `name` (an unknown one: `ConfigError` naming auto and the registered formats)."""
    return FORMATS.get(name)


def detect_format(path: str | Path) -> str:
    """The name of the first format, by priority, that recognises `path` (a folder, or a file such as a video)."""
    path = Path(path)
    if not path.exists():
        raise DataError(f"{path}: no such folder or file")
    for _, entry in FORMATS.items():
        if entry.detect(path):
            return entry.name
    if path.is_file():
        raise DataError(f"{path}: not a folder of demos nor a file of a format tasksuccess reads "
                        f"({', '.join(format_names())})")
    raise DataError(f"{path}: not a format tasksuccess reads ({', '.join(format_names())})")


def _checked_options(entry: DemoFormat, function: Callable, options: dict) -> dict:
    """Options the caller left at None mean 'the format's default'; one the format does not take is an error."""
    given = {key: value for key, value in options.items() if value is not None}
    known = entry.options(function)
    unknown = sorted(set(given) - set(known))
    if unknown:
        raise ConfigError(f"the {entry.name} format takes no option {', '.join(unknown)}"
                          f"{'; its options: ' + ', '.join(known) if known else ''}")
    return given


def find_demos(path: str | Path, format: str = AUTO, **options) -> list[DemoEntry]:
    """The demos at `path`, found but not decoded (names, frame counts where the format gives them)."""
    return _found(path, format, options)[1]


def _found(path: str | Path, format: str, options: dict) -> tuple[dict, list[DemoEntry]]:
    """How the demos at `path` are read (format and options given, for model.json), and their entries (at least one)."""
    name = detect_format(path) if format == AUTO else format
    entry = demo_format(name)
    given = _checked_options(entry, entry.read, options)
    if not Path(path).exists():
        raise DataError(f"{path}: no such folder or file")
    entries = entry.read(Path(path), **given)
    if not entries:
        raise DataError(f"{path}: no demos found in the {name} format ({entry.description})")
    return {"format": name, "options": given}, entries


def options_like(reading: dict | None, path: str | Path, format: str = AUTO, **options) -> dict:
    """Reader options for `path`: those given, and for the rest the ones a model was trained with.

    `reading` is what model.json records of the training data (`classifier.training["data"]["reading"]`).
    Only options that say how frames and labels are read (not which demos) carry
    over, and only to data of the same format, so that a model reads the camera,
    rate and labels it learned from unless told otherwise.
    """
    given = {key: value for key, value in options.items() if value is not None}
    if not reading or (detect_format(path) if format == AUTO else format) != reading.get("format"):
        return given
    carried = {key: value for key, value in (reading.get("options") or {}).items() if key in CARRIED_OPTIONS}
    return {**carried, **given}


def read_demos(path: str | Path, format: str = AUTO, *, lazy: bool = False, image_size: int | None = None,
               **options) -> list[Demo] | LazyDemos:
    """Every demo at `path` in the given format (or the one detected); options are the format's own (e.g. fps).

    `image_size` resizes frames as they decode (as a model of that size would);
    `lazy` returns the demos as a sequence that decodes each one when indexed.
    """
    _check_image_size(image_size)
    reading, entries = _found(path, format, options)
    demos = LazyDemos(entries, image_size, reading)
    return demos if lazy else list(demos)


def read_demo(path: str | Path, format: str = AUTO, *, image_size: int | None = None, **options) -> Demo:
    """The one demo at `path` (a demo folder, a folder of frames, a video file ...)."""
    _check_image_size(image_size)
    reading, entries = _found(path, format, options)
    if len(entries) != 1:
        raise DataError(f"{path}: holds {len(entries)} demos; pass one of them")
    return LazyDemos(entries, image_size, reading)[0]


def _check_image_size(image_size) -> None:
    if image_size is not None and (isinstance(image_size, bool) or not isinstance(image_size, int) or image_size < 1):
        raise ConfigError(f"image_size must be a whole number of pixels from 1 (None: frames as stored), got {image_size!r}")


def write_demos(demos: list[Demo], path: str | Path, format: str = "kitchen", **options):
    """Write demos in a format that has a writer (the Kitchen folder layout by default)."""
    entry = demo_format(format)
    if entry.write is None:
        raise ConfigError(f"the {format} format has no writer; formats that write: {', '.join(writer_names())}")
    return entry.write(demos, path, **_checked_options(entry, entry.write, options))


def non_negative_number(text) -> tuple[float | None, str]:
    """`text` as a finite number of 0 or more, or (None, what is wrong with it) for the reader's own error."""
    try:
        number = float(text)
    except (TypeError, ValueError):
        return None, "not a number"
    if not math.isfinite(number) or number < 0:
        return None, "not 0 or more"
    return number, ""


def episode_indices(episodes: str | None) -> set[int] | None:
    """`episodes="0,3,7"` as a set of indices (None: all), for the formats that hold numbered episodes."""
    if not episodes:
        return None
    try:
        return {int(value) for value in str(episodes).split(",") if value.strip()}
    except ValueError:
        raise ConfigError(f"episodes must be comma-separated episode indices, got {episodes!r}") from None
