"""How a network's logits become a decision: calibration and the temporal filter.

Fitted by training, applied by `SuccessClassifier` at inference.
"""

from tasksuccess.decision.calibration import Calibration, fit_calibration
from tasksuccess.decision.temporal_filter import TemporalFilter

__all__ = ["Calibration", "TemporalFilter", "fit_calibration"]
