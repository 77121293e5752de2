"""decoder="evidence": the decoder right on more out-of-fold frames at its own threshold, a tie keeping the default."""

import numpy as np

from tasksuccess.decision import HeldOut
from tasksuccess.training.adapt import decoder_by_evidence
from tasksuccess.training.defaults import auto_decoder

LABELS = np.array([0, 0, 1, 1], dtype=bool)


def test_the_decoder_right_on_more_out_of_fold_frames_is_chosen_and_a_tie_keeps_the_default():
    right = HeldOut(LABELS, np.array([0.1, 0.2, 0.8, 0.9]), 0.5)
    one_wrong = HeldOut(LABELS, np.array([0.1, 0.7, 0.8, 0.9]), 0.5)
    thresholds = {"frame": 0.5, "filter": 0.5}
    name, record = decoder_by_evidence({"frame": right, "filter": one_wrong}, thresholds, auto_decoder(True))
    assert name == "frame" and record["out_of_fold_accuracy"] == {"frame": 1.0, "filter": 0.75} and "frame" in record["why"]
    for has_target in (False, True):
        name, record = decoder_by_evidence({"frame": right, "filter": right}, thresholds, auto_decoder(has_target))
        assert name == auto_decoder(has_target) and "tie" in record["why"]
