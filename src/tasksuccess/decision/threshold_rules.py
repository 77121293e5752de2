"""Threshold rules: how a trained classifier chooses the decision threshold it ships with, registered by name.

A network trained on five demos is not calibrated, so 0.5 is a choice to be
measured, not a given (training/defaults.py says which rule `threshold_rule="auto"`
means, and why). A rule reads the out-of-fold predictions of the training demos
(`HeldOut`: labels, decoded P(success), the training success share) and, if it
`needs_target`, the decoded P(success) of the unlabelled target frames; it
returns the threshold and a record of how it chose it (kept in model.json). A
number in (0, 1) is a fixed threshold.

Adding one: a function `(held_out, target) -> (value, record)` in this file (or
a module imported by decision/__init__.py), decorated with
`@register_threshold_rule("name", needs_target=...)`; tests/decision/test_threshold_rules.py
checks every registered rule's value and record.

Where several thresholds score the same, the one in the middle of the widest
such range (in logit space) is taken, so that a perfectly separated validation
set gives the threshold halfway between the classes, not at their edge.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from tasksuccess.decision.calibration import PROBABILITY_CLIP, probability_logit
from tasksuccess.decision.mixture import TwoGroups
from tasksuccess.core.errors import ConfigError
from tasksuccess.core.registry import Registry

AUTO = "auto"  # the rule training/defaults.py names


@dataclass(frozen=True)
class HeldOut:
    """What a rule may read of the training demos: out-of-fold labels and decoded P(success), the success share."""

    labels: np.ndarray
    probabilities: np.ndarray
    success_fraction: float


@dataclass(frozen=True)
class ThresholdRule:
    name: str
    choose: Callable[[HeldOut, np.ndarray | None], tuple[float, dict]]
    needs_target: bool
    description: str


RULES = Registry[ThresholdRule]("threshold rule", reserved=(AUTO,))


def register_threshold_rule(name: str, *, needs_target: bool):
    """Decorator for a rule `(held_out, target) -> (value, record)`; the first line of its docstring describes it."""

    def register(choose):
        description = ((choose.__doc__ or "").strip().splitlines() or [""])[0]
        RULES.register(name, ThresholdRule(name, choose, needs_target, description))
        return choose

    return register


def threshold_rule_names() -> tuple[str, ...]:
    return tuple(RULES.names())


def rules_needing_target() -> tuple[str, ...]:
    return tuple(name for name, rule in RULES.items() if rule.needs_target)


def parse_threshold(rule: str | float) -> str | float:
    """"auto", a registered rule name, or a number strictly between 0 and 1 (also written as text)."""
    if isinstance(rule, str) and (rule in RULES or rule == AUTO):
        return rule
    try:
        value = float(rule)
    except (TypeError, ValueError):
        value = None
    if isinstance(rule, bool) or value is None or not 0.0 < value < 1.0:
        raise ConfigError(f"invalid training option threshold_rule={rule!r}; use {RULES.known()} or a "
                          "number in (0, 1)")
    return value


def choose_threshold(rule: str | float, held_out: HeldOut | None, target: np.ndarray | None = None) -> tuple[float, dict]:
    """The threshold of a resolved rule (a registered name or a number, not "auto") and its record for model.json."""
    if rule not in RULES:
        value = float(parse_threshold(rule))
        return value, {"rule": "fixed", "value": value}
    found = RULES.get(rule)
    if found.needs_target and target is None:
        raise ConfigError(f"threshold_rule={rule} needs target demos; pass target=... (--target DIR) or another rule")
    value, record = found.choose(held_out, target)
    record = {"rule": rule, **record, "value": value}
    if target is not None and found.needs_target:
        record.update(target_frames=int(len(target)),
                      target_success_fraction_at_threshold=float((np.asarray(target) >= value).mean()))
    return value, record


# ---- the out-of-fold rules ------------------------------------------------------------------------------


def best_threshold(labels, probabilities, rule: str) -> float:
    """The threshold that maximises F1 ("f1") or Youden's J ("balanced") on labelled predictions."""
    labels = np.asarray(labels, dtype=bool)
    probabilities = np.asarray(probabilities, dtype=np.float64)
    if rule not in ("f1", "balanced"):
        raise ConfigError(f"best_threshold takes f1 or balanced, got {rule!r}")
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


def validation_scores(held_out: HeldOut, value: float) -> dict:
    predicted = held_out.probabilities >= value
    labels = np.asarray(held_out.labels, dtype=bool)
    true_positives = int((predicted & labels).sum())
    return {"validation_frames": int(labels.size), "validation_accuracy": float((predicted == labels).mean()),
            "validation_f1": 2 * true_positives / max(int(predicted.sum()) + int(labels.sum()), 1)}


@register_threshold_rule("f1", needs_target=False)
def f1_rule(held_out: HeldOut, target=None) -> tuple[float, dict]:
    """The threshold that maximises F1 on the out-of-fold predictions."""
    value = best_threshold(held_out.labels, held_out.probabilities, "f1")
    return value, validation_scores(held_out, value)


