"""The decision threshold a trained classifier ships with, and the rules that choose it.

A network trained on five demos is not calibrated, so 0.5 is a choice to be
measured, not a given (training/defaults.py says which rule won where). The rules:

- "f1": the threshold that maximises F1 on the out-of-fold predictions;
- "balanced": the one that maximises Youden's J (TPR - FPR) there;
- "target-prior": the share of unlabelled target frames called success equals
  the share of success frames in the training demos (prior matching). It reads no
  target labels; it assumes the target demos are of the same task with about the
  same share of success frames, and fails for, say, target demos that are mostly
  failures;
- "blend": halfway (in logit space) between the "f1" and "target-prior" thresholds:
  the out-of-fold choice, moved towards where the new scene's frames sit, for when
  neither the training look nor the success share of the target demos can be trusted;
- "target-mixture": the valley between the two components of a Gaussian mixture
  fitted to the target frames' logits: where a target frame is as likely to belong
  to the high component as to the low one. It assumes no success share, only that
  the new scene's frames fall into two groups; where they do not (one component
  nearly empty or the two overlapping), it falls back to the "f1" threshold;
- a number in (0, 1);
- "auto": the rule chosen by measurement (training/defaults.py).

Where several thresholds score the same, the one in the middle of the widest
such range (in logit space) is taken, so that a perfectly separated validation
set gives the threshold halfway between the classes, not at their edge.
"""

from __future__ import annotations

import numpy as np

from tasksuccess.decision.calibration import PROBABILITY_CLIP, probability_logit
from tasksuccess.decision.mixture import TwoGroups
from tasksuccess.errors import ConfigError
from tasksuccess.evaluation.metrics import binary_metrics

VALIDATION_RULES = ("f1", "balanced")
RULES = ("auto", *VALIDATION_RULES, "target-prior", "blend", "target-mixture")
NEEDS_TARGET = ("target-prior", "blend", "target-mixture")


def parse_threshold(rule: str | float) -> str | float:
    """A rule name or a number strictly between 0 and 1 (also written as text)."""
    if isinstance(rule, str) and rule in RULES:
        return rule
    try:
        value = float(rule)
    except (TypeError, ValueError):
        value = None
    if isinstance(rule, bool) or value is None or not 0.0 < value < 1.0:
        raise ConfigError(f"invalid training option threshold={rule!r}; use {', '.join(RULES)} or a number in (0, 1)")
    return value


def best_threshold(labels, probabilities, rule: str) -> float:
    """The threshold that maximises F1 ("f1") or Youden's J ("balanced") on labelled predictions."""
    labels = np.asarray(labels, dtype=bool)
    probabilities = np.asarray(probabilities, dtype=np.float64)
    if rule not in VALIDATION_RULES:
        raise ConfigError(f"best_threshold takes one of {VALIDATION_RULES}, got {rule!r}")
    if labels.all() or not labels.any():
        raise ConfigError("choosing a threshold needs validation frames of both classes")
    candidates = np.unique(probabilities)[::-1]  # distinct scores, highest first
    order = np.argsort(-probabilities, kind="mergesort")
    sorted_scores, sorted_labels = probabilities[order], labels[order]
    last = np.searchsorted(-sorted_scores, -candidates, side="right")  # frames predicted success at each candidate
    true_positives = np.cumsum(sorted_labels)[last - 1].astype(np.float64)
    false_positives = last - true_positives
    positives, negatives = labels.sum(), (~labels).sum()
    if rule == "f1":
        score = 2 * true_positives / (positives + last)
    else:
        score = true_positives / positives - false_positives / negatives
    best = np.flatnonzero(score >= score.max() - 1e-12)
    runs = np.split(best, np.flatnonzero(np.diff(best) > 1) + 1)
    run = max(runs, key=len)
    upper = candidates[run[0]]
    lower = candidates[run[-1] + 1] if run[-1] + 1 < len(candidates) else candidates[run[-1]]
    if lower == upper:
        return float(np.clip(upper, PROBABILITY_CLIP, 1.0 - PROBABILITY_CLIP))
    return blend(upper, lower)


def blend(first: float, second: float) -> float:
    """The logit-space midpoint of two thresholds."""
    middle = 0.5 * (probability_logit(np.array([first]))[0] + probability_logit(np.array([second]))[0])
    return float(1.0 / (1.0 + np.exp(-middle)))


def target_prior_threshold(target_probabilities, success_fraction: float) -> float:
    """The threshold that calls `success_fraction` of the target frames success."""
    probabilities = np.asarray(target_probabilities, dtype=np.float64)
    return float(np.clip(np.quantile(probabilities, 1.0 - success_fraction), PROBABILITY_CLIP, 1.0 - PROBABILITY_CLIP))


def mixture_valley_threshold(target_probabilities) -> tuple[float | None, dict]:
    """The valley of a two-group mixture over the target frames' logits (decision/mixture.py), or None where
    they form no two groups; with the fitted mixture."""
    groups = TwoGroups.fit(target_probabilities)
    return (groups.valley() if groups.separated else None), groups.to_dict()


def choose_threshold(rule, validation_labels, validation_probabilities, target_probabilities=None,
                     success_fraction: float | None = None) -> tuple[float, dict]:
    """The threshold of a resolved rule (not "auto"), and a record of how it was chosen for model.json."""
    if rule in VALIDATION_RULES:
        value = best_threshold(validation_labels, validation_probabilities, rule)
        scores = binary_metrics(validation_labels, validation_probabilities, value)
        return value, {"rule": rule, "value": value, "validation_frames": scores["n_frames"],
                       "validation_f1": scores["f1"], "validation_accuracy": scores["accuracy"]}
    if rule in NEEDS_TARGET:
        if target_probabilities is None:
            raise ConfigError(f"threshold={rule} needs target demos; pass target=... (--target DIR) or another rule")
        if rule == "target-mixture":
            value, mixture = mixture_valley_threshold(target_probabilities)
            record = {"rule": rule, "mixture": mixture}
            if value is None:
                value = best_threshold(validation_labels, validation_probabilities, "f1")
                record["fallback"] = "f1: the target frames do not form two groups"
        else:
            value = prior = target_prior_threshold(target_probabilities, success_fraction)
            record = {"rule": rule, "training_success_fraction": success_fraction}
            if rule == "blend":
                f1 = best_threshold(validation_labels, validation_probabilities, "f1")
                value = blend(f1, prior)
                record.update(f1_threshold=f1, target_prior_threshold=prior)
        return value, {**record, "value": value, "target_frames": int(len(target_probabilities)),
                       "target_success_fraction_at_threshold": float((np.asarray(target_probabilities) >= value).mean())}
    value = float(parse_threshold(rule))
    return value, {"rule": "fixed", "value": value}
