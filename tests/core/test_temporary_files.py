"""No write follows a link planted at a name the project writes to: nothing outside the destination changes.

Someone who can create files in a shared folder (a lab's labels folder, a
relabel's output parent) could put a link at the name a write is about to use,
pointing at a file of the user's elsewhere; a write that opens that name would
overwrite the file it points to. Each test plants links at every name the write
used to take and at the names one could predict (the process id is printed in
lock files), pointing both at an existing file outside and at a file that does
not exist yet, then checks that the outside folder is exactly as it was and the
destination is a regular file, not a link.
"""

import os
import shutil
import stat
from pathlib import Path

import numpy as np
import pytest
import torch
from helpers.demos import square_demo

from tasksuccess.core.errors import DataError
from tasksuccess.experiments.make_demo import MARKER, prepare_output
from tasksuccess.inference.openvino_backend import import_openvino
from tasksuccess.inference.openvino_int8_backend import save_to_cache
from tasksuccess.core.safe_outputs import MANIFEST, open_lock_file, output_file, output_folder, write_text_atomically
from tasksuccess.reward.relabel_cache import ScoreCache, work_folder
from tasksuccess.reward.relabel_scoring import EpisodeScores
from tasksuccess.training import fit
from tasksuccess.training.backbone_features import FeatureCache


def outside_tree(outside: Path) -> dict[str, bytes]:
    return {str(path.relative_to(outside)): path.read_bytes() for path in outside.rglob("*")}


@pytest.fixture
def outside(tmp_path) -> Path:
    """A folder of the user's, away from the destination, holding a file a planted link points to."""
    folder = tmp_path / "outside"
    folder.mkdir()
    (folder / "thesis.tex").write_text("precious")
    return folder


def plant_links(folder: Path, names: list[str], outside: Path) -> None:
    """Links at `names` in `folder`, to the outside file and (every second one) to a file that does not exist."""
    folder.mkdir(parents=True, exist_ok=True)
    for number, name in enumerate(dict.fromkeys(names)):
        target = outside / "thesis.tex" if number % 2 == 0 else outside / f"created-{number}"
        (folder / name).symlink_to(target)


def predictable_names(name: str) -> list[str]:
    """The temporary names of `name` a writer could use: the old `.NAME.PID.partial` and its relatives."""
    pid = os.getpid()
    stem = Path(name).stem
    return [f".{name}.{pid}.partial", f".{name}.partial", f".{name}.tmp", f"{name}.tmp", f".{stem}.{pid}.tmp.npy",
            f"{name}.partial", f".{name}.{pid}.tmp"]


def assert_regular_file(path: Path) -> None:
    assert not path.is_symlink() and stat.S_ISREG(path.lstat().st_mode), path


def test_write_text_atomically_follows_no_planted_link(tmp_path, outside):
    destination = tmp_path / "labels" / "labels.csv"
    plant_links(destination.parent, predictable_names(destination.name), outside)
    before = outside_tree(outside)
    write_text_atomically(destination, "demo,first_success_frame\n")
    write_text_atomically(destination, "demo,first_success_frame\ndemo_000,4\n")  # a mark replaces the file
    assert outside_tree(outside) == before
    assert_regular_file(destination)
    assert destination.read_text() == "demo,first_success_frame\ndemo_000,4\n"


def test_a_link_at_the_destination_is_replaced_not_followed(tmp_path, outside):
    destination = tmp_path / "labels.csv"
    destination.symlink_to(outside / "thesis.tex")
    before = outside_tree(outside)
    write_text_atomically(destination, "new")
    assert outside_tree(outside) == before
    assert_regular_file(destination)


def test_output_file_follows_no_planted_link(tmp_path, outside):
    destination = tmp_path / "out" / "predictions.csv"
    plant_links(destination.parent, predictable_names(destination.name), outside)
    before = outside_tree(outside)
    with output_file(destination) as temporary:
        temporary.write_text("frame,p_success\n")
    assert outside_tree(outside) == before
    assert_regular_file(destination)


def test_output_folder_staging_follows_no_planted_link(tmp_path, outside):
    destination = tmp_path / "report"
    plant_links(tmp_path, predictable_names(destination.name), outside)
    before = outside_tree(outside)
    with output_folder(destination, "report") as staging:
        (staging / "table.txt").write_text("table")
    plant_links(destination, predictable_names(MANIFEST), outside)  # the manifest is rewritten in place on overwrite
    with output_folder(destination, "report", overwrite=True) as staging:
        (staging / "table.txt").write_text("new table")
    assert outside_tree(outside) == before
    assert_regular_file(destination / "table.txt")
    assert_regular_file(destination / MANIFEST)


def test_relabel_work_files_follow_no_planted_link(tmp_path, outside):
    out = tmp_path / "relabelled"
    names = predictable_names("episode_000000.npz") + predictable_names("key.json")
    plant_links(work_folder(out), names, outside)
    before = outside_tree(outside)
    with ScoreCache(out, {"model": "m"}) as cache:
        cache.save(0, EpisodeScores(np.linspace(0, 1, 5, dtype=np.float32), None, None))
        assert cache.done() == {0}
    assert outside_tree(outside) == before
    assert_regular_file(work_folder(out) / "episode_000000.npz")
    assert_regular_file(work_folder(out) / "key.json")


