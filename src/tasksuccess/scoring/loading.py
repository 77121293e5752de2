"""`load`: a saved classifier's folder or an ensemble's, whichever `directory` holds.

It sits above both kinds (scoring/classifier.py, scoring/ensemble.py), so that
neither has to know of the other to be opened from a path.
"""

from __future__ import annotations

from pathlib import Path

from tasksuccess.scoring.classifier import SuccessClassifier
from tasksuccess.scoring.ensemble import ENSEMBLE_FILE, ModelEnsemble


def load(directory: str | Path, device: str = "cpu", backend: str = "auto", precision: str | None = None,
         threads: int | str | None = "auto") -> SuccessClassifier | ModelEnsemble:
    """Load a classifier saved by `SuccessClassifier.save` (or a `ModelEnsemble`); `backend` names the inference
    backend that runs it (inference/; "auto": OpenVINO where installed for frame models, else PyTorch),
    `precision` overrides the saved inference precision ("auto", "fp32", "bf16"), `threads` is the cores it
    computes on: "auto" (the default) those other processes leave free when it loads, every core on a quiet machine,
    one beside a simulator and a learner that keep the others busy; a number; None for the backend's own default."""
    if (Path(directory) / ENSEMBLE_FILE).is_file():
        return ModelEnsemble.load(directory, device=device, backend=backend, precision=precision, threads=threads)
    return SuccessClassifier.load(directory, device=device, backend=backend, precision=precision, threads=threads)
