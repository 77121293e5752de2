"""The bad-input catalogue's machinery: every case gives one line naming the file or option, and changes nothing.

Each case builds its scenario in its own folder, runs the command line in-process
and checks the exit status, that standard error is exactly one line holding the
expected words and the file or option at fault, that no traceback is printed,
and that no file in the scenario or in the shared data and model changed. Each
`test_bad_*.py` beside this file is one chapter: it makes a `Catalogue`, registers
its cases with `@catalogue.case(...)` and ends with `test_bad_input = catalogue.test()`.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import pytest
from helpers.demos import square_demo
from helpers.images import write_frames

from tasksuccess.cli import main
from tasksuccess.demos import write_demos
from tasksuccess.training import fit

@dataclass(frozen=True)
class Shared:
    """Data and a model that many cases read (and none may change)."""

    root: Path
    data: Path
    model: Path
    frames: Path


@pytest.fixture(scope="module")
def shared(tmp_path_factory) -> Shared:
    root = tmp_path_factory.mktemp("shared")
    demos = [square_demo(index, frames=12) for index in range(3)]
    write_demos(demos, root / "data")
    fit("fcn", demos, image_size=64, epochs=1, folds=2, progress=False).save(root / "model")
    write_frames(root / "frames", demos[0].frames, "frame_{:03d}.png")
    return Shared(root, root / "data", root / "model", root / "frames")


def tree(root: Path) -> dict[str, str]:
    """Every path under `root` with the hash of its bytes, so any change, addition or removal shows."""
    found = {}
    for folder, folders, files in os.walk(root):
        for name in folders:
            found[os.path.relpath(os.path.join(folder, name), root)] = "folder"
        for name in files:
            path = os.path.join(folder, name)
            if not os.path.isfile(path):  # a FIFO or device: opening it could block or never end
                found[os.path.relpath(path, root)] = "not a regular file"
                continue
            with open(path, "rb") as file:
                found[os.path.relpath(path, root)] = hashlib.sha256(file.read()).hexdigest()
    return found


class Catalogue:
    """One chapter's cases, and the test that runs each of them."""

    def __init__(self) -> None:
        self.cases = []

    def case(self, expect: str, code: int = 1):
        """Register a scenario: setup(tmp, shared, monkeypatch) -> (argv, what the line must name)."""

        def register(setup):
            self.cases.append(pytest.param(setup, expect, code, id=setup.__name__))
            return setup

        return register

    def test(self):
        @pytest.mark.parametrize("setup, expect, code", self.cases)
        def test_bad_input_gives_one_line_naming_it_and_changes_nothing(setup, expect, code, tmp_path, shared, capsys,
                                                                        monkeypatch):
            argv, named = setup(tmp_path, shared, monkeypatch)
            capsys.readouterr()
            before = tree(tmp_path), tree(shared.root)
            try:
                status = main(argv)
            except SystemExit as exit_info:  # argparse's option errors
                status = exit_info.code
            err = capsys.readouterr().err
            lines = err.strip().splitlines()
            assert status == code, err
            assert len(lines) == 1 and "Traceback" not in err, err
            assert expect in lines[0] and str(named) in lines[0], lines[0]
            assert (tree(tmp_path), tree(shared.root)) == before

        return test_bad_input_gives_one_line_naming_it_and_changes_nothing


def demo_copy(tmp: Path, shared: Shared, name: str = "data") -> Path:
    shutil.copytree(shared.data, tmp / name)
    return tmp / name


def model_copy(tmp: Path, shared: Shared, edit=None) -> Path:
    shutil.copytree(shared.model, tmp / "model")
    if edit is not None:
        path = tmp / "model" / "model.json"
        description = json.loads(path.read_text())
        edit(description)
        path.write_text(json.dumps(description))
    return tmp / "model"


def show(path: Path):
    return ["demos", "show", str(path)], path


def predict_with(model: Path, shared: Shared, *extra: str):
    return ["predict", str(model), str(shared.frames), *extra], model


def first_demo(data: Path) -> Path:
    return data / "demo_000"


def first_frame(data: Path) -> Path:
    return sorted((first_demo(data) / "Non-success").iterdir())[0]


def fail_on(monkeypatch, owner, name: str, path: Path) -> None:
    """Make owner.name raise PermissionError for `path`, as an unreadable file or folder would."""
    original = getattr(owner, name)

    def guarded(self, *args, **kwargs):
        if Path(self) == path:
            raise PermissionError(13, "Permission denied", str(path))
        return original(self, *args, **kwargs)

    monkeypatch.setattr(owner, name, guarded)


