"""How long a plan's cells will take here, said before they start.

Seconds per training demo and epoch, at 64x64 on one thread of this project's
2-core development machine (AVX-512/AMX), measured on 5 simulator demos of
drawer-close at 20 fps (about 36 frames each), training with the library's
defaults (3 folds, 20 epochs) and testing on 5 unseen-look demos. A cell is
assumed to scale with demos x epochs x pixels / threads; early stopping makes
the estimate an upper bound. Once cells finish, the progress bar's time left
comes from their measured pace instead.
"""

from __future__ import annotations

from collections.abc import Sequence

from tasksuccess.experiments.plan import Cell, Plan

REFERENCE_SIZE = 64
SECONDS_PER_DEMO_EPOCH = {  # measured with benchmarks/experiment_cost.py
    "fcn": 0.69,
    "t-fcn": 0.75,
    "attention-rnn": 1.52,
    "transformer": 1.52,
    "dann": 0.80,
    "adda": 1.20,
    "t-fcn-adda": 1.50,
}
UNKNOWN_MODEL = 1.5  # a model registered later, not measured
NASNET_SECONDS_PER_DEMO = 20.0  # frozen features at 331x331, once per frame; the head's epochs are cheap


def cell_seconds(plan: Plan, cell: Cell) -> float:
    options = plan.cell_options(cell.model)
    if "image_size" not in options:  # a pretrained backbone at its own input size
        return NASNET_SECONDS_PER_DEMO * (cell.demos + plan.data.test_demos + plan.data.target_demos)
    pixels = (options["image_size"] / REFERENCE_SIZE) ** 2
    per_demo_epoch = SECONDS_PER_DEMO_EPOCH.get(cell.model, UNKNOWN_MODEL)
    return per_demo_epoch * cell.demos * options["epochs"] * pixels / plan.threads


def estimate_seconds(plan: Plan, cells: Sequence[Cell]) -> float:
    """One process's seconds for `cells`; divide by the workers that share them."""
    return float(sum(cell_seconds(plan, cell) for cell in cells))


def format_duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 90 * 60:
        return f"{seconds / 60:.0f} min"
    if seconds < 48 * 3600:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"
