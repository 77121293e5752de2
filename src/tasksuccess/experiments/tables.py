"""The experiment report's tables, computed from the cells' records: the paper's layout, the sweep, timings, settings.

Each table is plain data (`Table`: a title, columns, rows of values), so the
HTML page, the Markdown file and the tests read the same numbers. A value over
several seeds is a `Spread` (mean, standard deviation, count) shown as
"0.912 ± 0.010".
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from tasksuccess.evaluation.text_tables import format_value
from tasksuccess.experiments.plan import Plan

# REFERENCE.md section 3: averages over the paper's tasks, 5 training demos, unseen-condition test demos;
# ACC / F1 / "AUC" (average precision, the area under the precision-recall curve).
PAPER_RESULTS = {
    "nasnet": {"Kitchen": (0.619, 0.163, 0.419), "MIME": (0.881, 0.617, 0.717)},
    "fcn": {"Kitchen": (0.824, 0.627, 0.759), "MIME": (0.903, 0.692, 0.798)},
    "t-fcn": {"Kitchen": (0.913, 0.806, 0.864), "MIME": (0.868, 0.766, 0.835)},
    "attention-rnn": {"Kitchen": (0.838, 0.695, 0.878), "MIME": (0.856, 0.628, 0.770)},
    "transformer": {"Kitchen": (0.857, 0.634, 0.780), "MIME": (0.858, 0.645, 0.808)},
    "dann": {"Kitchen": (0.918, 0.833, 0.891), "MIME": (0.941, 0.784, 0.837)},
    "adda": {"Kitchen": (0.958, 0.915, 0.930), "MIME": (0.941, 0.761, 0.831)},
    "t-fcn-adda": {"Kitchen": (0.973, 0.945, 0.964), "MIME": (0.955, 0.840, 0.907)},
}
PAPER_DEMOS = 5
PAPER_TEST_SECONDS = {"nasnet": 0.80, "fcn": 0.028, "t-fcn": 0.056}  # per image, on a GTX 750 Ti (the paper's)
METRIC_LABELS = {"accuracy": "ACC", "f1": "F1", "average_precision": "AP", "tpr": "TPR", "tnr": "TNR",
                 "roc_auc": "ROC-AUC", "precision": "Precision", "recall": "Recall", "voc": "VOC",
                 "final_progress_ranked_right": "Pairs-by-final", "return_ranked_right": "Pairs-by-return"}
PROGRESS_NOTE = ("The progress (a timing path's output) as a dense reward: VOC is the mean value-order "
                 "correlation (GVL, Ma et al. 2024: Spearman's rank correlation of the progress with the frame index) "
                 "over the test demos that end in success; Pairs-by-final and Pairs-by-return, the share of "
                 "(successful, unsuccessful) test demo pairs whose successful one has the higher final progress, and "
                 "the higher return of the progress reward. n/a: a model without a timing path, or no test demo that "
                 "ends unsuccessful.")


@dataclass(frozen=True)
class Spread:
    mean: float
    std: float
    count: int

    def __str__(self) -> str:
        if self.count > 1:
            return f"{self.mean:.3f} ± {self.std:.3f}"
        return f"{self.mean:.3f}"


def spread(values: Sequence[float | None]) -> Spread | None:
    values = [float(value) for value in values if value is not None and math.isfinite(value)]
    if not values:
        return None
    return Spread(float(np.mean(values)), float(np.std(values)), len(values))


@dataclass
class Table:
    id: str
    title: str
    columns: list[str]
    rows: list[list] = field(default_factory=list)
    note: str = ""
    groups: list[tuple[str, int]] = field(default_factory=list)  # a header row above: (label, columns spanned)
    digits: dict[str, int] = field(default_factory=dict)  # decimals of a column's numbers (default 3)

    def text_rows(self) -> list[list[str]]:
        digits = [self.digits.get(column, 3) for column in self.columns]
        return [[cell_text(value, places) for value, places in zip(row, digits)] for row in self.rows]


def cell_text(value, digits: int = 3) -> str:
    if isinstance(value, Spread):
        return str(value)
    return format_value(value, digits)


def records_by_cell(records: list[dict]) -> dict[tuple, dict]:
    return {(r["cell"]["model"], r["cell"]["task"], r["cell"]["demos"], r["cell"]["seed"]): r for r in records}


def task_mean_per_seed(plan: Plan, index: dict, model: str, demos: int, metric: str) -> list[float]:
    """The mean over tasks of one seed's cells, for each seed whose every task finished."""
    means = []
    for seed in plan.seeds:
        values = [index.get((model, task, demos, seed), {}).get("metrics", {}).get(metric) for task in plan.data.tasks]
        if all(value is not None for value in values):
            means.append(float(np.mean(values)))
    return means


