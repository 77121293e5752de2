"""Metrics against hand-computed values and against scikit-learn."""

import numpy as np
import pytest
from sklearn import metrics as sk

from tasksuccess.core.metrics import (
    average_precision,
    binary_metrics,
    pairs_ranked_right,
    precision_recall_curve,
    roc_auc,
    roc_curve,
    value_order_correlation,
)

# Six frames, with a tie at 0.4 between a success and a non-success frame.
LABELS = np.array([False, False, True, False, True, True])
PROBABILITIES = np.array([0.1, 0.4, 0.4, 0.6, 0.7, 0.9])


def test_hand_computed_example():
    # Threshold 0.5 predicts success for frames 3, 4, 5.
    #   tp = frames 4, 5 -> 2;  fp = frame 3 -> 1;  fn = frame 2 -> 1;  tn = frames 0, 1 -> 2
    #   accuracy 4/6, precision 2/3, recall 2/3, f1 = 2*2 / (2*2 + 1 + 1) = 2/3, tnr 2/3
    # ROC points, threshold by threshold (success frames 3, non-success 3):
    #   >=0.9 (0, 1/3)  >=0.7 (0, 2/3)  >=0.6 (1/3, 2/3)  >=0.4 (2/3, 1)  >=0.1 (1, 1)
    #   trapezoids: 0 + 0 + 1/3*2/3 + 1/3*(2/3+1)/2 + 1/3*1 = 4/18 + 5/18 + 6/18 = 5/6
    #   (pairs check: success 0.4 beats 0.1, ties 0.4, loses to 0.6 -> 1.5; 0.7 and 0.9 win 3 each;
    #    7.5 / 9 = 5/6)
    # Precision / recall at each threshold:
    #   >=0.9 P=1 R=1/3; >=0.7 P=1 R=2/3; >=0.6 P=2/3 R=2/3; >=0.4 P=3/5 R=1; >=0.1 P=1/2 R=1
    #   AP = 1/3*1 + 1/3*1 + 0*2/3 + 1/3*3/5 + 0*1/2 = 2/3 + 1/5 = 13/15
    result = binary_metrics(LABELS, PROBABILITIES, threshold=0.5)
    assert result["confusion"] == {"tn": 2, "fp": 1, "fn": 1, "tp": 2}
    assert result["accuracy"] == pytest.approx(4 / 6)
    assert result["precision"] == pytest.approx(2 / 3)
    assert result["recall"] == pytest.approx(2 / 3)
    assert result["tpr"] == result["recall"]
    assert result["f1"] == pytest.approx(2 / 3)
    assert result["tnr"] == pytest.approx(2 / 3)
    assert result["roc_auc"] == pytest.approx(5 / 6)
    assert result["average_precision"] == pytest.approx(13 / 15)
    assert result["n_frames"] == 6 and result["n_success"] == 3
    assert result["threshold"] == 0.5

    fpr, tpr, thresholds = roc_curve(LABELS, PROBABILITIES)
    np.testing.assert_allclose(fpr, [0, 0, 0, 1 / 3, 2 / 3, 1])
    np.testing.assert_allclose(tpr, [0, 1 / 3, 2 / 3, 2 / 3, 1, 1])
    np.testing.assert_array_equal(thresholds, [np.inf, 0.9, 0.7, 0.6, 0.4, 0.1])

    precision, recall, pr_thresholds = precision_recall_curve(LABELS, PROBABILITIES)
    np.testing.assert_allclose(precision, [1 / 2, 3 / 5, 2 / 3, 1, 1, 1])
    np.testing.assert_allclose(recall, [1, 1, 2 / 3, 2 / 3, 1 / 3, 0])
    np.testing.assert_array_equal(pr_thresholds, [0.1, 0.4, 0.6, 0.7, 0.9])


def test_threshold_is_inclusive():
    result = binary_metrics([True, False], [0.5, 0.49], threshold=0.5)
    assert result["confusion"] == {"tn": 1, "fp": 0, "fn": 0, "tp": 1}


@pytest.mark.parametrize("seed", range(5))
def test_agrees_with_sklearn_on_random_data_with_ties(seed):
    rng = np.random.default_rng(seed)
    size = int(rng.integers(20, 300))
    labels = rng.random(size) < rng.uniform(0.1, 0.9)
    labels[:2] = [True, False]
    # Probabilities on a coarse grid, so many frames tie, correlated with the labels.
    probabilities = np.clip(np.round(rng.normal(0.3 + 0.4 * labels, 0.25) * 10) / 10, 0, 1)
    threshold = float(rng.choice([0.3, 0.5, 0.7]))
    predicted = probabilities >= threshold

    result = binary_metrics(labels, probabilities, threshold)
    tn, fp, fn, tp = sk.confusion_matrix(labels, predicted, labels=[False, True]).ravel()
    assert result["confusion"] == {"tn": tn, "fp": fp, "fn": fn, "tp": tp}
    assert result["accuracy"] == pytest.approx(sk.accuracy_score(labels, predicted))
    assert result["precision"] == pytest.approx(sk.precision_score(labels, predicted, zero_division=0))
    assert result["recall"] == pytest.approx(sk.recall_score(labels, predicted, zero_division=0))
    assert result["f1"] == pytest.approx(sk.f1_score(labels, predicted, zero_division=0))
    assert result["tnr"] == pytest.approx(sk.recall_score(~labels, ~predicted, zero_division=0))
    assert result["roc_auc"] == pytest.approx(sk.roc_auc_score(labels, probabilities))
    assert result["average_precision"] == pytest.approx(sk.average_precision_score(labels, probabilities))

    for ours, theirs in zip(roc_curve(labels, probabilities), sk.roc_curve(labels, probabilities, drop_intermediate=False)):
        np.testing.assert_allclose(ours, theirs)
    for ours, theirs in zip(
        precision_recall_curve(labels, probabilities), sk.precision_recall_curve(labels, probabilities)
    ):
        np.testing.assert_allclose(ours, theirs)


