"""Whether bf16 inference keeps the decisions fp32 makes: measured once at the end of training.

`precision="auto"` runs a classifier in bf16 only where this check passed. It
reads a few training demos' frames and no labels: it compares two precisions'
outputs with each other, so it needs no ground truth.
"""

from __future__ import annotations

import numpy as np

from tasksuccess.core.hardware import cpu_has_fast_bf16
from tasksuccess.core.training_record import Bf16Check

DEMOS_CHECKED = 4


def bf16_check(classifier, demos) -> Bf16Check:
    if classifier.device != "cpu" or not cpu_has_fast_bf16():
        return Bf16Check(checked=False, reason="this CPU has no fast bf16 (AMX or AVX-512-BF16); inference runs in fp32")
    step = max(1, len(demos) // DEMOS_CHECKED)
    sample = list(demos)[::step][:DEMOS_CHECKED]
    saved = classifier.precision
    try:
        classifier.precision = "fp32"
        full = np.concatenate([classifier.predict_proba(demo) for demo in sample])
        classifier.precision = "bf16"
        half = np.concatenate([classifier.predict_proba(demo) for demo in sample])
    finally:
        classifier.precision = saved
    threshold = classifier.threshold
    return Bf16Check(checked=True, frames=int(len(full)),
                     decision_agreement=float(np.mean((full >= threshold) == (half >= threshold))),
                     max_probability_difference=float(np.abs(full - half).max()))
