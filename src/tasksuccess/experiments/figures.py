"""The experiment report's figures: the demo-count sweep, P(success) over time per model, ROC and PR curves per model.

Drawn from the cells' records and their saved evaluation reports (per-frame
probabilities), on matplotlib Figures without pyplot, as evaluation/plots.py.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from tasksuccess.evaluation.evaluate import EvaluationReport
from tasksuccess.core.metrics import average_precision, precision_recall_curve, roc_auc, roc_curve
from tasksuccess.evaluation.plots import save_figure
from tasksuccess.experiments.plan import Plan
from tasksuccess.experiments.tables import records_by_cell, task_mean_per_seed

COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive",
           "tab:cyan", "tab:grey")


def _colour(plan: Plan, model: str) -> str:
    return COLOURS[plan.models.index(model) % len(COLOURS)]


def plot_sweep(plan: Plan, records: list[dict], path: Path) -> Path:
    """ACC and F1 against the number of training demos: mean over tasks, one line per model, the band spanning
    the seeds (each seed's mean over tasks)."""
    index = records_by_cell(records)
    figure = Figure(figsize=(10.0, 4.2), layout="constrained")
    panels = figure.subplots(1, 2, sharex=True)
    for axes, metric, label in zip(panels, ("accuracy", "f1"), ("ACC", "F1")):
        for model in plan.models:
            counts, means, lows, highs = [], [], [], []
            for demos in sorted(plan.demos):
                values = task_mean_per_seed(plan, index, model, demos, metric)
                if values:
                    counts.append(demos)
                    means.append(np.mean(values))
                    lows.append(np.min(values))
                    highs.append(np.max(values))
            if not counts:
                continue
            colour = _colour(plan, model)
            axes.plot(counts, means, marker="o", color=colour, linewidth=1.6, label=model)
            if len(plan.seeds) > 1:
                axes.fill_between(counts, lows, highs, color=colour, alpha=0.15, linewidth=0)
        axes.set(xlabel="training demos", ylabel=f"{label} (mean over tasks)", ylim=(0, 1.02))
        axes.set_xticks(sorted(plan.demos))
        axes.grid(alpha=0.3)
        axes.set_title(f"{label} against the number of training demos", fontsize=10)
    panels[0].legend(fontsize=8, loc="lower right")
    spread = f"; bands: range over {len(plan.seeds)} seeds" if len(plan.seeds) > 1 else ""
    figure.suptitle(f"Demo-count sweep, tested in the {plan.data.unseen!r} look{spread}", fontsize=11)
    return save_figure(figure, path)


def _evaluation_report_of(out: Path, record: dict) -> EvaluationReport:
    return EvaluationReport.load(out / "cells" / record["name"] / record["report_folder"])


def shown_cells(plan: Plan, records: list[dict], task: str) -> list[dict]:
    """The table's cells of one task: the table's demo count and the first seed that finished."""
    index = records_by_cell(records)
    for seed in plan.seeds:
        cells = [index[key] for key in ((model, task, plan.table_demos, seed) for model in plan.models) if key in index]
        if cells:
            return cells
    return []


def plot_over_time(plan: Plan, out: Path, records: list[dict], path: Path, demo_index: int = 0) -> Path:
    """P(success) over one test demo per task, every model on the same axes, with the labelled success."""
    tasks = [task for task in plan.data.tasks if shown_cells(plan, records, task)]
    figure = Figure(figsize=(10.0, 2.4 * max(1, len(tasks)) + 0.6), layout="constrained")
    panels = figure.subplots(max(1, len(tasks)), 1, squeeze=False)[:, 0]
    for axes, task in zip(panels, tasks):
        name = None
        for record in shown_cells(plan, records, task):
            evaluation_report = _evaluation_report_of(out, record)
            index = min(demo_index, len(evaluation_report.probabilities) - 1)
            name, labels = evaluation_report.demo_names[index], evaluation_report.labels[index]
            probabilities = evaluation_report.probabilities[index]
            axes.plot(np.arange(len(probabilities)), probabilities, color=_colour(plan, record["cell"]["model"]),
                      linewidth=1.4, label=record["cell"]["model"])
        edges = np.arange(len(labels) + 1) - 0.5
        axes.step(edges, np.r_[labels, labels[-1:]].astype(float), where="post", color="black", linewidth=1.2,
                  linestyle="--", label="labelled success")
        axes.set(ylim=(-0.05, 1.05), xlim=(-0.5, len(labels) - 0.5), ylabel="P(success)")
        axes.set_title(f"{task}: test demo {name}", fontsize=9)
    panels[-1].set_xlabel("frame")
    panels[0].legend(fontsize=7, loc="upper left", ncols=3)
    figure.suptitle(f"P(success) over time, {plan.table_demos} training demos, {plan.data.unseen!r} look", fontsize=11)
    return save_figure(figure, path)


def plot_roc_pr(plan: Plan, out: Path, records: list[dict], path: Path) -> Path:
    """ROC and precision-recall curves per model over every test frame of every task (the table's cells)."""
    figure = Figure(figsize=(10.0, 4.5), layout="constrained")
    roc_axes, pr_axes = figure.subplots(1, 2)
    roc_axes.plot([0, 1], [0, 1], color="grey", linestyle=":", linewidth=1.0, label="chance")
    for model in plan.models:
        labels, probabilities = [], []
        for task in plan.data.tasks:
            for record in shown_cells(plan, records, task):
                if record["cell"]["model"] == model:
                    evaluation_report = _evaluation_report_of(out, record)
                    labels += evaluation_report.labels
                    probabilities += evaluation_report.probabilities
        if not labels:
            continue
        labels, probabilities = np.concatenate(labels), np.concatenate(probabilities)
        if labels.all() or not labels.any():
            continue
        colour = _colour(plan, model)
        fpr, tpr, _ = roc_curve(labels, probabilities)
        roc_axes.plot(fpr, tpr, color=colour, linewidth=1.5, label=f"{model} ({roc_auc(labels, probabilities):.3f})")
        precision, recall, _ = precision_recall_curve(labels, probabilities)
        pr_axes.step(recall, precision, where="post", color=colour, linewidth=1.5,
                     label=f"{model} ({average_precision(labels, probabilities):.3f})")
    roc_axes.set(xlim=(0, 1), ylim=(0, 1.02), xlabel="false positive rate (1 - TNR)", ylabel="true positive rate")
    roc_axes.set_title("ROC curves (ROC-AUC)", fontsize=10)
    roc_axes.legend(fontsize=7, loc="lower right")
    pr_axes.set(xlim=(0, 1), ylim=(0, 1.02), xlabel="recall", ylabel="precision")
    pr_axes.set_title("Precision-recall curves (AP, the paper's \"AUC\")", fontsize=10)
    pr_axes.legend(fontsize=7, loc="lower left")
    figure.suptitle(f"Every test frame of every task, {plan.table_demos} training demos, first seed", fontsize=11)
    return save_figure(figure, path)