def _seeds(plan: Plan, index: dict, model: str, task: str, demos: int, metric: str) -> list:
    return [index[(model, task, demos, seed)]["metrics"].get(metric) for seed in plan.seeds
            if (model, task, demos, seed) in index]


def metric_table(plan: Plan, records: list[dict], metrics: Sequence[str], table_id: str, title: str,
                 note: str = "") -> Table:
    """One row per model; per task the metrics, then their mean over tasks (the paper's Table layout)."""
    index, demos = records_by_cell(records), plan.table_demos
    labels = [METRIC_LABELS[metric] for metric in metrics]
    columns = ["Model"] + [f"{task} {label}" for task in plan.data.tasks for label in labels] + [f"Mean {label}" for label in labels]
    table = Table(table_id, title, columns, groups=[("", 1)] + [(task, len(metrics)) for task in plan.data.tasks]
                  + [("Mean over tasks", len(metrics))], note=note)
    for model in plan.models:
        row = [model]
        for task in plan.data.tasks:
            row += [spread(_seeds(plan, index, model, task, demos, metric)) for metric in metrics]
        row += [spread(task_mean_per_seed(plan, index, model, demos, metric)) for metric in metrics]
        table.rows.append(row)
    return table


def progress_table(plan: Plan, records: list[dict]) -> Table:
    """The progress as a dense reward (VOC, the episode pairs ranked right) per model and task: the paper's layout."""
    return metric_table(plan, records, ("voc", "final_progress_ranked_right", "return_ranked_right"), "progress",
                        f"The progress as a dense reward per model and task ({plan.table_demos} training demos, "
                        f"tested in the {plan.data.unseen!r} look)", PROGRESS_NOTE)


def paper_table(plan: Plan, records: list[dict]) -> Table:
    """Our mean over tasks beside the paper's means on Kitchen and MIME, for the paper's setting only."""
    index, demos = records_by_cell(records), plan.table_demos
    columns = ["Model", "Ours ACC", "Ours F1", "Ours AP", "Kitchen ACC", "Kitchen F1", "Kitchen AP",
               "MIME ACC", "MIME F1", "MIME AP"]
    matches = demos == PAPER_DEMOS and plan.data.unseen != plan.data.train
    note = (f"Ours: the mean over this plan's {len(plan.data.tasks)} task(s) ({', '.join(plan.data.tasks)}; "
            f"{plan.data.source} data), {demos} training demos, tested in the {plan.data.unseen!r} look; the paper: "
            f"its means over the Kitchen and MIME tasks, 5 training demos, unseen-condition test demos. The data "
            f"sets differ, the protocol is the same.")
    if not matches:
        note = (f"The paper's setting is {PAPER_DEMOS} training demos tested in an unseen condition; this plan's "
                f"tables use {demos} demos and the {plan.data.unseen!r} look, so no figure is put beside the paper's.")
    table = Table("paper", "Ours beside the paper", columns, note=note,
                  groups=[("", 1), ("Ours", 3), ("Paper, Kitchen", 3), ("Paper, MIME", 3)])
    for model in plan.models:
        ours = [spread(task_mean_per_seed(plan, index, model, demos, metric)) if matches else None
                for metric in ("accuracy", "f1", "average_precision")]
        paper = PAPER_RESULTS.get(model, {})
        table.rows.append([model] + ours + list(paper.get("Kitchen", (None,) * 3)) + list(paper.get("MIME", (None,) * 3)))
    return table


