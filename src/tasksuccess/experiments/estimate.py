"""How long a plan's cells will take here, said before they start.

Seconds per training demo and epoch, at 64x64 on one thread, from the quick
preset's cells on this project's 2-core development machine (AVX-512/AMX; 2
workers of 1 thread; 5 simulator demos of about 36 frames at 20 fps per cell,
the library's defaults: 3 folds, up to 20 epochs with early stopping, 5 test
demos). A cell is assumed to scale with demos x epochs x pixels / threads. Once
cells finish, the progress bar's time left comes from their measured pace instead.
"""

from __future__ import annotations

from collections.abc import Sequence

from tasksuccess.experiments.plan import Cell, Plan

REFERENCE_SIZE = 64
SECONDS_PER_DEMO_EPOCH = {  # runs/quick/report/cells.json: mean cell_seconds / (5 demos x 20 epochs)
    "fcn": 0.70,
    "t-fcn": 0.81,
    "attention-rnn": 1.25,
    "transformer": 0.75,
    "dann": 1.04,
    "adda": 1.11,
    "t-fcn-adda": 1.23,
}
UNKNOWN_MODEL = 1.25  # a model registered later, not measured: the slowest measured
# nasnet: frozen features at 331x331, once per frame (the head's epochs are cheap). timm's nasnetalarge
# takes 1.0 s per image on one thread here in bf16 (2.0 s in fp32); a demo has about 36 frames, and the
# training demos pass once more for the bf16 check.
NASNET_SECONDS_PER_DEMO = 40.0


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