def test_all_tied_probabilities_give_chance_roc_auc():
    labels = np.array([True, False, True, False, False])
    probabilities = np.full(5, 0.3)
    assert roc_auc(labels, probabilities) == pytest.approx(0.5)
    assert average_precision(labels, probabilities) == pytest.approx(0.4)


def test_only_non_success_frames():
    result = binary_metrics([False, False, False], [0.1, 0.7, 0.2])
    assert result["roc_auc"] is None
    assert result["average_precision"] is None
    assert result["confusion"] == {"tn": 2, "fp": 1, "fn": 0, "tp": 0}
    assert result["precision"] == 0.0
    assert result["recall"] == 0.0
    assert result["f1"] == 0.0
    assert result["tnr"] == pytest.approx(2 / 3)
    with pytest.raises(ValueError, match="both"):
        roc_curve([False, False], [0.1, 0.2])
    with pytest.raises(ValueError, match="success frame"):
        precision_recall_curve([False, False], [0.1, 0.2])


def test_only_success_frames():
    result = binary_metrics([True, True], [0.9, 0.2])
    assert result["roc_auc"] is None
    # Every threshold has precision 1, so the area is 1 (as scikit-learn says).
    assert result["average_precision"] == pytest.approx(1.0)
    assert result["tnr"] == 0.0
    assert result["recall"] == 0.5


def test_precision_is_zero_when_nothing_is_predicted_success():
    result = binary_metrics([False, True, True], [0.1, 0.2, 0.3], threshold=0.5)
    assert result["precision"] == 0.0
    assert result["f1"] == 0.0
    assert result["roc_auc"] == pytest.approx(1.0)


def test_rejects_bad_input():
    with pytest.raises(ValueError, match="3 labels but 2"):
        binary_metrics([True, False, True], [0.1, 0.2])
    with pytest.raises(ValueError, match="no frames"):
        binary_metrics([], [])
    with pytest.raises(ValueError, match="NaN"):
        binary_metrics([True, False], [0.1, np.nan])
    with pytest.raises(ValueError, match="0/1"):
        binary_metrics([2, 0], [0.1, 0.2])


def test_accepts_integer_labels_and_returns_plain_python_numbers():
    result = binary_metrics(np.array([1, 0, 1]), np.array([0.9, 0.1, 0.6], dtype=np.float32))
    assert result["accuracy"] == 1.0
    for key, value in result.items():
        if key != "confusion":
            assert type(value) in (int, float), key
    assert all(type(count) is int for count in result["confusion"].values())


def test_voc_is_one_for_a_progress_in_frame_order_and_minus_one_reversed():
    rising = np.array([0.0, 0.1, 0.15, 0.5, 0.9, 1.0])
    assert value_order_correlation(rising) == 1.0 and value_order_correlation(rising**3) == 1.0  # ranks only
    assert value_order_correlation(rising[::-1]) == -1.0
    assert value_order_correlation(np.full(5, 0.3)) == 0.0  # a constant progress orders nothing
    assert value_order_correlation([0.4]) is None


def test_voc_is_spearmans_correlation_with_the_frame_index_ties_included():
    from scipy.stats import spearmanr

    rng = np.random.default_rng(0)
    for _ in range(20):
        progress = rng.integers(0, 4, 15) / 3.0  # many ties, as a clipped progress has
        assert value_order_correlation(progress) == pytest.approx(spearmanr(progress, np.arange(15)).statistic)


def test_pairs_ranked_right_count_a_tie_half_and_need_both_kinds():
    # successful 0.9 beats 0.2 and 0.6; successful 0.6 beats 0.2 and ties 0.6: (3 + 0.5) / 4
    assert pairs_ranked_right([0.9, 0.6], [0.2, 0.6]) == 0.875
    assert pairs_ranked_right([0.1], [0.5, 0.7]) == 0.0 and pairs_ranked_right([1.0], [0.0]) == 1.0
    assert pairs_ranked_right([], [0.5]) is None and pairs_ranked_right([0.5], []) is None
