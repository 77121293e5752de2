"""The public import path of `SuccessClassifier`, its stream and `load` (the code is in scoring/).

`from tasksuccess.classifier import SuccessClassifier, load` keeps working for users and scripts; modules of the
package import from `tasksuccess.scoring` instead, below this module (tests/test_layout.py).
"""

from tasksuccess.core.hardware import BF16_AGREEMENT
from tasksuccess.scoring.classifier import PRECISIONS, SuccessClassifier, SuccessStream, warn_if_another_camera
from tasksuccess.scoring.loading import load

__all__ = ["BF16_AGREEMENT", "PRECISIONS", "SuccessClassifier", "SuccessStream", "load", "warn_if_another_camera"]
