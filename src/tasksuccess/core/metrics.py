"""Frame-level metrics of a success classifier, in numpy alone.

Numpy alone so that scoring a model never needs scikit-learn; outside evaluation/
because training scores its epochs with them too. The tests check every number
here against scikit-learn. The positive class is "success".
"""

from __future__ import annotations

import numpy as np


def _validated(labels, probabilities) -> tuple[np.ndarray, np.ndarray]:
    """Labels as bool and probabilities as float64, both 1-D and of one length."""
    labels = np.asarray(labels)
    probabilities = np.asarray(probabilities, dtype=np.float64)
    if labels.ndim != 1 or probabilities.ndim != 1:
        raise ValueError(
            f"labels and probabilities must be 1-D, got shapes {labels.shape} and {probabilities.shape}"
        )
    if labels.shape != probabilities.shape:
        raise ValueError(f"{labels.size} labels but {probabilities.size} probabilities")
    if labels.size == 0:
        raise ValueError("no frames to score")
    if labels.dtype != bool:
        if not np.isin(labels, (0, 1)).all():
            raise ValueError("labels must be bool or 0/1")
        labels = labels.astype(bool)
    if not np.isfinite(probabilities).all():
        raise ValueError("probabilities contain NaN or infinity")
    return labels, probabilities


def _counts_at_thresholds(labels: np.ndarray, scores: np.ndarray):
    """True and false positives when predicting success at each distinct score, highest first.

    Tied scores share one threshold, so a tie moves the curve diagonally rather
    than in an order-dependent staircase.
    """
    order = np.argsort(-scores, kind="mergesort")
    sorted_scores = scores[order]
    sorted_labels = labels[order]
    last_of_each_score = np.r_[np.flatnonzero(np.diff(sorted_scores)), sorted_labels.size - 1]
    true_positives = np.cumsum(sorted_labels, dtype=np.float64)[last_of_each_score]
    false_positives = 1.0 + last_of_each_score - true_positives
    return true_positives, false_positives, sorted_scores[last_of_each_score]


def roc_curve(labels, probabilities) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ROC points (fpr, tpr, thresholds), from (0, 0) at threshold +inf to (1, 1).

    Point i predicts success where probability >= thresholds[i]. Needs both
    classes in the labels (a rate over an empty class is undefined).
    """
    labels, probabilities = _validated(labels, probabilities)
    if labels.all() or not labels.any():
        raise ValueError("an ROC curve needs both success and non-success frames")
    true_positives, false_positives, thresholds = _counts_at_thresholds(labels, probabilities)
    true_positives = np.r_[0.0, true_positives]
    false_positives = np.r_[0.0, false_positives]
    thresholds = np.r_[np.inf, thresholds]
    return false_positives / false_positives[-1], true_positives / true_positives[-1], thresholds


def precision_recall_curve(labels, probabilities) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Precision-recall points as scikit-learn returns them (thresholds ascending).

    precision and recall have one more entry than thresholds: the final point
    (precision 1, recall 0) has no threshold. Needs at least one success frame.
    """
    labels, probabilities = _validated(labels, probabilities)
    if not labels.any():
        raise ValueError("a precision-recall curve needs at least one success frame")
    true_positives, false_positives, thresholds = _counts_at_thresholds(labels, probabilities)
    precision = true_positives / (true_positives + false_positives)
    recall = true_positives / true_positives[-1]
    return np.r_[precision[::-1], 1.0], np.r_[recall[::-1], 0.0], thresholds[::-1]


def roc_auc(labels, probabilities) -> float | None:
    """Area under the ROC curve (trapezoid rule); None when one class is absent."""
    labels, probabilities = _validated(labels, probabilities)
    if labels.all() or not labels.any():
        return None
    fpr, tpr, _ = roc_curve(labels, probabilities)
    return float(np.sum(np.diff(fpr) * (tpr[1:] + tpr[:-1]) / 2.0))


def average_precision(labels, probabilities) -> float | None:
    """Area under the precision-recall curve as sum_n (R_n - R_{n-1}) P_n.

    This is scikit-learn's average_precision_score (no interpolation) and what
    the paper's "AUC" column reports. None when there is no success frame.
    """
    labels, probabilities = _validated(labels, probabilities)
    if not labels.any():
        return None
    precision, recall, _ = precision_recall_curve(labels, probabilities)
    return float(-np.sum(np.diff(recall) * precision[:-1]))


def _ratio(numerator: int, denominator: int) -> float:
    return float(numerator) / denominator if denominator else 0.0


