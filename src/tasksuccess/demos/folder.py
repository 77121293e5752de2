"""The Kitchen folder format, the paper's own layout:

    <root>/<demo>/Non-success/Im0001.png ...
    <root>/<demo>/Success/Im0042.png ...
    <root>/<demo>/demo.json            optional: fps, task, condition, ...

Frames are ordered by the natural sort of their file names across both folders
(Im2 before Im10). When the numbering restarts in each folder (the same names
appear in both), the Non-success frames come first. A folder of plain images
with no Non-success/Success folders is read as one unlabelled demo.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from tasksuccess.demos.demo import Demo
from tasksuccess.demos.images import is_image_file, read_image, write_image
from tasksuccess.errors import DataError

NON_SUCCESS_FOLDER = "Non-success"
SUCCESS_FOLDER = "Success"
METADATA_FILE = "demo.json"
_DEMO_KEYS = ("fps", "task", "condition")


def natural_key(name: str) -> tuple:
    """Im2 sorts before Im10: digit runs compare as numbers."""
    parts = re.split(r"(\d+)", name.lower())
    return tuple((0, int(part), "") if part.isdigit() else (1, 0, part) for part in parts if part)


def _label_folders(folder: Path) -> tuple[Path | None, Path | None]:
    """Non-success and Success sub-folders, matched ignoring case, spaces, '-' and '_'.

    Digits count, so a demo folder named failure_000 or success_2 is not taken for one.
    """
    non_success = success = None
    for child in folder.iterdir() if folder.is_dir() else ():
        if not child.is_dir():
            continue
        squashed = re.sub(r"[\s_-]", "", child.name.lower())
        if squashed in ("nonsuccess", "notsuccess"):
            non_success = child
        elif squashed == "success":
            success = child
    return non_success, success


def is_demo_folder(folder: Path) -> bool:
    return any(part is not None for part in _label_folders(folder))


def _images(folder: Path | None) -> list[Path]:
    if folder is None:
        return []
    return [path for path in folder.iterdir() if is_image_file(path)]


def _ordered_frames(non_success: list[Path], success: list[Path]) -> list[tuple[Path, bool]]:
    names_a = {natural_key(path.stem) for path in non_success}
    names_b = {natural_key(path.stem) for path in success}
    restarts = bool(names_a & names_b)
    tagged = [(path, False) for path in non_success] + [(path, True) for path in success]
    if restarts:
        return sorted(tagged, key=lambda item: (item[1], natural_key(item[0].name)))
    return sorted(tagged, key=lambda item: natural_key(item[0].name))


def _stack(paths: list[Path], where: Path) -> np.ndarray:
    frames = []
    for path in paths:
        frame = read_image(path)
        if frames and frame.shape != frames[0].shape:
            raise DataError(
                f"{path}: image is {frame.shape[1]}x{frame.shape[0]} but the first frame of {where} is "
                f"{frames[0].shape[1]}x{frames[0].shape[0]}; all frames of a demo must have one size"
            )
        frames.append(frame)
    return np.stack(frames)


def _read_metadata(folder: Path) -> dict:
    path = folder / METADATA_FILE
    if not path.exists():
        return {}
    try:
        metadata = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise DataError(f"{path}: not valid JSON ({error})") from None
    if not isinstance(metadata, dict):
        raise DataError(f"{path}: expected a JSON object, got {type(metadata).__name__}")
    return metadata


def read_demo(folder: str | Path) -> Demo:
    """One demo folder (labelled), or a folder of plain frames (unlabelled)."""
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
    else:
        ordered = _ordered_frames(_images(non_success), _images(success))
        if not ordered:
            raise DataError(f"{folder}: its {NON_SUCCESS_FOLDER} and {SUCCESS_FOLDER} folders hold no images")
        paths = [path for path, _ in ordered]
        labels = np.array([label for _, label in ordered], dtype=bool)
    metadata = _read_metadata(folder)
    try:
        fps = float(metadata.get("fps", 10.0))
    except (TypeError, ValueError):
        raise DataError(f"{folder / METADATA_FILE}: fps must be a number, got {metadata.get('fps')!r}") from None
    return Demo(
        frames=_stack(paths, folder),
        success=labels,
        fps=fps,
        task=str(metadata.get("task", "")),
        condition=str(metadata.get("condition", "")),
        name=folder.name,
        source=str(folder),
        metadata={key: value for key, value in metadata.items() if key not in _DEMO_KEYS},
    )


def _holds_splits(root: Path) -> list[Path]:
    """Sub-folders of `root` that are themselves folders of demos (Train/, unseen/ ...)."""
    return sorted(
        (child for child in root.iterdir() if child.is_dir() and any(is_demo_folder(grand) for grand in child.iterdir() if grand.is_dir())),
        key=lambda path: natural_key(path.name),
    )


def read_demos(root: str | Path) -> list[Demo]:
    """All demos under `root`, in natural order of their folder names.

    `root` may also be a single demo folder. A root that holds splits
    (root/Train/<demo>, root/unseen/<demo>) is refused with the folders to pass.
    """
    root = Path(root)
    if not root.exists():
        raise DataError(f"{root}: no such folder")
    if not root.is_dir():
        raise DataError(f"{root}: not a folder")
    if is_demo_folder(root):
        return [read_demo(root)]
    children = sorted((child for child in root.iterdir() if child.is_dir()), key=lambda path: natural_key(path.name))
    demo_folders = [child for child in children if is_demo_folder(child)]
    if not demo_folders:
        splits = _holds_splits(root)
        if splits:
            options = ", ".join(str(split) for split in splits)
            raise DataError(f"{root}: holds splits, not demos; pass one of them: {options}")
        raise DataError(
            f"{root}: no demos found (a demo is a folder with {NON_SUCCESS_FOLDER}/ and {SUCCESS_FOLDER}/ image folders)"
        )
    return [read_demo(folder) for folder in demo_folders]


def write_demo(demo: Demo, folder: str | Path, image_format: str = "png") -> Path:
    """Write one labelled demo; refuses to write over an existing, non-empty folder."""
    folder = Path(folder)
    if not demo.labelled:
        raise DataError(f"{demo.name or 'demo'}: cannot write an unlabelled demo in the Kitchen format")
    if folder.exists() and any(folder.iterdir()):
        raise DataError(f"{folder}: already exists and is not empty; refusing to overwrite it")
    (folder / NON_SUCCESS_FOLDER).mkdir(parents=True, exist_ok=True)
    (folder / SUCCESS_FOLDER).mkdir(parents=True, exist_ok=True)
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
        **demo.metadata,
    }
    (folder / METADATA_FILE).write_text(json.dumps(metadata, indent=2, default=str) + "\n")
    return folder


def write_demos(demos: list[Demo], root: str | Path, image_format: str = "png") -> list[Path]:
    """Write demos as <root>/<demo.name or demo_NNN>/..."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    names = [demo.name or f"demo_{index:03d}" for index, demo in enumerate(demos)]
    if len(set(names)) != len(names):
        raise DataError(f"{root}: two demos share a name; give each demo a unique name")
    return [write_demo(demo, root / name, image_format) for demo, name in zip(demos, names)]
