"""Scored episodes kept while a relabel runs, so that a killed run redoes only the episodes it had not finished.

A hidden folder beside the output (`.<out>.relabel-work`) holds one file per
scored episode (its P(success) per frame, for several networks their spread,
for a model with a timing path its progress), each written under a temporary
name and renamed, and `key.json`: what the scores depend on (the model folder's files, the source dataset's files, how
frames are read, the inference backend and precision). A rerun with the same key
takes those files as done; one with another key (another model, an edited
dataset, another camera) discards them first. The reward and the decision are not
stored: the copy derives them from P(success) when it is written, so a rerun with
another --reward reuses the scores rightly. A lock keeps two runs from sharing the
folder, and it is removed once the copy is complete.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
from pathlib import Path

import numpy as np

from tasksuccess.core.errors import DataError
from tasksuccess.core.safe_outputs import open_lock_file, replaced_file, write_text_atomically
from tasksuccess.reward.relabel_scoring import EpisodeScores

KEY_FILE = "key.json"
LOCK_FILE = ".lock"
SCORES_FORMAT = 2  # what an episode file holds; part of the key (2: the progress too)


def work_folder(out: Path) -> Path:
    return out.parent / f".{out.name}.relabel-work"


def files_digest(folder: Path, contents: bool) -> str:
    """SHA-256 of a folder's files: their names and contents (a model), or names, sizes and times (a dataset, whose
    videos are too large to read twice; an edit changes its file's time)."""
    digest = hashlib.sha256()
    for path in sorted(path for path in folder.rglob("*") if path.is_file()):
        digest.update(str(path.relative_to(folder)).encode() + b"\0")
        if contents:
            with open(path, "rb") as file:
                digest.update(hashlib.file_digest(file, "sha256").digest())
        else:
            status = path.stat()
            digest.update(f"{status.st_size} {status.st_mtime_ns}".encode())
    return digest.hexdigest()


class ScoreCache:
    """The work folder of one output: scored episodes by index, valid for `key`."""

    def __init__(self, out: Path, key: dict) -> None:
        self.folder = work_folder(out)
        self.key = {"format": SCORES_FORMAT, **key}

    def __enter__(self) -> ScoreCache:
        if self.folder.is_symlink():  # its name is predictable: a planted link would have us write (and delete) there
            raise DataError(f"{self.folder}: is a link, not the work folder relabel makes; remove it")
        self.folder.mkdir(parents=True, exist_ok=True)
        self.lock = open_lock_file(self.folder / LOCK_FILE)
        try:
            fcntl.flock(self.lock, fcntl.LOCK_EX | fcntl.LOCK_NB)  # released when this process ends, however it ends
        except BlockingIOError:
            os.close(self.lock)
            raise DataError(f"{self.folder}: another relabel is writing this --out; wait for it to end") from None
        self.discarded = 0
        if self._stored_key() != self.key:
            for path in self.folder.glob("*.npz"):
                path.unlink()
                self.discarded += 1
            write_text_atomically(self.folder / KEY_FILE, json.dumps(self.key, indent=1) + "\n")
        for path in self.folder.glob(".*.partial"):  # what a killed run was writing (replaced_file's names)
            path.unlink()
        return self

    def __exit__(self, *exc_info) -> None:
        os.close(self.lock)

    def _stored_key(self) -> dict | None:
        try:
            return json.loads((self.folder / KEY_FILE).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None

    def _path(self, index: int) -> Path:
        return self.folder / f"episode_{index:06d}.npz"

    def done(self) -> set[int]:
        return {int(path.stem.split("_")[1]) for path in self.folder.glob("episode_*.npz")}

    def save(self, index: int, scores: EpisodeScores) -> None:
        arrays = {name: values for name, values in (("probability", scores.probability),
                                                    ("uncertainty", scores.uncertainty),
                                                    ("progress", scores.progress)) if values is not None}
        with replaced_file(self._path(index)) as file:
            np.savez(file, **arrays)

    def load(self, index: int) -> EpisodeScores:
        """The scores of a scored episode (the spread and the progress None where it has none)."""
        with np.load(self._path(index)) as stored:
            return EpisodeScores(stored["probability"], *(stored[name] if name in stored else None
                                                          for name in ("uncertainty", "progress")))

    def remove(self) -> None:
        """The folder, once the copy is complete (the lock is held until then)."""
        shutil.rmtree(self.folder)
