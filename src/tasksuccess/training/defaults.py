"""What `threshold="auto"` and `decode="auto"` mean, as measured by benchmarks/reliability.py.

Chosen on 7 simulator tasks in two unseen looks each (and seeds 1-2 on three
tasks), over every cell of both plain models (fcn, t-fcn) or both adaptation
models (dann, t-fcn-adda), with AdaBN from the target frames: see
benchmarks/README.md for the tables these come from.
"""

from __future__ import annotations

# With target frames, a plain network normalised on them (AdaBN) decides best at its own
# 0.5: the out-of-fold predictions of the training look are nearly separated, so a threshold
# chosen on them is arbitrary for a new look. Without target frames the F1 threshold of the
# out-of-fold predictions beats 0.5. Adaptation models are best halfway between that F1
# threshold and the target prior, and read through the temporal filter; the filter hurts
# plain models (it locked onto early false alarms in some cells).
THRESHOLD_WITH_TARGET = {False: 0.5, True: "blend"}  # by "is a domain-adaptation model"
THRESHOLD_WITHOUT_TARGET = "f1"
DECODE = {False: "frame", True: "filter"}


def auto_threshold(has_target: bool, adapts: bool):
    return THRESHOLD_WITH_TARGET[adapts] if has_target else THRESHOLD_WITHOUT_TARGET


def auto_decode(adapts: bool) -> str:
    return DECODE[adapts]
