"""Writing what the project makes without ever losing what the user owns.

A folder the project writes (demos, a model, a report) is filled under a hidden
temporary name beside its destination and renamed into place once complete, so
an interrupted run never leaves a half-written folder under the real name. A
manifest in it (`.tasksuccess.json`) says what kind of folder it is and which
files the project wrote. Only a folder whose manifest names the same kind may be
overwritten, only when asked, and then only the files the project wrote there
are replaced: whatever a user added stays. Single files (CSVs) go to a temporary
name and are renamed over the destination in one step. Every temporary file or
folder is created exclusively under a random name (`tempfile`), so a link someone
planted at a name they could predict is never followed. What is written gets the
permissions the user's umask gives (a lab's shared model stays readable), a file
rewritten in place keeps its own, and a full disk is one line naming the destination.

`check_folder` and `check_file` are also called before long work, so that an
output path that cannot be written is found before the training, not after it.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO

from tasksuccess.core.errors import DataError

MANIFEST = ".tasksuccess.json"
KINDS = ("demos", "demo", "model", "report", "cell", "overlays")
_LEGACY_MODEL_FILES = ("model.json", "model.safetensors")  # model folders saved before manifests


def folder_kind(path: Path) -> str | None:
    """What the project made in `path` ("model", "demos", ...), or None when it did not make it."""
    manifest = _read_manifest(path)
    if manifest is not None:
        return manifest.get("kind")
    if all((path / name).is_file() for name in _LEGACY_MODEL_FILES):
        return "model"
    return None


def _read_manifest(path: Path) -> dict | None:
    if not (path / MANIFEST).is_file():  # a FIFO there would block every check of the folder
        return None
    try:
        manifest = json.loads((path / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return manifest if isinstance(manifest, dict) and isinstance(manifest.get("files"), list) else None


def _entries(path: Path) -> list[Path]:
    try:
        return list(path.iterdir())
    except OSError as error:
        raise DataError(f"{path}: cannot be read ({error.strerror or error})") from None


def check_folder(path: str | Path, kind: str, overwrite: bool = False, option: str = "--out") -> Path:
    """Raise a DataError, before any work, when `path` may not receive a `kind` folder."""
    path = Path(path)
    if path.exists() or path.is_symlink():
        if not path.is_dir():
            raise DataError(f"{path}: exists and is not a folder; choose another {option}")
        if _entries(path):
            made = folder_kind(path)
            if made is None:
                raise DataError(f"{path}: is not empty and holds files tasksuccess did not write; "
                                f"choose another {option} (nothing was written)")
            if made != kind:
                raise DataError(f"{path}: holds a tasksuccess {made} folder, not a {kind} folder; "
                                f"choose another {option} (nothing was written)")
            if not overwrite:
                raise DataError(f"{path}: already holds a {kind}; pass --overwrite (overwrite=True) to replace "
                                f"it, or choose another {option}")
    _check_writable(path, option)
    return path


def check_file(path: str | Path, overwrite: bool = False, option: str = "--out",
               made_here: Callable[[Path], bool] | None = None) -> Path:
    """Raise a DataError when `path` may not be written: a folder, a file (unless `overwrite`
    and `made_here(path)` says the project wrote it), or a place that cannot be written."""
    path = Path(path)
    if path.is_dir():
        raise DataError(f"{path}: is a folder; {option} takes a file name")
    if path.exists() and not path.is_file():  # a device, FIFO or socket would be read or block forever
        raise DataError(f"{path}: is not a regular file; {option} takes a file name")
    if path.exists():
        if not overwrite:
            raise DataError(f"{path}: already exists; pass --overwrite to replace it, or choose another {option}")
        if made_here is not None and not made_here(path):
            raise DataError(f"{path}: already exists and was not written by tasksuccess; "
                            f"choose another {option} (nothing was written)")
    _check_writable(path, option)
    return path


def _check_writable(path: Path, option: str) -> None:
    """The nearest existing folder above (or at) `path` must be a folder we can create files in."""
    ancestor = path if path.is_dir() else path.parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise DataError(f"{path}: cannot be created because {ancestor} is a file; choose another {option}")
    try:
        probe = tempfile.mkdtemp(dir=ancestor, prefix=".tasksuccess-probe-")
        os.rmdir(probe)
    except OSError as error:
        raise DataError(f"{path}: cannot write in {ancestor} ({error.strerror or error}); "
                        f"choose another {option}") from None


@contextmanager
def output_folder(path: str | Path, kind: str, overwrite: bool = False, option: str = "--out") -> Iterator[Path]:
    """Yield an empty staging folder; on success it becomes `path` (see the module docstring)."""
    if kind not in KINDS:
        raise ValueError(f"unknown output kind {kind!r}")
    path = Path(path).absolute()
    check_folder(path, kind, overwrite, option)
    path.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.partial-"))
    os.chmod(staging, 0o777 & ~_umask())
    try:
        with _disk_full_named(path):
            yield staging
            _commit(staging, path, kind, overwrite, option)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _commit(staging: Path, path: Path, kind: str, overwrite: bool, option: str) -> None:
    written = sorted(str(file.relative_to(staging)) for file in staging.rglob("*") if file.is_file())
    manifest = json.dumps({"kind": kind, "files": written}, indent=1) + "\n"
    check_folder(path, kind, overwrite, option)  # again: the folder may have appeared while we worked
    if not path.exists() or not _entries(path):
        (staging / MANIFEST).write_text(manifest, encoding="utf-8")
        if path.exists():
            path.rmdir()
        os.rename(staging, path)
        return
    previous = _read_manifest(path) or {"files": list(_LEGACY_MODEL_FILES)}
    leaving = next((name for name in written if not _stays_inside(path, name)), None)
    if leaving is not None:
        raise DataError(f"{path / leaving}: a link on its way leads out of {path}; remove it, or choose another "
                        f"{option} (nothing was replaced)")
    for name in written:
        (path / name).parent.mkdir(parents=True, exist_ok=True)
        os.replace(staging / name, path / name)
    for name in set(previous["files"]) - set(written):
        if not _stays_inside(path, name):
            continue  # a manifest edited to point outside the folder, or a folder made a link, is not followed
        (path / name).unlink(missing_ok=True)
        for folder in (path / name).parents:  # folders emptied by the removal go too
            if folder == path or not folder.is_dir() or any(folder.iterdir()):
                break
            folder.rmdir()
    write_text_atomically(path / MANIFEST, manifest)


def _stays_inside(folder: Path, name: str) -> bool:
    """Whether `folder / name` is reached without leaving `folder`: no `..`, no absolute name, no link on the way."""
    return ".." not in Path(name).parts and (folder / name).parent.resolve().is_relative_to(folder.resolve())


@contextmanager
def output_file(path: str | Path, overwrite: bool = False, option: str = "--out",
                made_here: Callable[[Path], bool] | None = None) -> Iterator[Path]:
    """Yield a temporary path beside `path`; on success it is renamed over `path` in one step."""
    path = Path(path)
    check_file(path, overwrite, option, made_here)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.partial-")
    os.close(handle)
    os.chmod(temporary, new_file_mode())
    try:
        with _disk_full_named(path):
            yield Path(temporary)
        os.replace(temporary, path)
    finally:
        Path(temporary).unlink(missing_ok=True)


def write_text_atomically(path: Path, text: str) -> None:
    """Replace `path` with `text` in one step (see `replaced_file`)."""
    with replaced_file(path) as file:
        file.write(text.encode("utf-8"))


@contextmanager
def replaced_file(path: Path) -> Iterator[BinaryIO]:
    """A binary file that replaces `path` in one step when the block ends, and leaves nothing if it fails.

    It is created exclusively beside `path` under a random name (`mkstemp`: O_CREAT | O_EXCL, so a link planted
    at any name there is never followed), and renamed over `path` (a link at `path` is replaced, not followed).
    It keeps the permissions of the file it replaces (a labels.csv of mode 660 stays 660); a new file gets
    the umask's, as `output_file` gives them."""
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".partial")
    try:
        with _disk_full_named(path), os.fdopen(handle, "wb") as file:
            os.fchmod(file.fileno(), _kept_mode(path))
            yield file
        os.replace(temporary, path)
    finally:
        Path(temporary).unlink(missing_ok=True)  # there only when the write failed


