"""Figures of an evaluation report, drawn on matplotlib Figures without pyplot.

No pyplot means no global figure registry and no GUI backend: these work on a
headless machine, from threads, and leak no open figures. The figures read what
`PlottedReport` names (an `EvaluationReport` has it): evaluate.py draws them, and this
module does not import it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from tasksuccess.core.metrics import precision_recall_curve, roc_curve

MAX_DEMOS_PLOTTED = 48


class PlottedReport(Protocol):
    """What the figures read of an evaluation report (evaluation/evaluate.py's `EvaluationReport`)."""

    model_name: str
    threshold: float
    demo_names: Sequence[str]
    labels: Sequence[np.ndarray]  # per demo, the success label of each frame
    probabilities: Sequence[np.ndarray]  # per demo, P(success) of each frame
    pooled: dict  # pooled metrics over every frame (roc_auc, average_precision ...)
    calibration: dict  # ECE and reliability bins


def save_figure(figure: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(figure)
    figure.savefig(path, dpi=100)
    figure.clear()
    return path


def _grid(count: int) -> tuple[int, int]:
    """Rows and columns: one column for a few demos, up to four for many."""
    columns = 1 if count <= 4 else 2 if count <= 12 else 3 if count <= 27 else 4
    return math.ceil(count / columns), columns


def plot_probabilities_over_time(report: PlottedReport, path: str | Path) -> Path:
    """P(success) per frame against the labelled success, one panel per demo, as the paper's figures.

    Shows the first MAX_DEMOS_PLOTTED demos; the title says when there were more.
    """
    count = min(len(report.probabilities), MAX_DEMOS_PLOTTED)
    rows, columns = _grid(count)
    figure = Figure(figsize=(6.0 * columns, 2.2 * rows + 0.8), layout="constrained")
    axes_grid = figure.subplots(rows, columns, squeeze=False, sharey=True)
    for index, axes in enumerate(axes_grid.flat):
        if index >= count:
            axes.set_visible(False)
            continue
        probabilities = report.probabilities[index]
        labels = report.labels[index]
        frames = np.arange(len(probabilities))
        # Each frame's label spans [i - 0.5, i + 0.5], so a lone last success frame still shows.
        edges = np.arange(len(labels) + 1) - 0.5
        axes.step(edges, np.r_[labels, labels[-1:]].astype(float), where="post", color="tab:green",
                  linewidth=1.5, label="labelled success")
        axes.plot(frames, probabilities, color="tab:blue", linewidth=1.5, marker="." if len(frames) < 30 else None,
                  label="P(success)")
        axes.axhline(report.threshold, color="tab:red", linestyle="--", linewidth=1.0,
                     label=f"threshold {report.threshold:g}")
        axes.set_ylim(-0.05, 1.05)
        axes.set_xlim(-0.5, len(probabilities) - 0.5)
        axes.xaxis.set_major_locator(MaxNLocator(integer=True))
        axes.set_title(report.demo_names[index], fontsize=9)
        if index % columns == 0:
            axes.set_ylabel("P(success)")
        if index >= count - columns:
            axes.set_xlabel("frame")
    handles, legend_labels = axes_grid.flat[0].get_legend_handles_labels()
    try:
        figure.legend(handles, legend_labels, loc="outside upper right", ncols=3, fontsize=8)
    except ValueError:  # matplotlib before 3.7 has no "outside" legends
        axes_grid.flat[0].legend(handles, legend_labels, loc="upper left", fontsize=7)
    shown = "" if count == len(report.probabilities) else f" (first {count} of {len(report.probabilities)} demos)"
    figure.suptitle(f"{report.model_name}: P(success) over time{shown}", x=0.01, ha="left", fontsize=11)
    return save_figure(figure, path)


def _undefined(axes, message: str) -> None:
    axes.text(0.5, 0.5, message, ha="center", va="center", transform=axes.transAxes, fontsize=9, wrap=True)


def plot_roc_pr(report: PlottedReport, path: str | Path) -> Path:
    """ROC and precision-recall curves over all frames, side by side, their areas in the legends."""
    labels = np.concatenate(report.labels)
    probabilities = np.concatenate(report.probabilities)
    figure = Figure(figsize=(10.0, 4.5), layout="constrained")
    roc_axes, pr_axes = figure.subplots(1, 2)

    roc_axes.plot([0, 1], [0, 1], color="grey", linestyle=":", linewidth=1.0, label="chance (ROC-AUC = 0.5)")
    if report.pooled.get("roc_auc") is not None:
        fpr, tpr, _ = roc_curve(labels, probabilities)
        roc_axes.plot(fpr, tpr, color="tab:blue", linewidth=1.8, label=f"ROC-AUC = {report.pooled['roc_auc']:.3f}")
    else:
        _undefined(roc_axes, "ROC undefined:\nthe labels hold only one class")
    roc_axes.set(xlim=(0, 1), ylim=(0, 1.02), xlabel="false positive rate (1 - TNR)", ylabel="true positive rate (recall)")
    roc_axes.set_title("ROC curve", fontsize=10)
    roc_axes.legend(loc="lower right", fontsize=8)

    if report.pooled.get("average_precision") is not None:
        precision, recall, _ = precision_recall_curve(labels, probabilities)
        pr_axes.step(
            recall, precision, where="post", color="tab:orange", linewidth=1.8,
            label=f"AP (PR-AUC) = {report.pooled['average_precision']:.3f}",
        )
        prevalence = float(labels.mean())
        pr_axes.axhline(prevalence, color="grey", linestyle=":", linewidth=1.0, label=f"chance (AP = {prevalence:.3f})")
        pr_axes.legend(loc="lower left", fontsize=8)
    else:
        _undefined(pr_axes, "precision-recall undefined:\nno frame is labelled success")
    pr_axes.set(xlim=(0, 1), ylim=(0, 1.02), xlabel="recall", ylabel="precision")
    pr_axes.set_title("Precision-recall curve (the paper's \"AUC\")", fontsize=10)

    figure.suptitle(f"{report.model_name}: {len(labels)} frames of {len(report.labels)} demos", fontsize=11)
    return save_figure(figure, path)


def plot_reliability(report: PlottedReport, path: str | Path) -> Path:
    """Reliability diagram: success share against mean P(success) per bin, with how many frames each holds."""
    bins = [row for row in report.calibration["bins"] if row["frames"]]
    figure = Figure(figsize=(5.5, 5.0), layout="constrained")
    axes, counts = figure.subplots(2, 1, sharex=True, height_ratios=(3, 1))
    axes.plot([0, 1], [0, 1], color="grey", linestyle=":", linewidth=1.0, label="perfectly calibrated")
    axes.plot([row["mean_probability"] for row in bins], [row["success_share"] for row in bins], color="tab:blue",
              marker="o", linewidth=1.5, label=f"ECE = {report.calibration['ece']:.3f}")
    axes.set(xlim=(0, 1), ylim=(0, 1.02), ylabel="share of frames labelled success")
    axes.legend(loc="upper left", fontsize=8)
    axes.set_title(f"{report.model_name}: reliability of P(success)", fontsize=10)
    width = 1.0 / len(report.calibration["bins"])
    counts.bar([row["low"] + width / 2 for row in bins], [row["frames"] for row in bins], width=width * 0.9,
               color="tab:grey")
    counts.set(xlabel="P(success), binned", ylabel="frames")
    return save_figure(figure, path)
