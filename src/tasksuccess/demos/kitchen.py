"""The Kitchen folder format, the paper's own layout:

    <root>/<demo>/Non-success/Im0001.png ...
    <root>/<demo>/Success/Im0042.png ...
    <root>/<demo>/demo.json            optional: fps, task, condition, ...

Frames are ordered by the natural sort of their file names across both folders
(Im2 before Im10). When the numbering restarts in each folder (the same names
appear in both), the Non-success frames come first. When the two folders name
their frames differently (frame_0001.png, done_0042.png), the frame numbers
alone give the order. A folder of plain images with no Non-success/Success
folders is read as one unlabelled demo, and a folder of such folders (raw
recordings, one folder of frames per demo) as one demo each, labelled by its
`labels.csv` (`demo,first_success_frame`, the frame's place in name order, and
optionally `success_ends_frame`; see demos/labels_file.py) where it has a row,
else unlabelled. Hidden files and folders (a leftover `.name.partial-*` of an
interrupted write among them) are never read.
"""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path

import numpy as np

from tasksuccess.demos.demo import MAX_FPS, Demo
from tasksuccess.demos.formats import register_format
from tasksuccess.demos.images import IMAGE_SUFFIXES, is_image_file, read_image, write_image
from tasksuccess.demos.labels_file import (LABELS_FILE, FirstSuccess, first_success_frame, read_labels_table,
                                           success_end_frame)
from tasksuccess.demos.lazy import DemoEntry, FrameCollector
from tasksuccess.core.errors import DataError, DataWarning
from tasksuccess.core.json_files import read_json
from tasksuccess.core.safe_outputs import output_folder

NON_SUCCESS_FOLDER = "Non-success"
SUCCESS_FOLDER = "Success"
METADATA_FILE = "demo.json"
_DEMO_KEYS = ("fps", "task", "condition")


def natural_key(name: str) -> tuple:
    """Im2 sorts before Im10: digit runs compare as numbers."""
    parts = re.split(r"(\d+)", name.lower())
    return tuple((0, int(part), "") if part.isdigit() else (1, 0, part) for part in parts if part)


def _children(folder: Path) -> list[Path]:
    """Entries of `folder` that are not hidden, with an error naming it when it cannot be listed."""
    try:
        return [child for child in folder.iterdir() if not child.name.startswith(".")]
    except OSError as error:
        raise DataError(f"{folder}: cannot be read ({error.strerror or error})") from None


def _label_folders(folder: Path) -> tuple[Path | None, Path | None]:
    """Non-success and Success sub-folders, matched ignoring case, spaces, '-' and '_'.

    Digits count, so a demo folder named failure_000 or success_2 is not taken for one.
    Two folders for one label (Success/ and success/) are refused: either choice would drop frames.
    """
    found: dict[str, list[Path]] = {"non_success": [], "success": []}
    for child in _children(folder) if folder.is_dir() else ():
        if not child.is_dir():
            continue
        squashed = re.sub(r"[\s_-]", "", child.name.lower())
        if squashed in ("nonsuccess", "notsuccess"):
            found["non_success"].append(child)
        elif squashed == "success":
            found["success"].append(child)
    for folders in found.values():
        if len(folders) > 1:
            names = " and ".join(f"{path.name}/" for path in sorted(folders))
            raise DataError(f"{folder}: has both {names} for one label; merge them into one folder")
    return (found["non_success"] or [None])[0], (found["success"] or [None])[0]


def is_demo_folder(folder: Path) -> bool:
    return any(part is not None for part in _label_folders(folder))


def _images(folder: Path | None) -> list[Path]:
    if folder is None:
        return []
    return [path for path in _children(folder) if is_image_file(path)]


def _name_template(path: Path) -> str:
    return re.sub(r"\d+", "#", path.stem.lower())


def _ordered_frames(non_success: list[Path], success: list[Path]) -> list[tuple[Path, bool]]:
    tagged = [(path, False) for path in non_success] + [(path, True) for path in success]
    if non_success and success and not {_name_template(p) for p in non_success} & {_name_template(p) for p in success}:
        return _ordered_by_frame_number(tagged, non_success[0].parent, success[0].parent)
    names_a = {natural_key(path.stem) for path in non_success}
    names_b = {natural_key(path.stem) for path in success}
    if names_a & names_b:  # the numbering restarts in each folder
        return sorted(tagged, key=lambda item: (item[1], natural_key(item[0].name)))
    return sorted(tagged, key=lambda item: natural_key(item[0].name))


