import json

import pytest

from tasksuccess.core.errors import DataError
from tasksuccess.experiments.make_demo import MARKER, run


def test_demo_job_writes_data_model_and_report_and_can_rerun(tmp_path, capsys):
    out = tmp_path / "demo"
    for attempt in range(2):  # idempotent: the second run replaces what the first wrote, nothing else
        run(out, task="drawer-close", model="fcn", demos=2, size=64, fps=10, epochs=1, seed=0)
        if attempt == 0:
            (out / "notes.txt").write_text("the user's notes")
    assert (out / "notes.txt").read_text() == "the user's notes"
    printed = capsys.readouterr().out
    assert "all frames (pooled)" in printed
    assert (out / MARKER).exists()
    assert len([path for path in (out / "data" / "train").iterdir() if path.is_dir()]) == 2
    assert len([path for path in (out / "data" / "unseen-test").iterdir() if path.is_dir()]) == 2
    metrics = json.loads((out / "report" / "metrics.json").read_text())
    assert 0.0 <= metrics["pooled"]["accuracy"] <= 1.0
    assert (out / "report" / "probabilities.png").exists() and (out / "model" / "model.safetensors").exists()


def test_demo_job_writes_separate_target_episodes_for_domain_adaptation(tmp_path, capsys):
    out = tmp_path / "demo"
    run(out, task="drawer-close", model="adda", demos=2, size=64, fps=10, epochs=1, seed=0)
    test_names = {path.name for path in (out / "data" / "unseen-test").iterdir() if path.is_dir()}
    target_names = {path.name for path in (out / "data" / "unseen-target").iterdir() if path.is_dir()}
    assert len(target_names) == 2 and test_names.isdisjoint(target_names)


def test_demo_job_refuses_a_folder_it_did_not_make(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("keep")
    with pytest.raises(DataError, match="not made by `make demo`"):
        run(mine, task="drawer-close", model="fcn", demos=2, size=64, fps=10, epochs=1, seed=0)
    assert (mine / "thesis.tex").read_text() == "keep"