def _kept_mode(path: Path) -> int:
    """The permissions of the regular file at `path`, or those the umask gives a new file."""
    try:
        status = os.lstat(path)
    except FileNotFoundError:
        status = None
    if status is not None and stat.S_ISREG(status.st_mode):
        return stat.S_IMODE(status.st_mode) & 0o777
    return new_file_mode()


def open_lock_file(path: Path) -> int:
    """A descriptor of the lock file `path` (created if absent) for `fcntl.flock`; a link planted there is
    refused rather than followed."""
    try:
        return os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o666)
    except OSError as error:
        reason = "is a link; remove it" if error.errno == errno.ELOOP else f"cannot be opened ({error.strerror or error})"
        raise DataError(f"{path}: {reason} (a lock file tasksuccess makes)") from None


def process_alive(pid: int) -> bool:
    """Whether process `pid` runs on this machine (the owner of a lock or a staging folder may have died)."""
    try:
        os.kill(pid, 0)  # signal 0 only asks whether the process exists
    except ProcessLookupError:
        return False
    except PermissionError:  # it exists, as another user's
        pass
    return True


def new_file_mode(executable: bool = False) -> int:
    """The permissions the umask gives a new file (for one a library wrote with its own: safetensors' are 0600)."""
    return (0o777 if executable else 0o666) & ~_umask()


def _umask() -> int:
    """The process's umask (reading it means setting it; it is set straight back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


class _DiskFull(DataError):
    """Raised inside a write; an enclosing output renames it after its own destination."""


def _out_of_space(error: BaseException) -> bool:
    if isinstance(error, _DiskFull):
        return True
    if isinstance(error, OSError):
        return error.errno in (errno.ENOSPC, errno.EDQUOT)
    return "No space left on device" in str(error) or "StorageFull" in str(error)  # safetensors' own error


@contextmanager
def _disk_full_named(path: Path) -> Iterator[None]:
    """A full disk (or quota) while writing becomes one line naming the destination; nothing partial stays."""
    try:
        yield
    except Exception as error:
        if not _out_of_space(error):
            raise
        raise _DiskFull(f"{path}: no space left on device while writing it (nothing was written)") from None