def _ordered_by_frame_number(tagged: list[tuple[Path, bool]], non_success: Path, success: Path) -> list[tuple[Path, bool]]:
    """The two folders name frames differently (frame_0001, done_0042): a name sort would put one
    folder first, so the last number in each name orders the frames."""
    numbers = {}
    for path, _ in tagged:
        digits = re.findall(r"\d+", path.stem)
        if not digits:
            raise DataError(f"{path}: {non_success.name}/ and {success.name}/ name their frames differently and "
                            f"this name holds no frame number, so the frames cannot be put in time order; "
                            f"name the frames alike (Im0001.png, Im0002.png, ...)")
        numbers[path] = int(digits[-1])
    restarts = bool({numbers[p] for p, label in tagged if not label} & {numbers[p] for p, label in tagged if label})
    warnings.warn(f"{non_success.parent}: {non_success.name}/ and {success.name}/ name their frames differently "
                  f"(e.g. {tagged[0][0].name} and {tagged[-1][0].name}); ordered by the frame numbers in the names",
                  DataWarning, stacklevel=4)
    return sorted(tagged, key=lambda item: (item[1], numbers[item[0]]) if restarts else (numbers[item[0]], item[1]))


def _stack(paths: list[Path], where: Path, image_size: int | None) -> np.ndarray:
    frames = FrameCollector(image_size)
    first_shape = None
    for path in paths:
        frame = read_image(path)
        if first_shape is not None and frame.shape != first_shape:
            raise DataError(
                f"{path}: image is {frame.shape[1]}x{frame.shape[0]} but the first frame of {where} is "
                f"{first_shape[1]}x{first_shape[0]}; all frames of a demo must have one size"
            )
        first_shape = frame.shape
        frames.add(frame)
    return frames.stack()


def _read_metadata(folder: Path) -> dict:
    path = folder / METADATA_FILE
    if not path.exists():
        return {}
    if not path.is_file():
        raise DataError(f"{path}: is not a file (a demo's {METADATA_FILE} holds its fps, task and condition)")
    return read_json(path, want_object=True)


def _fps(metadata: dict, folder: Path) -> float:
    value = metadata.get("fps", 10.0)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value <= MAX_FPS:
        raise DataError(f"{folder / METADATA_FILE}: fps must be a positive finite number up to {MAX_FPS}, got {value!r}")
    return float(value)


def demo_entry(folder: str | Path, first_success: FirstSuccess | None = None) -> DemoEntry:
    """One demo folder (labelled), or a folder of plain frames (labelled by its `first_success` row, else not)."""
    folder = Path(folder)
    if not folder.exists():
        raise DataError(f"{folder}: no such folder")
    if not folder.is_dir():
        raise DataError(f"{folder}: not a folder")
    non_success, success = _label_folders(folder)
    if non_success is None and success is None:
        paths = sorted(_images(folder), key=lambda path: natural_key(path.name))
        if not paths:
            raise DataError(f"{folder}: holds no images and no {NON_SUCCESS_FOLDER}/{SUCCESS_FOLDER} folders")
        labels = None
        if first_success is not None:
            where, count = folder.parent / LABELS_FILE, len(paths)
            first = first_success_frame(first_success, count, where, folder.name)
            end = count if first is None else success_end_frame(first_success, first, count, where, folder.name)
            index = np.arange(count)
            labels = (index >= (count if first is None else first)) & (index < end)
    elif first_success is not None:
        raise DataError(f"{folder.parent / LABELS_FILE}: has a row for demo {folder.name!r}, which is labelled by its "
                        f"{NON_SUCCESS_FOLDER}/ and {SUCCESS_FOLDER}/ folders; keep one of the two")
    else:
        ordered = _ordered_frames(_images(non_success), _images(success))
        if not ordered:
            raise DataError(f"{folder}: its {NON_SUCCESS_FOLDER} and {SUCCESS_FOLDER} folders hold no images")
        paths = [path for path, _ in ordered]
        labels = np.array([label for _, label in ordered], dtype=bool)
    metadata = _read_metadata(folder)
    fps = _fps(metadata, folder)

    def load(image_size: int | None) -> Demo:
        return Demo(
            frames=_stack(paths, folder, image_size),
            success=labels,
            fps=fps,
            task=str(metadata.get("task", "")),
            condition=str(metadata.get("condition", "")),
            name=folder.name,
            source=str(folder),
            metadata={key: value for key, value in metadata.items() if key not in _DEMO_KEYS},
        )

    return DemoEntry(folder.name, str(folder), load, frames=len(paths), labelled=labels is not None)


def read_demo(folder: str | Path, image_size: int | None = None) -> Demo:
    """One demo folder (labelled), or a folder of plain frames (unlabelled)."""
    return demo_entry(folder).load(image_size)


def _holds_splits(root: Path) -> list[Path]:
    """Sub-folders of `root` that are themselves folders of demos (Train/, unseen/ ...)."""
    return sorted(
        (child for child in _children(root) if child.is_dir()
         and any(is_demo_folder(grand) for grand in _children(child) if grand.is_dir())),
        key=lambda path: natural_key(path.name),
    )


