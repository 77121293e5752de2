"""Evaluation: frame-level metrics, the evaluation report (text tables, JSON) and plots of a trained classifier."""

from tasksuccess.evaluation.evaluate import EvaluationReport, evaluate
from tasksuccess.core.metrics import (
    average_precision,
    binary_metrics,
    precision_recall_curve,
    roc_auc,
    roc_curve,
)
from tasksuccess.evaluation.text_tables import format_table, write_json

__all__ = [
    "EvaluationReport",
    "average_precision",
    "binary_metrics",
    "evaluate",
    "format_table",
    "precision_recall_curve",
    "roc_auc",
    "roc_curve",
    "write_json",
]
