"""A folder of demos as the labelling page sees it: each demo's frames and label, and where a mark is written.

A mark is written in the folder's own convention, at once and atomically:
`labels.csv` (`demo,first_success_frame`, and `success_ends_frame` where a
rollout's success ends before its last frame) beside a folder of videos or in a
folder of image folders. Nothing else of the user's is touched: a `labels.csv`
they wrote keeps its other rows and columns (and is first copied once to
`labels.csv.orig`); demos labelled some other way (Kitchen `Success/` folders, a
per-frame `<demo>.csv`, a LeRobot or RLDS data set) are shown, not changed; a
folder that cannot be written is shown read-only. With `reorganise_into`, each
image-folder demo is also copied, as marked, into the Kitchen layout there
(`<demo>/Non-success/`, `<demo>/Success/`): copies, never moves, into a new or
empty folder or one holding only such copies. A mark is checked whole (the frame,
the labels.csv it changes, the copy's destination) before anything is written.

One page per folder: a lock file (`.tasksuccess-label.lock`, naming the process
and its page) keeps a second page from writing the same labels.csv.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import socket
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tasksuccess.demos.demo import Demo
from tasksuccess.demos.kitchen import METADATA_FILE, is_demo_folder, natural_key
from tasksuccess.demos.formats import detect_format, find_demos
from tasksuccess.demos.images import is_image_file
from tasksuccess.demos.labels_file import (END_FRAME, FRAME, LABELS_FILE, UNLABELLED, FirstSuccess, read_labels_table,
                                           set_first_success)
from tasksuccess.core.errors import DataError
from tasksuccess.core.safe_outputs import check_folder, folder_kind, output_folder, process_alive, write_text_atomically

LOCK_FILE = ".tasksuccess-label.lock"
BACKUP_SUFFIX = ".orig"
STATE_FILE = ".tasksuccess-label.json"  # the labels.csv this page last wrote, to know it is ours


@dataclass
class DemoLabel:
    """Where one demo's success starts and ends (None: at its last frame) as the page knows it."""

    first_success_frame: int | None = None
    never: bool = False  # labelled: it never succeeds
    success_ends_frame: int | None = None  # the first frame after the success (a rollout that undoes the task)

    @property
    def labelled(self) -> bool:
        return self.never or self.first_success_frame is not None

    def as_json(self) -> dict:
        return {"first_success_frame": self.first_success_frame, "success_ends_frame": self.success_ends_frame,
                "never": self.never, "labelled": self.labelled}


def folder_is_writable(folder: Path) -> bool:
    """Whether a file can be made in `folder` (tried, as permissions alone do not tell for root or a read-only mount)."""
    try:
        handle, probe = tempfile.mkstemp(dir=folder, prefix=".tasksuccess-label-probe-")
    except OSError:
        return False
    os.close(handle)
    os.unlink(probe)
    return True