def find_demos(root: str | Path) -> list[DemoEntry]:
    """All demos under `root`, in natural order of their folder names.

    `root` may also be a single demo folder, a folder of plain frames (one
    unlabelled demo) or a folder of folders of plain frames (labels.csv). A root that holds splits (root/Train/<demo>, root/unseen/<demo>)
    is refused with the folders to pass.
    """
    root = Path(root)
    if not root.exists():
        raise DataError(f"{root}: no such folder")
    if not root.is_dir():
        raise DataError(f"{root}: not a folder")
    if is_demo_folder(root):
        return [demo_entry(root)]
    children = sorted((child for child in _children(root) if child.is_dir()), key=lambda path: natural_key(path.name))
    demo_folders = [child for child in children if is_demo_folder(child)]
    table = read_labels_table(root) or {}
    if not demo_folders and not _images(root):
        demo_folders = [child for child in children if _images(child)]  # one folder of frames per demo
    unknown = sorted(set(table) - {folder.name for folder in demo_folders})
    if unknown:
        raise DataError(f"{root / LABELS_FILE}: names demo {unknown[0]!r}, which has no folder in {root}")
    if not demo_folders:
        splits = _holds_splits(root)
        if splits:
            options = ", ".join(str(split) for split in splits)
            raise DataError(f"{root}: holds splits, not demos; pass one of them: {options}")
        if _images(root):
            return [demo_entry(root)]
        raise DataError(
            f"{root}: no demos found (a demo is a folder with {NON_SUCCESS_FOLDER}/ and {SUCCESS_FOLDER}/ image folders, "
            "or a folder of frames)"
        )
    return [demo_entry(folder, table.get(folder.name)) for folder in demo_folders]


def _write_demo_files(demo: Demo, folder: Path, image_format: str) -> None:
    (folder / NON_SUCCESS_FOLDER).mkdir(parents=True)
    (folder / SUCCESS_FOLDER).mkdir()
    digits = max(4, len(str(len(demo))))
    for index, (frame, label) in enumerate(zip(demo.frames, demo.success)):
        subfolder = SUCCESS_FOLDER if label else NON_SUCCESS_FOLDER
        write_image(folder / subfolder / f"Im{index:0{digits}d}.{image_format}", frame)
    metadata = {
        "fps": demo.fps,
        "task": demo.task,
        "condition": demo.condition,
        "num_frames": len(demo),
        "success_index": demo.success_index,
        **{key: value for key, value in demo.metadata.items() if key != "reading"},  # how it was read: not its own
    }
    (folder / METADATA_FILE).write_text(json.dumps(metadata, indent=2, default=str) + "\n", encoding="utf-8")


def _check_kitchen_writable(demo: Demo, image_format: str) -> None:
    if not demo.labelled:
        raise DataError(f"{demo.name or 'demo'}: cannot write an unlabelled demo in the Kitchen format")
    if demo.views:
        raise DataError(f"{demo.name or 'demo'}: the Kitchen format holds one camera; this demo also has "
                        f"{', '.join(demo.views)} (write a copy without views to keep only {demo.camera!r})")
    if f".{image_format.lower()}" not in IMAGE_SUFFIXES:
        raise DataError(f"image_format must be one of {', '.join(suffix[1:] for suffix in IMAGE_SUFFIXES)}, "
                        f"got {image_format!r}")


def write_demo(demo: Demo, folder: str | Path, image_format: str = "png", overwrite: bool = False) -> Path:
    """Write one labelled demo, completely or not at all; never over a folder tasksuccess did not write."""
    _check_kitchen_writable(demo, image_format)
    with output_folder(folder, "demo", overwrite) as staging:
        _write_demo_files(demo, staging, image_format)
    return Path(folder)


def write_demos(demos: list[Demo], root: str | Path, image_format: str = "png", overwrite: bool = False) -> list[Path]:
    """Write demos as <root>/<demo.name or demo_NNN>/..., completely or not at all."""
    root = Path(root)
    names = [demo.name or f"demo_{index:03d}" for index, demo in enumerate(demos)]
    if len(set(names)) != len(names):
        raise DataError(f"{root}: two demos share a name; give each demo a unique name")
    if any(name.startswith(".") or "/" in name or "\\" in name or name == ".." for name in names):
        raise DataError(f"{root}: a demo name may not start with '.' or hold a path separator")
    for demo in demos:
        _check_kitchen_writable(demo, image_format)
    with output_folder(root, "demos", overwrite) as staging:
        for demo, name in zip(demos, names):
            _write_demo_files(demo, staging / name, image_format)
    return [root / name for name in names]


# Detected last (priority 100): it accepts any folder, so every more specific layout is asked first.
register_format("kitchen", detect=lambda path: path.is_dir(), write=write_demos, priority=100,
                description="the paper's Kitchen layout: <demo>/Non-success/ and <demo>/Success/ image folders")(find_demos)
