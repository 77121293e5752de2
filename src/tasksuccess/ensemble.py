"""The public import path of `ModelEnsemble` and its stream (the code is in scoring/ensemble.py).

`from tasksuccess.ensemble import ModelEnsemble` keeps working for users and scripts; modules of the package
import from `tasksuccess.scoring` instead, below this module (tests/test_layout.py).
"""

from tasksuccess.scoring.ensemble import ENSEMBLE_FILE, ENSEMBLE_FORMAT, EnsembleStream, ModelEnsemble

__all__ = ["ENSEMBLE_FILE", "ENSEMBLE_FORMAT", "EnsembleStream", "ModelEnsemble"]
