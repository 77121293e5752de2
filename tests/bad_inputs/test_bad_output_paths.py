"""Output paths that cannot hold what is written: a full disk, a device, a FIFO (a chapter of the catalogue).

A full disk is simulated where the writes happen: every file opened for writing
under the scenario's folder fails with ENOSPC, as on a full file system, and so
does safetensors' own writer (its Rust code does not go through Python's open).
"""

from __future__ import annotations

import builtins
import errno
import io
import os
import shutil
from pathlib import Path

import safetensors.torch
from catalogue import Catalogue, predict_with
from catalogue import shared  # noqa: F401 (the fixture)
from safetensors import SafetensorError

catalogue = Catalogue()
case = catalogue.case


def full_disk_under(monkeypatch, folder: Path) -> None:
    original_open, original_save = builtins.open, safetensors.torch.save_file

    def full_open(file, mode="r", *args, **kwargs):
        if isinstance(file, (str, os.PathLike)) and any(flag in mode for flag in "wax+") \
                and Path(os.path.abspath(file)).is_relative_to(folder):
            raise OSError(errno.ENOSPC, "No space left on device", str(file))
        return original_open(file, mode, *args, **kwargs)

    def full_save(tensors, filename, *args, **kwargs):
        if Path(os.path.abspath(filename)).is_relative_to(folder):
            raise SafetensorError('Error while serializing: IoError(Os { code: 28, kind: StorageFull, '
                                  'message: "No space left on device" })')
        return original_save(tensors, filename, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", full_open)
    monkeypatch.setattr(io, "open", full_open)
    monkeypatch.setattr(safetensors.torch, "save_file", full_save)


@case("no space left on device while writing it")
def adapt_out_on_a_full_disk(tmp, shared, monkeypatch):
    full_disk_under(monkeypatch, tmp)
    return ["adapt", str(shared.model), str(shared.data), "--out", str(tmp / "adapted")], tmp / "adapted"


@case("no space left on device while writing it")
def export_out_on_a_full_disk(tmp, shared, monkeypatch):
    full_disk_under(monkeypatch, tmp)
    return ["export", str(shared.model), "--out", str(tmp / "model.onnx")], tmp / "model.onnx"


@case("no space left on device while writing it")
def synth_out_on_a_full_disk(tmp, shared, monkeypatch):
    full_disk_under(monkeypatch, tmp)
    return ["demos", "synth", "--demos", "1", "--out", str(tmp / "synth")], tmp / "synth"


@case("no space left on device while writing it")
def evaluate_report_on_a_full_disk(tmp, shared, monkeypatch):
    full_disk_under(monkeypatch, tmp)
    return ["evaluate", str(shared.model), str(shared.data), "--report", str(tmp / "report"), "--no-progress"], \
        tmp / "report"


@case("no space left on device while writing it")
def predict_out_on_a_full_disk(tmp, shared, monkeypatch):
    full_disk_under(monkeypatch, tmp)
    return predict_with(shared.model, shared, "--out", str(tmp / "p.csv"))[0], tmp / "p.csv"


@case("is not a regular file")
def predict_out_a_device_that_never_ends(tmp, shared, monkeypatch):
    return predict_with(shared.model, shared, "--out", "/dev/zero", "--overwrite")[0], "/dev/zero"


@case("is not a regular file")
def predict_out_a_full_device(tmp, shared, monkeypatch):
    return predict_with(shared.model, shared, "--out", "/dev/full", "--overwrite")[0], "/dev/full"


@case("is not a regular file")
def export_out_a_fifo(tmp, shared, monkeypatch):
    os.mkfifo(tmp / "pipe.onnx")
    return ["export", str(shared.model), "--out", str(tmp / "pipe.onnx"), "--overwrite"], tmp / "pipe.onnx"


def takes_to_label(tmp: Path, shared) -> Path:
    """A folder of raw recordings to label: one folder of frames per take."""
    shutil.copytree(shared.frames, tmp / "takes" / "take_0")
    return tmp / "takes"


@case("exists and is not a folder")
def label_reorganise_into_a_file(tmp, shared, monkeypatch):
    (tmp / "notes.txt").write_text("mine")
    return ["label", str(takes_to_label(tmp, shared)), "--reorganise", str(tmp / "notes.txt")], tmp / "notes.txt"


@case("which tasksuccess did not write")
def label_reorganise_into_a_folder_of_someone_elses_files(tmp, shared, monkeypatch):
    (tmp / "theirs").mkdir()
    (tmp / "theirs" / "photo.png").write_bytes(b"mine")
    return ["label", str(takes_to_label(tmp, shared)), "--reorganise", str(tmp / "theirs")], tmp / "theirs"


test_bad_input = catalogue.test()