def sweep_table(plan: Plan, records: list[dict]) -> Table:
    """ACC and F1 against the number of training demos, mean over tasks (spread over seeds)."""
    index = records_by_cell(records)
    columns = ["Model"] + [f"{demos} demos {label}" for demos in plan.demos for label in ("ACC", "F1")]
    table = Table("sweep", "Accuracy and F1 against the number of training demos (mean over tasks)", columns,
                  groups=[("", 1)] + [(f"{demos} training demo{'s' if demos > 1 else ''}", 2) for demos in plan.demos])
    for model in plan.models:
        row = [model]
        for demos in plan.demos:
            row += [spread(task_mean_per_seed(plan, index, model, demos, metric)) for metric in ("accuracy", "f1")]
        table.rows.append(row)
    return table


def timing_table(plan: Plan, records: list[dict]) -> Table:
    by_model = defaultdict(list)
    for record in records:
        by_model[record["cell"]["model"]].append(record)
    columns = ["Model", "Training ms/image", "Test ms/image", "Paper test ms/image (GTX 750 Ti)", "Seconds per cell",
               "Cells"]
    table = Table("timing", "Training and test time per image", columns,
                  digits={"Training ms/image": 1, "Test ms/image": 1, "Paper test ms/image (GTX 750 Ti)": 0,
                          "Seconds per cell": 0},
                  note=f"Means over this plan's finished cells on this machine's CPU, {plan.threads} thread(s) per "
                       f"cell; training time per image passed through the network (every epoch, fold and member), "
                       f"test time per test frame (batch 64, P(success) of every member). The paper's test times "
                       f"are on a GTX 750 Ti GPU at its own image sizes.")
    for model in plan.models:
        cells = by_model.get(model, [])
        timing = [cell["timing"] for cell in cells]
        paper = PAPER_TEST_SECONDS.get(model)
        table.rows.append([model, _mean([t["train_seconds_per_image"] * 1e3 for t in timing]),
                           _mean([t["test_seconds_per_image"] * 1e3 for t in timing]), paper * 1e3 if paper else None,
                           _mean([t["cell_seconds"] for t in timing]), len(cells)])
    return table


def settings_table(plan: Plan, records: list[dict]) -> Table:
    columns = ["Cell", "Model", "Task", "Demos", "Seed", "Image size", "Epochs (best)", "Threshold", "Rule",
               "Decoder", "Test frames", "Seconds", "Finished", "Model folder"]
    table = Table("settings", "Every cell and its settings", columns, digits={"Seconds": 0},
                  note="Every option a cell trained with is in cells.json (settings.options); the model folder "
                       "loads with tasksuccess.load().")
    for record in sorted(records, key=lambda r: r["name"]):
        cell, options = record["cell"], record["settings"]["options"]
        table.rows.append([record["name"], cell["model"], cell["task"], cell["demos"], cell["seed"],
                           options.get("image_size", "model's own"), f"{options.get('epochs')} ({record.get('best_epoch')})",
                           record["threshold"]["value"], record["threshold"]["rule"], record["threshold"]["decoder"],
                           record["test_frames"], record["timing"]["cell_seconds"], record["finished_at"][:19],
                           f"cells/{record['name']}/{record['model_folder']}"])
    return table


def _mean(values: Sequence[float | None]) -> float | None:
    values = [value for value in values if value is not None]
    return float(np.mean(values)) if values else None


def all_tables(plan: Plan, records: list[dict]) -> list[Table]:
    demos = plan.table_demos
    where = f"{demos} training demos, tested in the {plan.data.unseen!r} look, pooled over each task's test frames"
    tables = [
        metric_table(plan, records, ("accuracy", "f1", "average_precision"), "accuracy",
                     f"ACC, F1 and AP (PR-AUC) per model and task ({where})"),
        metric_table(plan, records, ("tpr", "tnr"), "rates", f"TPR and TNR per model and task ({where})"),
    ]
    if any(record["metrics"].get("voc") is not None for record in records):  # a model with a timing path
        tables.append(progress_table(plan, records))
    tables.append(paper_table(plan, records))
    if len(plan.demos) > 1:
        tables.append(sweep_table(plan, records))
    tables += [timing_table(plan, records), settings_table(plan, records)]
    return tables