def binary_metrics(labels, probabilities, threshold: float = 0.5) -> dict:
    """Every number the paper reports, and the ones it should have, for one set of frames.

    A frame is predicted success when its probability >= threshold. A ratio
    whose denominator is zero is 0.0, as scikit-learn's zero_division=0: precision
    when nothing is predicted success, recall (tpr) when no frame is a success,
    tnr when every frame is a success, f1 when both precision and recall are
    undefined. The threshold-free scores are None rather than NaN when they are
    undefined: roc_auc when one class is absent, average_precision when no frame
    is a success. Every value is a plain Python number, so the dict is JSON-safe.
    """
    labels, probabilities = _validated(labels, probabilities)
    predicted = probabilities >= threshold
    tp = int(np.sum(predicted & labels))
    fp = int(np.sum(predicted & ~labels))
    fn = int(np.sum(~predicted & labels))
    tn = int(np.sum(~predicted & ~labels))
    recall = _ratio(tp, tp + fn)
    return {
        "accuracy": _ratio(tp + tn, labels.size),
        "precision": _ratio(tp, tp + fp),
        "recall": recall,
        "f1": _ratio(2 * tp, 2 * tp + fp + fn),
        "roc_auc": roc_auc(labels, probabilities),
        "average_precision": average_precision(labels, probabilities),
        "tpr": recall,
        "tnr": _ratio(tn, tn + fp),
        "confusion": {"tn": tn, "fp": fp, "fn": fn, "tp": tp},
        "threshold": float(threshold),
        "n_frames": int(labels.size),
        "n_success": int(labels.sum()),
    }


def brier_score(labels, probabilities) -> float:
    """Mean squared difference between P(success) and the 0/1 label (lower is better)."""
    labels, probabilities = _validated(labels, probabilities)
    return float(np.mean((probabilities - labels) ** 2))


def reliability_bins(labels, probabilities, bins: int = 10) -> list[dict]:
    """Frames grouped by P(success) into equal-width bins: count, mean probability, success share."""
    labels, probabilities = _validated(labels, probabilities)
    which = np.minimum((probabilities * bins).astype(int), bins - 1)
    rows = []
    for index in range(bins):
        members = which == index
        count = int(members.sum())
        rows.append({
            "low": index / bins, "high": (index + 1) / bins, "frames": count,
            "mean_probability": float(probabilities[members].mean()) if count else None,
            "success_share": float(labels[members].mean()) if count else None,
        })
    return rows


def expected_calibration_error(labels, probabilities, bins: int = 10) -> float:
    """Frame-weighted mean |success share - mean P(success)| over equal-width probability bins."""
    labels, _ = _validated(labels, probabilities)
    return float(sum(row["frames"] * abs(row["success_share"] - row["mean_probability"])
                     for row in reliability_bins(labels, probabilities, bins) if row["frames"]) / labels.size)


# ---- a dense reward's order: progress over an episode, episodes against each other ------------------------------


def _average_ranks(values: np.ndarray) -> np.ndarray:
    """Ranks 1..n of `values`, tied values sharing the mean of their ranks (as Spearman's correlation ranks them)."""
    order = np.argsort(values, kind="mergesort")
    ranks = np.empty(len(values))
    ranks[order] = np.arange(1, len(values) + 1)
    _, group, counts = np.unique(values, return_inverse=True, return_counts=True)
    return (np.bincount(group, ranks) / counts)[group]


def value_order_correlation(progress) -> float | None:
    """VOC (GVL, Ma et al. 2024): Spearman's rank correlation between an episode's predicted progress and its frame
    index, in [-1, 1]: 1 when the progress rises with every frame, -1 when it falls with every one. A constant progress
    orders nothing and counts 0; an episode of fewer than two frames has no order (None)."""
    progress = np.asarray(progress, dtype=np.float64)
    if progress.ndim != 1 or not np.isfinite(progress).all():
        raise ValueError(f"progress must be 1-D and finite, got shape {progress.shape}")
    if len(progress) < 2:
        return None
    ranks = _average_ranks(progress) - (len(progress) + 1) / 2.0  # centred, as the frames' ranks below
    frames = np.arange(len(progress)) - (len(progress) - 1) / 2.0
    if not ranks.any():
        return 0.0
    return float(np.sum(ranks * frames) / np.sqrt(np.sum(ranks**2) * np.sum(frames**2)))


def pairs_ranked_right(successful, unsuccessful) -> float | None:
    """The share of (successful, unsuccessful) episode pairs whose successful episode has the higher value (a final
    progress, a return); a tie counts half, as ROC-AUC counts it. None without episodes of both kinds."""
    successful, unsuccessful = (np.asarray(values, dtype=np.float64).reshape(-1)
                                for values in (successful, unsuccessful))
    if not successful.size or not unsuccessful.size:
        return None
    higher = successful[:, None] - unsuccessful[None, :]
    return float(((higher > 0).sum() + 0.5 * (higher == 0).sum()) / higher.size)