class LabelFolder:
    """The demos at `folder` and the labels the page reads and writes; `open()` takes the folder's lock."""

    def __init__(self, folder: str | Path, format: str = "auto", reorganise_into: str | Path | None = None) -> None:
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise DataError(f"{self.folder}: {'not a folder' if self.folder.exists() else 'no such folder'}; "
                            "give the folder that holds your demos")
        self.format = detect_format(self.folder) if format == "auto" else format
        self.entries = find_demos(self.folder, self.format)
        self.reorganise_into = Path(reorganise_into) if reorganise_into else None
        self.read_only = self._read_only_reason()
        if self.reorganise_into is not None:
            self._check_reorganise_target()
        self.labels: dict[int, DemoLabel] = {}
        self._demo: tuple[int, Demo] | None = None
        self.locked = False

    # ---- what may be written ------------------------------------------------------------------

    def _read_only_reason(self) -> str | None:
        if self.format not in ("video", "kitchen"):
            return (f"a {self.format} data set keeps its labels in its own files: the page shows them and changes "
                    "nothing (`tasksuccess relabel` writes a classifier's rewards into a LeRobot copy)")
        if self.format == "kitchen" and all(Path(entry.source) == self.folder for entry in self.entries):
            return "this is one demo's folder: open the folder that holds your demo folders to label them"
        if not folder_is_writable(self.folder):
            return f"{self.folder} cannot be written here (permissions or a read-only disk): labels are shown, not saved"
        return None

    def why_not_editable(self, index: int) -> str | None:
        """Why demo `index` cannot be marked here (None: it can)."""
        if self.read_only:
            return self.read_only
        source = Path(self.entries[index].source)
        if self.format == "video" and source.with_suffix(".csv").is_file():
            return f"labelled frame by frame in {source.with_suffix('.csv').name}; edit that file instead"
        if self.format == "kitchen" and is_demo_folder(source):
            return "labelled by its Success/ and Non-success/ folders; move frames between them to change it"
        return None

    def _check_reorganise_target(self) -> None:
        """Refuse, before the page starts, a --reorganise folder that holds anything but this page's own copies."""
        target = self.reorganise_into.resolve()
        if self.format != "kitchen" or self.read_only:
            raise DataError(f"--reorganise copies folders of frames into the Kitchen layout; {self.folder} holds "
                            f"{self.format} demos{' and is read-only here' if self.read_only else ''}")
        if target == self.folder.resolve() or target.is_relative_to(self.folder.resolve()):
            raise DataError(f"{self.reorganise_into}: inside the folder being labelled; reorganise into another folder")
        if self.reorganise_into.exists() or self.reorganise_into.is_symlink():
            if not self.reorganise_into.is_dir():
                raise DataError(f"{self.reorganise_into}: exists and is not a folder; choose another --reorganise "
                                "(nothing was written)")
            strangers = sorted(path.name for path in self.reorganise_into.iterdir() if folder_kind(path) != "demo")
            if strangers:
                raise DataError(f"{self.reorganise_into}: holds {strangers[0]}, which tasksuccess did not write; "
                                "choose a new or empty folder for --reorganise (nothing was written)")
        for index in range(len(self.entries)):
            self._reorganised_copy(index)

    def _reorganised_copy(self, index: int) -> Path:
        """Where demo `index` is copied by --reorganise, checked to be a new folder or this page's own copy."""
        return check_folder(self.reorganise_into / self.entries[index].name, "demo", overwrite=True,
                            option="--reorganise")

    # ---- the lock -----------------------------------------------------------------------------

    def open(self, page_url: str) -> None:
        """Take the folder's lock (a read-only page needs none); a live page already on it is an error."""
        if self.read_only:
            return
        path = self.folder / LOCK_FILE
        record = json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "url": page_url})
        for _ in range(2):
            try:
                handle = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                holder = self._lock_holder(path)
                if holder is not None:
                    raise DataError(f"{self.folder}: already open in another labelling page ({holder}); close that "
                                    f"one first (or delete {path} if no page is running)") from None
                path.unlink(missing_ok=True)  # left by a page that died
                continue
            with os.fdopen(handle, "w", encoding="utf-8") as file:
                file.write(record)
            self.locked = True
            return

    @staticmethod
    def _lock_holder(path: Path) -> str | None:
        """Who holds a lock, or None when it is stale (its process has gone)."""
        try:
            holder = json.loads(path.read_text(encoding="utf-8"))
            pid, host = int(holder["pid"]), str(holder.get("host", ""))
        except (OSError, ValueError, KeyError, TypeError):
            return f"lock file {path.name} unreadable"
        if host == socket.gethostname() and not process_alive(pid):
            return None
        return f"process {pid} on {host}, {holder.get('url', '')}".rstrip(", ")

    def close(self) -> None:
        if self.locked:
            (self.folder / LOCK_FILE).unlink(missing_ok=True)
            self.locked = False

    def __enter__(self) -> LabelFolder:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    # ---- demos and labels ---------------------------------------------------------------------

    def demo(self, index: int) -> Demo:
        """Demo `index` at its stored size (the last one opened is kept, as the page asks for frame after frame)."""
        if not 0 <= index < len(self.entries):
            raise DataError(f"no demo {index}; the folder has {len(self.entries)}")
        if self._demo is None or self._demo[0] != index:
            self._demo = (index, self.entries[index].load(None))
        demo = self._demo[1]
        if index not in self.labels:
            self.labels[index] = _label_of(demo)
        return demo

    def overview(self) -> list[dict]:
        """Every demo's name, frame count, whether it is labelled and its label where known without decoding it.

        A demo not yet opened shows the label its labels.csv row gives in frames; one given
        in seconds (or labelled another way) is known once opened (`label` None until then).
        """
        table = self._table()
        rows = []
        for index, entry in enumerate(self.entries):
            label = self.labels.get(index)
            if label is not None:
                labelled = label.labelled
            elif self.format == "kitchen" and is_demo_folder(Path(entry.source)):
                labelled = True
            else:
                labelled = entry.name in table if table is not None else None
                label = _label_in_frames(table[entry.name]) if labelled else None
            rows.append({"index": index, "name": entry.name, "frames": entry.frames, "labelled": labelled,
                         "label": label.as_json() if label is not None else None,
                         "editable": self.why_not_editable(index) is None})
        return rows

    def _table(self) -> dict | None:
        if self.format not in ("video", "kitchen"):
            return None
        return read_labels_table(self.folder) or {}

    def mark(self, index: int, first_success_frame: int | None, never: bool = False,
             success_ends_frame: int | None = None) -> DemoLabel:
        """Label demo `index` (a first success frame, `never`, or neither: unlabelled) and write it at once.

        `success_ends_frame` (with a first success frame only) is the first frame after the success, before the
        last frame: None lets the success last to the end.
        """
        reason = self.why_not_editable(index)
        if reason:
            raise DataError(f"{self.entries[index].name}: cannot be labelled here: {reason}")
        demo = self.demo(index)
        if first_success_frame is not None and not 0 <= first_success_frame < len(demo):
            raise DataError(f"{demo.name}: frame {first_success_frame} is not in the demo (0 to {len(demo) - 1})")
        if success_ends_frame is not None:
            self._check_end(demo, first_success_frame, never, success_ends_frame)
        label = DemoLabel(None if never else first_success_frame, never, success_ends_frame)
        self._table()  # a labels.csv the user broke since (a demo named twice) is refused before it is written
        if self.reorganise_into is not None:
            self._reorganised_copy(index)
        self._back_up_users_labels()
        path = set_first_success(self.folder, self.entries[index].name,
                                 None if never else UNLABELLED if first_success_frame is None else first_success_frame,
                                 success_ends=success_ends_frame)
        self._remember_written(path)
        self.labels[index] = label
        if self.reorganise_into is not None:
            self._reorganise(index, label)
        return label

    @staticmethod
    def _check_end(demo: Demo, first: int | None, never: bool, end: int) -> None:
        """A mark's end of success comes after its first success frame and before the demo's last frame + 1."""
        where = f"{demo.name}: success_ends_frame {end}"
        if never:
            raise DataError(f"{where} and never true contradict each other; send one")
        if first is None:
            raise DataError(f"{where} ends a success that has no first_success_frame; mark where it starts first")
        if end <= first:
            raise DataError(f"{where} is at or before first_success_frame {first}; success ends after it starts")
        if end >= len(demo):
            raise DataError(f"{where} is not in the demo ({first + 1} to {len(demo) - 1}; null: success lasts to "
                            "the last frame)")

    def _back_up_users_labels(self) -> None:
        """Before the first change to a labels.csv this page did not write, keep the user's version beside it."""
        path, backup = self.folder / LABELS_FILE, self.folder / (LABELS_FILE + BACKUP_SUFFIX)
        if path.is_file() and not backup.exists() and _digest(path) != self._written_digest():
            shutil.copy2(path, backup)

    def _written_digest(self) -> str | None:
        try:
            return json.loads((self.folder / STATE_FILE).read_text(encoding="utf-8")).get("labels_sha256")
        except (OSError, ValueError, AttributeError):
            return None

    def _remember_written(self, path: Path) -> None:
        write_text_atomically(self.folder / STATE_FILE, json.dumps({"labels_sha256": _digest(path)}))

    def _reorganise(self, index: int, label: DemoLabel) -> None:
        """The demo's frames copied into reorganise_into/<demo>/Non-success|Success as marked (cleared: a copy stays)."""
        entry = self.entries[index]
        source = Path(entry.source)
        frames = sorted((path for path in source.iterdir() if is_image_file(path) and not path.name.startswith(".")),
                        key=lambda path: natural_key(path.name))
        if not label.labelled:
            return
        first = len(frames) if label.never else label.first_success_frame
        end = len(frames) if label.success_ends_frame is None else label.success_ends_frame
        with output_folder(self._reorganised_copy(index), "demo", overwrite=True, option="--reorganise") as staging:
            for folder in ("Non-success", "Success"):
                (staging / folder).mkdir()
            for number, frame in enumerate(frames):
                shutil.copy2(frame, staging / ("Success" if first <= number < end else "Non-success") / frame.name)
            if (source / METADATA_FILE).is_file():
                shutil.copy2(source / METADATA_FILE, staging / METADATA_FILE)


def _label_of(demo: Demo) -> DemoLabel:
    """A read demo's label: its first success and the first frame after it that is not success (None: none is)."""
    if demo.success is None:
        return DemoLabel()
    if not demo.success.any():
        return DemoLabel(never=True)
    first = int(np.argmax(demo.success))
    over = np.flatnonzero(~demo.success[first:])
    return DemoLabel(first, success_ends_frame=first + int(over[0]) if len(over) else None)


def _label_in_frames(row: FirstSuccess) -> DemoLabel | None:
    """A labels.csv row's label when it is given in frames (None otherwise: seconds need the video's times).

    Only for the list: the row is checked against the demo's frames when the demo is opened.
    """
    if not row.value:
        return DemoLabel(never=True)
    cells = [row.value] + ([row.end_value] if row.end_value else [])
    in_frames = row.column == FRAME and row.end_column in ("", END_FRAME)
    if not in_frames or not all(cell.isascii() and cell.isdigit() for cell in cells):
        return None
    return DemoLabel(int(row.value), success_ends_frame=int(row.end_value) if row.end_value else None)


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()
