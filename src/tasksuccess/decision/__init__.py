"""How a network's logits become a decision: calibration, the temporal filter, decoders and threshold rules.

Fitted by training, applied by `SuccessClassifier` at inference. Decoders and
threshold rules are registries (decision/decoders.py, decision/threshold_rules.py):
a new one is one registered class or function there.
"""

from tasksuccess.decision.calibration import Calibration, fit_calibration
from tasksuccess.decision.decoders import decoder_names, register_decoder, registered_decoder
from tasksuccess.decision.temporal_filter import TemporalFilter
from tasksuccess.decision.threshold_rules import (HeldOut, choose_threshold, parse_threshold, register_threshold_rule,
                                                  threshold_rule_names)

__all__ = ["Calibration", "HeldOut", "TemporalFilter", "choose_threshold", "decoder_names", "fit_calibration",
           "parse_threshold", "register_decoder", "register_threshold_rule", "registered_decoder", "threshold_rule_names"]
