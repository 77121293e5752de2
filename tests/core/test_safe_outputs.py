import errno
import json
import os
import stat
from pathlib import Path

import pytest

from tasksuccess.core.errors import DataError
from tasksuccess.core.safe_outputs import MANIFEST, check_folder, folder_kind, output_file, output_folder, write_text_atomically


def test_a_folder_appears_whole_or_not_at_all(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with output_folder(tmp_path / "out", "report") as staging:
            (staging / "half.txt").write_text("half")
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []  # neither the folder nor its staging copy
    with output_folder(tmp_path / "out", "report") as staging:
        (staging / "table.txt").write_text("table")
    assert sorted(path.name for path in (tmp_path / "out").iterdir()) == [MANIFEST, "table.txt"]
    assert folder_kind(tmp_path / "out") == "report"


def test_overwrite_replaces_only_what_the_project_wrote(tmp_path):
    out = tmp_path / "out"
    with output_folder(out, "report") as staging:
        (staging / "table.txt").write_text("old")
        (staging / "plots").mkdir()
        (staging / "plots" / "old.png").write_text("old plot")
    (out / "notes.txt").write_text("the user's notes")
    with pytest.raises(DataError, match="already holds a report; pass --overwrite"):
        with output_folder(out, "report"):
            pass
    with output_folder(out, "report", overwrite=True) as staging:
        (staging / "table.txt").write_text("new")
    assert (out / "table.txt").read_text() == "new"
    assert (out / "notes.txt").read_text() == "the user's notes"
    assert not (out / "plots").exists()  # the stale file and its emptied folder are gone
    assert json.loads((out / MANIFEST).read_text())["files"] == ["table.txt"]


def test_folders_of_another_kind_or_of_the_user_are_refused_even_with_overwrite(tmp_path):
    with output_folder(tmp_path / "demos", "demos") as staging:
        (staging / "x").write_text("x")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.tex").write_text("precious")
    with pytest.raises(DataError, match="holds a tasksuccess demos folder, not a model folder"):
        check_folder(tmp_path / "demos", "model", overwrite=True)
    with pytest.raises(DataError, match="did not write"):
        check_folder(tmp_path / "mine", "model", overwrite=True)
    (tmp_path / "empty").mkdir()
    check_folder(tmp_path / "empty", "model")  # an empty folder is fine


def test_model_folders_saved_before_manifests_count_as_models(tmp_path):
    (tmp_path / "old").mkdir()
    for name in ("model.json", "model.safetensors"):
        (tmp_path / "old" / name).write_text("{}")
    assert folder_kind(tmp_path / "old") == "model"
    with output_folder(tmp_path / "old", "model", overwrite=True) as staging:
        (staging / "model.json").write_text("new")
        (staging / "model.safetensors").write_text("new")
    assert (tmp_path / "old" / "model.json").read_text() == "new"


def test_a_file_is_replaced_in_one_step_and_only_when_allowed(tmp_path):
    path = tmp_path / "out.csv"
    with output_file(path) as temporary:
        temporary.write_text("frame,p_success\n")
    with pytest.raises(DataError, match="already exists; pass --overwrite"):
        with output_file(path):
            pass
    with pytest.raises(DataError, match="was not written by tasksuccess"):
        with output_file(path, overwrite=True, made_here=lambda _: False):
            pass
    with pytest.raises(RuntimeError):
        with output_file(path, overwrite=True) as temporary:
            temporary.write_text("half")
            raise RuntimeError
    assert path.read_text() == "frame,p_success\n"
    assert [item.name for item in tmp_path.iterdir()] == ["out.csv"]


@pytest.mark.parametrize("mask", [0o022, 0o002])
def test_outputs_get_the_permissions_of_the_users_umask(tmp_path, mask):
    previous = os.umask(mask)
    try:
        with output_folder(tmp_path / "model", "model") as staging:
            (staging / "model.json").write_text("{}")
        with output_file(tmp_path / "predictions.csv") as temporary:
            temporary.write_text("frame\n")
    finally:
        os.umask(previous)
    assert stat.S_IMODE((tmp_path / "model").stat().st_mode) == 0o777 & ~mask
    for file in (tmp_path / "model" / "model.json", tmp_path / "model" / MANIFEST, tmp_path / "predictions.csv"):
        assert stat.S_IMODE(file.stat().st_mode) == 0o666 & ~mask, file


def test_a_full_disk_is_one_error_naming_the_destination_and_leaves_nothing(tmp_path):
    def fill(_):
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(DataError, match=r"model: no space left on device while writing it"):
        with output_folder(tmp_path / "model", "model") as staging:
            fill(staging)
    with pytest.raises(DataError, match=r"p.csv: no space left on device"):
        with output_file(tmp_path / "p.csv") as temporary:
            fill(temporary)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kind", ["device", "fifo"])
def test_outputs_that_are_not_regular_files_are_refused_even_with_overwrite(tmp_path, kind):
    if kind == "fifo":
        path = tmp_path / "pipe"
        os.mkfifo(path)
    else:
        path = Path("/dev/zero")
    with pytest.raises(DataError, match="is not a regular file"):
        with output_file(path, overwrite=True, made_here=lambda _: True):
            pass


@pytest.mark.parametrize("mask", [0o022, 0o002])
def test_a_replaced_file_keeps_its_mode_and_a_new_one_gets_the_umasks(tmp_path, mask):
    labels = tmp_path / "labels.csv"
    labels.write_text("demo,first_success_frame\n")
    os.chmod(labels, 0o660)
    previous = os.umask(mask)
    try:
        write_text_atomically(labels, "demo,first_success_frame\ndemo_000,4\n")  # a mark on the label page
        write_text_atomically(tmp_path / "new.json", "{}\n")
    finally:
        os.umask(previous)
    assert stat.S_IMODE(labels.stat().st_mode) == 0o660
    assert stat.S_IMODE((tmp_path / "new.json").stat().st_mode) == 0o666 & ~mask
