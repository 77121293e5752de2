"""Plans: parsing, presets, checks that name the key, and which settings make a cell stale."""

from __future__ import annotations

import pytest

from tasksuccess.core.errors import ConfigError
from tasksuccess.experiments import load_plan
from tasksuccess.experiments.estimate import estimate_seconds
from tasksuccess.experiments.plan import fingerprint, plan_from_dict

TINY = """
[data]
source = "synthetic"
tasks = ["push-block"]
test_demos = 2
target_demos = 2
[grid]
models = ["fcn", "dann"]
demos = [2, 3]
seeds = [0, 1]
image_size = 64
epochs = 1
[options]
folds = 2
[models.dann]
domain_lambda = 0.5
"""


def tiny(**changes) -> dict:
    import tomllib

    raw = tomllib.loads(TINY)
    for key, value in changes.items():
        section, name = key.split(".")
        raw.setdefault(section, {})[name] = value
    return raw


def test_a_plan_expands_into_its_grid_of_cells(tmp_path):
    path = tmp_path / "plan.toml"
    path.write_text(TINY)
    plan = load_plan(path)
    cells = plan.cells()
    assert len(cells) == 2 * 1 * 2 * 2
    assert {(cell.model, cell.demos, cell.seed) for cell in cells} == {
        (model, demos, seed) for model in ("fcn", "dann") for demos in (2, 3) for seed in (0, 1)}
    assert cells[0].name == "push-block__fcn__demos-2__seed-0"
    assert plan.cell_options("fcn") == {"image_size": 64, "epochs": 1, "folds": 2}
    assert plan.cell_options("dann") == {"image_size": 64, "epochs": 1, "folds": 2, "domain_lambda": 0.5}
    assert plan.table_demos == 3  # no 5 in the sweep: the largest
    assert plan.text == TINY


def test_a_yaml_plan_reads_as_the_same_plan(tmp_path):
    yaml = pytest.importorskip("yaml")
    path = tmp_path / "plan.yaml"
    path.write_text(yaml.safe_dump(tiny()))
    assert load_plan(path).cells() == plan_from_dict(tiny()).cells()
    assert load_plan(path).cell_settings(load_plan(path).cells()[0]) == plan_from_dict(tiny()).cell_settings(
        plan_from_dict(tiny()).cells()[0])


def test_presets_load_and_the_quick_one_is_the_issues_grid():
    quick = load_plan("quick")
    assert len(quick.data.tasks) == 3 and quick.demos == (5,) and quick.seeds == (0,)
    assert set(quick.models) == {"fcn", "t-fcn", "attention-rnn", "transformer", "dann", "adda", "t-fcn-adda"}
    paper = load_plan("paper")
    assert len(paper.models) == 8 and 1 in paper.demos and 10 in paper.demos and paper.table_demos == 5
    assert "image_size" not in paper.cell_options("nasnet")  # the pretrained backbone keeps its own input size
    assert estimate_seconds(paper, paper.cells()) > 10 * estimate_seconds(quick, quick.cells()) > 0


@pytest.mark.parametrize("changes, words", [
    ({"grid.models": ["fcn", "no-such-model"]}, "no model named 'no-such-model'"),
    ({"grid.demos": [0]}, "grid.demos must be a whole number of at least 1"),
    ({"grid.demos": [2, 2]}, "grid.demos names a number twice"),
    ({"grid.image_size": "big"}, "grid.image_size"),
    ({"grid.colour": 1}, "unknown key(s) colour in [grid]"),
    ({"data.source": "/no/such/folder"}, "neither sim, synthetic nor a folder"),
    ({"options.seed": 3}, "'seed' is set per cell by the grid"),
    ({"options.not_an_option": 3}, "not_an_option is an option of none of grid.models"),
    ({"options.folds": "three"}, "fcn"),
    ({"models.fcn": {"domain_lambda": 1.0}}, "[models.fcn]: unknown option(s) domain_lambda"),
    ({"report.main_demos": 5}, "report.main_demos = 5 is not one of grid.demos"),
])
def test_a_wrong_plan_names_the_key(changes, words):
    with pytest.raises(ConfigError) as error:
        plan_from_dict(tiny(**changes), "my-plan.toml")
    assert words in str(error.value) and "my-plan.toml" in str(error.value)


def test_a_sim_plan_checks_its_task_names():
    with pytest.raises(ConfigError, match="no simulator task 'open-the-fridge'"):
        plan_from_dict(tiny(**{"data.source": "sim", "data.tasks": ["open-the-fridge"]}))


def test_a_folder_source_finds_its_tasks_and_needs_target_folders_for_adaptation(tmp_path):
    for task in ("pour", "stack"):
        for split in ("train", "test"):
            (tmp_path / task / split).mkdir(parents=True)
    raw = tiny(**{"data.source": str(tmp_path)})
    del raw["data"]["tasks"]
    raw.pop("models")
    raw["grid"]["models"] = ["fcn"]
    assert plan_from_dict(raw).data.tasks == ("pour", "stack")
    raw["grid"]["models"] = ["fcn", "dann"]
    with pytest.raises(ConfigError, match="target folder"):
        plan_from_dict(raw)
    for task in ("pour", "stack"):
        (tmp_path / task / "target").mkdir()
    assert plan_from_dict(raw).data.tasks == ("pour", "stack")


def test_a_cells_fingerprint_changes_with_what_its_numbers_depend_on_only():
    base = plan_from_dict(tiny())
    fcn_cell = base.cells()[0]
    assert fcn_cell.model == "fcn"

    def print_of(raw, cell=fcn_cell):
        return fingerprint(plan_from_dict(raw).cell_settings(cell))

    same = print_of(tiny())
    assert print_of(tiny(**{"grid.epochs": 2})) != same
    assert print_of(tiny(**{"data.unseen": "random:3"})) != same
    assert print_of(tiny(**{"run.threads": 2})) != same
    # Another model's option, more seeds, or more models leave an fcn cell valid.
    assert print_of(tiny(**{"models.dann": {"domain_lambda": 0.9}})) == same
    assert print_of(tiny(**{"grid.seeds": [0, 1, 2]})) == same
    fcn_only = tiny(**{"grid.models": ["fcn"]})
    fcn_only.pop("models")
    assert print_of(fcn_only) == same


def test_the_plan_in_the_docs_is_a_valid_plan():
    import re
    from pathlib import Path

    page = (Path(__file__).parents[2] / "docs" / "experiments.md").read_text()
    text = re.search(r"```toml\n(\[data\].*?)```", page, re.S).group(1)
    plan = plan_from_dict(__import__("tomllib").loads(text), "docs/experiments.md", text)
    assert len(plan.cells()) == 3 * 2 * 4 * 3
    assert plan.cell_options("t-fcn-adda")["domain_weight"] == 1.0 and plan.cell_options("fcn")["augment"] == "strong"


def test_a_plan_survives_its_json_round_trip():
    plan = plan_from_dict(tiny(**{"report.main_demos": 2}))
    again = plan_from_dict(plan.to_dict())
    assert again.cells() == plan.cells() and again.table_demos == 2
    assert [again.cell_settings(cell) for cell in again.cells()] == [plan.cell_settings(cell) for cell in plan.cells()]
