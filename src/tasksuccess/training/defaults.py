"""What `threshold_rule="auto"`, `decoder="auto"` and the target calibration mean, as measured by benchmarks/reliability.py.

Issue 8 chose the thresholds on 7 simulator tasks in two unseen looks each (and
seeds 1-2 on three tasks) at 64 px and up to 15 epochs; issue 22 measured again at
the settings users run (`make demo`: 96 px, up to 40 epochs) on a split that
chooses and a held-out split of other tasks that never chose anything: see
benchmarks/README.md for the tables these come from.
"""

from __future__ import annotations

# With target frames every model's threshold is halfway (in logit space) between the F1
# threshold of the out-of-fold predictions and the target prior ("blend"): the out-of-fold
# predictions of the training look are nearly separated, so a threshold chosen on them alone
# is arbitrary for a new look, and the target prior alone trusts a success share the target
# demos may not have. At make demo's settings it took t-fcn (Lite0 trunk) from 0.970 to 0.980
# mean accuracy where the defaults are chosen (best of every policy there) and from 0.969 to
# 0.975 on the held-out tasks, worst cell 0.925 -> 0.943; adaptation models already used it.
# Without target frames the F1 threshold of the out-of-fold predictions beats 0.5.
THRESHOLD_WITH_TARGET = "blend"
THRESHOLD_WITHOUT_TARGET = "f1"
# With target frames every model reads through the temporal filter, its calibration shifted so
# that the target frames' mean P(success) is the training success share (target_calibration
# "on"): at make demo's settings this took t-fcn from 0.922 to 0.968 mean accuracy where the
# defaults are chosen and from 0.959 to 0.971 on the held-out tasks; the networks rank the new
# look's frames well (ROC-AUC 0.99) and the errors were isolated frames near the success onset.
DECODE_WITH_TARGET = "filter"
DECODE_WITHOUT_TARGET = "frame"
# decoder="evidence" (issue 38): per model, the decoder right on more out-of-fold frames at its own threshold
# (training/adapt.py). Not what "auto" means: with blend it scored 0.966 (filter 0.980) where the defaults are
# chosen and 0.973 (filter 0.975) on the held-out tasks, at make demo's settings.
DECODER_BY_EVIDENCE = "evidence"


def auto_threshold(has_target: bool) -> str:
    return THRESHOLD_WITH_TARGET if has_target else THRESHOLD_WITHOUT_TARGET


def auto_decoder(has_target: bool) -> str:
    return DECODE_WITH_TARGET if has_target else DECODE_WITHOUT_TARGET
