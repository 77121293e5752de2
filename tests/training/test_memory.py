"""Training says what its frames need before decoding any, and refuses what will not fit."""

from dataclasses import replace

import numpy as np
import pytest

from tasksuccess.demos import read_demos, write_demos
from tasksuccess.demos.lazy import LazyDemos
from tasksuccess.core.errors import DataError
from tasksuccess.evaluation import evaluate
from tasksuccess.training import fit, memory
from tasksuccess.training.memory import check_training_memory, training_memory


def test_the_estimate_counts_each_frame_at_the_training_size_twice_when_decoded_for_training(square_demos, tmp_path):
    estimate = training_memory({"training": square_demos, "target": None}, 96, 1)
    assert estimate["bytes"] == 5 * 24 * 3 * 96 * 96  # demos already in memory: only the FrameSet copy
    assert estimate["frames"] == {"training": 120}
    write_demos(square_demos, tmp_path / "demos")
    lazy = read_demos(tmp_path / "demos", lazy=True)
    assert training_memory({"training": lazy}, 96, 2)["bytes"] == 2 * 5 * 24 * 3 * 96 * 96 * 2  # two copies, two views
    assert training_memory({"training": LazyDemos([])}, 96, 2)["bytes"] == 0


def test_training_more_than_fits_is_refused_before_any_frame_is_decoded(tmp_path, square_demos, monkeypatch):
    write_demos(square_demos, tmp_path / "demos")
    for image in (tmp_path / "demos" / "demo_000" / "Success").iterdir():
        image.write_bytes(b"corrupt")  # decoding would fail on this; the memory check must come first
    monkeypatch.setattr(memory, "available_memory_bytes", lambda: memory.HEADROOM_BYTES + 1000)
    lazy = read_demos(tmp_path / "demos", lazy=True)
    with pytest.raises(DataError, match=r"training on 120 frames at 64x64 needs about 0\.0 GiB .* free; use fewer"):
        fit("fcn", lazy, image_size=64, epochs=1, progress=False)


def test_check_passes_when_memory_is_unknown_or_enough():
    check_training_memory({"frames": {"training": 10}, "image_size": 64, "views": 1, "bytes": 10**12,
                           "available_bytes": None})
    check_training_memory({"frames": {"training": 10}, "image_size": 64, "views": 1, "bytes": 10,
                           "available_bytes": 10**12})


def test_lazy_demos_train_and_evaluate_at_the_models_size_each_decoded_once_per_pass(tmp_path, square_demos):
    write_demos(square_demos, tmp_path / "demos")
    lazy = read_demos(tmp_path / "demos", lazy=True)
    loads = []
    lazy.entries = [replace(entry, load=lambda size, load=entry.load: loads.append(size) or load(size))
                    for entry in lazy.entries]
    classifier = fit("fcn", lazy, image_size=64, epochs=1, width=8, ensemble=1, progress=False)
    assert loads == [64] * 5 and classifier.training["memory"]["frames"] == {"training": 120}
    loads.clear()
    report = evaluate(classifier, lazy.at_size(64), progress=False)
    assert loads == [64] * 5 and report.timing["test_frames"] == 120
    eager = evaluate(classifier, square_demos, progress=False)
    np.testing.assert_allclose(np.concatenate(report.probabilities), np.concatenate(eager.probabilities), atol=1e-6)
