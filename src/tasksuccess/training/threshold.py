"""The decision threshold a trained classifier ships with.

Domain adaptation aligns what the trunk sees, but the class head's probabilities
on the target domain are often shifted as a whole: ranked well (high ROC-AUC) yet
all above or all below 0.5. With unlabelled target frames at hand, "target-prior"
puts the threshold where the share of target frames called success equals the
share of success frames in the training demos (prior matching). It reads no
target labels; it assumes the target demos are of the same task with about the
same share of success frames, which holds for demos recorded the same way and
fails for, say, target demos that are mostly failures.
"""

from __future__ import annotations

import numpy as np

from tasksuccess.demos.demo import Demo
from tasksuccess.errors import ConfigError

RULES = ("auto", "target-prior")
FIXED = 0.5


def parse_threshold(rule: str | float) -> str | float:
    """"auto", "target-prior" or a number strictly between 0 and 1 (also written as text)."""
    if isinstance(rule, str) and rule in RULES:
        return rule
    try:
        value = float(rule)
    except (TypeError, ValueError):
        value = None
    if isinstance(rule, bool) or value is None or not 0.0 < value < 1.0:
        raise ConfigError(f"invalid training option threshold={rule!r}; use auto, target-prior or a number in (0, 1)")
    return value


def choose_threshold(rule: str | float, classifier, train: list[Demo], target: list[Demo] | None) -> tuple[float, dict]:
    """The threshold for `rule` and a record of how it was chosen, for model.json.

    "auto" is "target-prior" when there are target demos, else 0.5.
    """
    rule = parse_threshold(rule)
    if rule == "auto":
        rule = "target-prior" if target else FIXED
    if rule != "target-prior":
        return float(rule), {"rule": "fixed", "value": float(rule)}
    success_fraction = float(np.concatenate([demo.success for demo in train]).mean())
    probabilities = np.concatenate([classifier.predict_proba(demo.frames) for demo in target])
    value = float(np.quantile(probabilities, 1.0 - success_fraction))
    return value, {
        "rule": "target-prior",
        "value": value,
        "training_success_fraction": success_fraction,
        "target_frames": int(len(probabilities)),
        "target_success_fraction_at_threshold": float((probabilities >= value).mean()),
    }