def test_a_relabel_work_folder_or_lock_that_is_a_link_is_refused(tmp_path, outside):
    out = tmp_path / "relabelled"
    work_folder(out).symlink_to(outside, target_is_directory=True)
    before = outside_tree(outside)
    with pytest.raises(DataError, match=r"relabel-work: is a link"):
        with ScoreCache(out, {"model": "m"}):
            pass
    work_folder(out).unlink()
    work_folder(out).mkdir()
    (work_folder(out) / ".lock").symlink_to(outside / "created-by-lock")
    with pytest.raises(DataError, match=r"\.lock: is a link"):
        with ScoreCache(out, {"model": "m"}):
            pass
    assert outside_tree(outside) == before


def test_a_lock_file_that_is_a_link_is_refused(tmp_path, outside):
    (tmp_path / ".lock").symlink_to(outside / "created-by-lock")
    with pytest.raises(DataError, match=r"\.lock: is a link"):
        open_lock_file(tmp_path / ".lock")
    assert outside_tree(outside) == {"thesis.tex": b"precious"}


def test_the_feature_cache_follows_no_planted_link(tmp_path, outside):
    backbone = torch.nn.Linear(2, 2)
    backbone.name = "tiny"
    cache = FeatureCache(tmp_path / "features", backbone)
    image = torch.zeros(3, 4, 4, dtype=torch.uint8)
    destination = cache.path(image)
    plant_links(destination.parent, predictable_names(destination.name), outside)
    before = outside_tree(outside)
    cache.write(image, np.ones(8, dtype=np.float32))
    assert outside_tree(outside) == before
    assert_regular_file(destination)
    np.testing.assert_array_equal(cache.read(image), np.ones(8, dtype=np.float32))


@pytest.fixture(scope="module")
def classifier():
    return fit("fcn", [square_demo(index, frames=12) for index in range(3)], image_size=64, epochs=1, folds=2,
               progress=False)


def test_a_model_save_follows_no_planted_link(tmp_path, outside, classifier):
    destination = tmp_path / "model"
    plant_links(tmp_path, predictable_names(destination.name), outside)
    before = outside_tree(outside)
    classifier.save(destination)
    names = [name for file in ("model.safetensors", "model.json", "quantisation_frames.npy", MANIFEST)
             for name in predictable_names(file)]
    plant_links(destination, names, outside)
    classifier.save(destination, overwrite=True)
    assert outside_tree(outside) == before
    for file in ("model.safetensors", "model.json", MANIFEST):
        assert_regular_file(destination / file)


@pytest.mark.parametrize("mask", [0o022, 0o002])
def test_every_file_of_a_saved_model_gets_the_umasks_mode(tmp_path, classifier, mask):
    """safetensors writes its file through a temporary file of mode 0600: a lab's shared model was unreadable."""
    previous = os.umask(mask)
    try:
        classifier.save(tmp_path / "model")
    finally:
        os.umask(previous)
    files = sorted((tmp_path / "model").iterdir())
    assert "model.safetensors" in [file.name for file in files]
    assert {file.name: oct(stat.S_IMODE(file.stat().st_mode)) for file in files} == {
        file.name: oct(0o666 & ~mask) for file in files}


def test_the_int8_graph_cache_follows_no_planted_link(tmp_path, outside):
    openvino = import_openvino()
    inputs = openvino.opset13.parameter([1, 2], np.float32, name="images")
    model = openvino.Model([openvino.opset13.relu(inputs)], [inputs])
    cached = tmp_path / "cache" / "int8-0123.xml"
    plant_links(cached.parent, [cached.name, cached.with_suffix(".bin").name, *predictable_names(cached.name)], outside)
    before = outside_tree(outside)
    save_to_cache(model, cached)
    assert outside_tree(outside) == before
    assert_regular_file(cached)
    assert_regular_file(cached.with_suffix(".bin"))
    assert len(openvino.Core().read_model(str(cached)).inputs) == 1


def test_the_demo_jobs_marker_follows_no_planted_link(tmp_path, outside):
    out = tmp_path / "demo"
    plant_links(out, [MARKER, *predictable_names(MARKER)], outside)
    before = outside_tree(outside)
    prepare_output(out)
    assert outside_tree(outside) == before
    assert_regular_file(out / MARKER)


def test_an_overwrite_goes_through_no_folder_made_a_link(tmp_path, outside):
    report = tmp_path / "report"
    with output_folder(report, "report") as staging:
        (staging / "plots").mkdir()
        (staging / "plots" / "old.png").write_text("old plot")
    (outside / "old.png").write_text("the user's plot")
    shutil.rmtree(report / "plots")
    (report / "plots").symlink_to(outside, target_is_directory=True)
    before = outside_tree(outside)
    with pytest.raises(DataError, match=r"plots/old.png: a link on its way leads out of"):
        with output_folder(report, "report", overwrite=True) as staging:
            (staging / "plots").mkdir()
            (staging / "plots" / "old.png").write_text("new plot")
    with output_folder(report, "report", overwrite=True) as staging:  # the stale plots/old.png is not removed there
        (staging / "table.txt").write_text("table")
    assert outside_tree(outside) == before