@register_threshold_rule("balanced", needs_target=False)
def balanced_rule(held_out: HeldOut, target=None) -> tuple[float, dict]:
    """The threshold that maximises Youden's J (TPR - FPR) on the out-of-fold predictions."""
    value = best_threshold(held_out.labels, held_out.probabilities, "balanced")
    return value, validation_scores(held_out, value)


# ---- the rules that read the unlabelled target frames ---------------------------------------------------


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


@register_threshold_rule("target-prior", needs_target=True)
def target_prior_rule(held_out: HeldOut, target) -> tuple[float, dict]:
    """The share of target frames called success equals the training demos' success share (prior matching).

    It reads no target labels; it assumes the target demos are of the same task with
    about the same share of success frames, and fails for, say, target demos that
    are mostly failures."""
    return (target_prior_threshold(target, held_out.success_fraction),
            {"training_success_fraction": held_out.success_fraction})


@register_threshold_rule("blend", needs_target=True)
def blend_rule(held_out: HeldOut, target) -> tuple[float, dict]:
    """Halfway (in logit space) between the f1 and target-prior thresholds.

    The out-of-fold choice, moved towards where the new scene's frames sit, for when
    neither the training look nor the success share of the target demos can be trusted."""
    f1 = best_threshold(held_out.labels, held_out.probabilities, "f1")
    prior = target_prior_threshold(target, held_out.success_fraction)
    return blend(f1, prior), {"training_success_fraction": held_out.success_fraction, "f1_threshold": f1,
                              "target_prior_threshold": prior}


@register_threshold_rule("target-mixture", needs_target=True)
def target_mixture_rule(held_out: HeldOut, target) -> tuple[float, dict]:
    """The valley of a two-component Gaussian mixture fitted to the target frames' logits.

    Where a target frame is as likely to belong to the high component as to the low
    one. It assumes no success share, only that the new scene's frames fall into two
    groups; where they do not (one component nearly empty or the two overlapping),
    it falls back to the f1 threshold."""
    value, mixture = mixture_valley_threshold(target)
    if value is not None:
        return value, {"mixture": mixture}
    return (best_threshold(held_out.labels, held_out.probabilities, "f1"),
            {"mixture": mixture, "fallback": "f1: the target frames do not form two groups"})


# ---- a target-reading move bounded by the evidence of the target frames ---------------------------------

MAX_MOVE_LOGITS = 2.0  # the farthest the target frames may move the f1 threshold, in logit space
NO_SEPARATION, FULL_SEPARATION = 1.5, 3.0  # mixture means this many pooled standard deviations apart: no, full weight
FULL_EVIDENCE_FRAMES = 100  # target frames for full weight; fewer weigh proportionally less


def target_evidence(target_probabilities) -> dict:
    """How far the target frames back a move of the threshold, from 0 (not at all) to 1, and its two parts.

    Separation: how far apart the two groups of a two-group mixture over the target frames' logits
    (decision/mixture.py) are, in pooled standard deviations: one blob or noise fits two overlapping
    groups (under NO_SEPARATION), the new look's non-success and success frames two distinct ones.
    Count: the number of target frames, full at FULL_EVIDENCE_FRAMES."""
    probabilities = np.asarray(target_probabilities, dtype=np.float64)
    separation = TwoGroups.fit(probabilities).separation
    separation_weight = float(np.clip((separation - NO_SEPARATION) / (FULL_SEPARATION - NO_SEPARATION), 0.0, 1.0))
    count_weight = min(1.0, len(probabilities) / FULL_EVIDENCE_FRAMES)
    return {"separation": separation, "separation_weight": separation_weight, "count_weight": count_weight,
            "evidence": separation_weight * count_weight}


@register_threshold_rule("bounded-blend", needs_target=True)
def bounded_blend_rule(held_out: HeldOut, target) -> tuple[float, dict]:
    """blend's move from the f1 threshold, only as far as the target frames give evidence for it.

    The move (in logit space) towards the target prior is scaled by how well the target frames separate
    into two groups and by their number (target_evidence), and capped at MAX_MOVE_LOGITS, so that target
    frames that form one blob or noise leave the out-of-fold threshold where it was."""
    f1 = best_threshold(held_out.labels, held_out.probabilities, "f1")
    prior = target_prior_threshold(target, held_out.success_fraction)
    full_move = float(probability_logit(np.array([blend(f1, prior)]))[0] - probability_logit(np.array([f1]))[0])
    evidence = target_evidence(target)
    move = float(np.clip(full_move * evidence["evidence"], -MAX_MOVE_LOGITS, MAX_MOVE_LOGITS))
    value = float(np.clip(1.0 / (1.0 + np.exp(-(probability_logit(np.array([f1]))[0] + move))),
                          PROBABILITY_CLIP, 1.0 - PROBABILITY_CLIP))
    why = (f"moved {move:+.2f} logits of blend's {full_move:+.2f}: the {len(target)} target frames "
           f"form two groups {evidence['separation']:.1f} standard deviations apart (evidence {evidence['evidence']:.2f}, "
           f"move capped at {MAX_MOVE_LOGITS:g})")
    return value, {"training_success_fraction": held_out.success_fraction, "f1_threshold": f1,
                   "target_prior_threshold": prior, "blend_move_logits": full_move, "move_logits": move,
                   "max_move_logits": MAX_MOVE_LOGITS, **evidence, "why": why}
