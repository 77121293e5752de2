"""evaluate() with a stand-in classifier that returns fixed probabilities."""

import json

import numpy as np
import pytest

from tasksuccess.demos.demo import Demo
from tasksuccess.core.errors import DataError
from tasksuccess.evaluation import EvaluationReport, binary_metrics, evaluate

PROBABILITIES = {
    # first predicted success at frame 2, labelled success from frame 3: delay -1
    "early": ([0, 0, 0, 1, 1, 1], [0.1, 0.2, 0.6, 0.7, 0.8, 0.9]),
    # never predicted success: no delay
    "missed": ([0, 0, 0, 0, 1], [0.1, 0.1, 0.2, 0.3, 0.4]),
    # first predicted success at frame 3, labelled success from frame 2: delay +1
    "late": ([0, 0, 1, 1], [0.2, 0.3, 0.4, 0.9]),
}


class FixedClassifier:
    """Returns the probabilities stored for each demo, found by its frame count."""

    model_name = "fixed"
    threshold = 0.5

    def __init__(self, training=None):
        self.training = training if training is not None else {"seconds": 12.0, "image_passes": 600}
        self.calls = []

    def predict_proba(self, frames, batch_size):
        self.calls.append((frames.shape, frames.dtype, batch_size))
        for _, probabilities in PROBABILITIES.values():
            if len(probabilities) == len(frames):
                return np.array(probabilities, dtype=np.float32)
        raise AssertionError("unexpected demo")


def make_demos():
    return [
        Demo(
            frames=np.zeros((len(labels), 4, 4, 3), dtype=np.uint8),
            success=np.array(labels, dtype=bool),
            fps=10.0,
            task="close-drawer",
            condition="unseen",
            name=name,
        )
        for name, (labels, _) in PROBABILITIES.items()
    ]


def test_pooled_metrics_are_those_of_all_frames_together():
    classifier = FixedClassifier()
    report = evaluate(classifier, make_demos(), batch_size=8, progress=False)
    labels = np.concatenate([labels for labels, _ in PROBABILITIES.values()]).astype(bool)
    probabilities = np.concatenate([p for _, p in PROBABILITIES.values()])
    expected = binary_metrics(labels, probabilities, 0.5)
    for key, value in expected.items():
        assert report.pooled[key] == (pytest.approx(value) if isinstance(value, float) else value), key
    assert report.pooled["n_frames"] == 15
    assert report.model_name == "fixed" and report.threshold == 0.5
    assert report.demo_names == ["early", "missed", "late"]
    # One call per demo, with the whole demo and the batch size asked for.
    assert [shape[0] for shape, _, _ in classifier.calls] == [6, 5, 4]
    assert all(dtype == np.uint8 and batch == 8 for _, dtype, batch in classifier.calls)
    assert [len(p) for p in report.probabilities] == [6, 5, 4]
    assert [labels.dtype for labels in report.labels] == [bool, bool, bool]


def test_per_demo_metrics_and_detection_delay():
    report = evaluate(FixedClassifier(), make_demos(), progress=False)
    early, missed, late = report.per_demo
    assert early["name"] == "early" and early["frames"] == 6
    assert early["success_index"] == 3
    assert early["predicted_success_index"] == 2
    assert early["detection_delay"] == -1
    assert early["detection_delay_seconds"] == pytest.approx(-0.1)
    assert early["confusion"] == {"tn": 2, "fp": 1, "fn": 0, "tp": 3}
    assert early["accuracy"] == pytest.approx(5 / 6)
    assert early["roc_auc"] == pytest.approx(1.0)

    assert missed["success_index"] == 4
    assert missed["predicted_success_index"] is None
    assert missed["detection_delay"] is None and missed["detection_delay_seconds"] is None
    assert missed["recall"] == 0.0 and missed["precision"] == 0.0

    assert late["success_index"] == 2 and late["predicted_success_index"] == 3
    assert late["detection_delay"] == 1
    assert late["task"] == "close-drawer" and late["condition"] == "unseen"


def test_timing():
    report = evaluate(FixedClassifier(), make_demos(), batch_size=16, progress=False)
    assert report.timing["batch_size"] == 16
    assert report.timing["test_frames"] == 15
    assert report.timing["test_seconds_per_image"] == pytest.approx(report.timing["test_seconds"] / 15)
    assert report.timing["train_seconds_per_image"] == pytest.approx(12.0 / 600)

    assert evaluate(FixedClassifier({}), make_demos(), progress=False).timing["train_seconds_per_image"] is None
    recorded = evaluate(FixedClassifier({"time_per_image": 0.5}), make_demos(), progress=False)
    assert recorded.timing["train_seconds_per_image"] == 0.5


def test_table_names_the_model_and_tells_the_two_areas_apart():
    table = evaluate(FixedClassifier(), make_demos(), progress=False).table()
    for text in ["fixed", "ACC", "Precision", "Recall", "F1", "ROC-AUC", "AP (PR-AUC)", "TPR", "TNR"]:
        assert text in table, text
    for text in ["all frames (pooled)", "early", "missed", "late", "Confusion matrix", "batch size 64"]:
        assert text in table, text
    assert "paper's \"AUC\" column is AP (PR-AUC)" in table
    assert "Training time: 20 ms per image" in table


def test_saves_json_table_and_plots(tmp_path):
    report_dir = tmp_path / "report"
    report = evaluate(FixedClassifier(), make_demos(), report_dir=report_dir, progress=False)
    metrics = json.loads((report_dir / "metrics.json").read_text())
    assert metrics["model_name"] == "fixed"
    assert metrics["pooled"]["average_precision"] == pytest.approx(report.pooled["average_precision"])
    assert [demo["name"] for demo in metrics["per_demo"]] == ["early", "missed", "late"]
    assert metrics["per_demo"][1]["detection_delay"] is None
    for name in ["probabilities.png", "roc_pr.png"]:
        data = (report_dir / name).read_bytes()
        assert data.startswith(b"\x89PNG") and len(data) > 1000, name
    assert (report_dir / "table.txt").read_text().strip() == report.table()

    loaded = EvaluationReport.load(report_dir)
    assert loaded.to_dict() == json.loads(json.dumps(report.to_dict()))
    for ours, theirs in zip(loaded.probabilities, report.probabilities):
        np.testing.assert_allclose(ours, theirs, rtol=1e-5)
    for ours, theirs in zip(loaded.labels, report.labels):
        np.testing.assert_array_equal(ours, theirs)


def test_plots_cope_with_a_single_class(tmp_path):
    demo = Demo(np.zeros((3, 4, 4, 3), dtype=np.uint8), np.zeros(3, dtype=bool), name="never")

    class Constant(FixedClassifier):
        def predict_proba(self, frames, batch_size):
            return np.full(len(frames), 0.2)

    report = evaluate(Constant(), [demo], report_dir=tmp_path, progress=False)
    assert report.pooled["roc_auc"] is None and report.pooled["average_precision"] is None
    assert (tmp_path / "roc_pr.png").stat().st_size > 1000
    assert "n/a" in report.table()


def test_unlabelled_demo_is_named():
    demos = make_demos() + [make_demos()[0].without_labels()]
    demos[-1].name = "target-demo-7"
    with pytest.raises(DataError, match="target-demo-7"):
        evaluate(FixedClassifier(), demos, progress=False)


def test_no_demos():
    with pytest.raises(DataError, match="at least one"):
        evaluate(FixedClassifier(), [], progress=False)


def test_wrong_number_of_probabilities_names_the_demo():
    class Short(FixedClassifier):
        def predict_proba(self, frames, batch_size):
            return np.zeros(len(frames) - 1)

    with pytest.raises(ValueError, match="5 frames of demo missed"):
        evaluate(Short(), make_demos()[1:], progress=False)


def test_unnamed_and_repeated_demos_get_distinct_names():
    demos = make_demos()
    demos[0].name = ""
    demos[2].name = "missed"
    report = evaluate(FixedClassifier(), demos, progress=False)
    assert report.demo_names == ["demo 1", "missed", "missed (2)"]


def test_progress_bar(capsys):
    evaluate(FixedClassifier(), make_demos(), progress=True)
    assert "Evaluating fixed" in capsys.readouterr().err
    evaluate(FixedClassifier(), make_demos(), progress=False)
    assert "Evaluating" not in capsys.readouterr().err


class FilteringClassifier(FixedClassifier):
    """Members and a temporal filter, as a SuccessClassifier has: evaluate scores both decodes."""

    from tasksuccess.decision import TemporalFilter

    decoder_states = {"filter": TemporalFilter(0.2, 0.01, 0.01, 0.4)}
    decoder = "filter"

    def member_probabilities(self, demo, batch_size):
        return self.predict_proba(demo.frames, batch_size)[None]

    def threshold_for(self, decoder):
        return 0.5


def test_each_decoder_reports_the_calibration_of_the_probabilities_it_returns():
    from tasksuccess.core.metrics import expected_calibration_error

    classifier = FilteringClassifier()
    report = evaluate(classifier, make_demos())
    truth = np.concatenate([labels for labels, _ in PROBABILITIES.values()]).astype(bool)
    returned = [np.float32(probabilities).astype(np.float64) for _, probabilities in PROBABILITIES.values()]
    frames = np.concatenate(returned)
    filtered = np.concatenate([classifier.decoder_states["filter"].filter(probabilities) for probabilities in returned])
    assert report.decoders["frame"]["ece"] == pytest.approx(expected_calibration_error(truth, frames))
    assert report.decoders["filter"]["ece"] == pytest.approx(expected_calibration_error(truth, filtered))
    assert report.decoders["filter"]["ece"] != report.decoders["frame"]["ece"]


class TwoMemberClassifier(FilteringClassifier):
    """Two members: the stored probabilities, and the same shifted by 0.15 (they straddle 0.5 on some frames)."""

    decoder = "frame"
    networks = [None, None]

    def member_probabilities(self, demo, batch_size):
        probabilities = self.predict_proba(demo.frames, batch_size).astype(np.float64)
        return np.stack([probabilities, np.clip(probabilities + 0.15, 0, 1)])


def test_the_report_says_how_right_the_decisions_are_on_the_frames_the_members_decide_differently_on():
    report = evaluate(TwoMemberClassifier(), make_demos())
    truth = np.concatenate([labels for labels, _ in PROBABILITIES.values()]).astype(bool)
    low = np.concatenate([probabilities for _, probabilities in PROBABILITIES.values()])
    high = low + 0.15
    uncertain = (low < 0.5) & (high >= 0.5)  # the two frames at 0.4
    right = ((low + high) / 2 >= 0.5) == truth
    assert report.uncertainty["uncertain_share"] == pytest.approx(uncertain.mean())
    assert report.uncertainty["accuracy_uncertain"] == pytest.approx(right[uncertain].mean())
    assert report.uncertainty["accuracy_certain"] == pytest.approx(right[~uncertain].mean())
    assert "decide differently ('uncertain')" in report.table()


# name: (labels, P(success), progress); the last two episodes end unsuccessful: one fails (with a false call at its
# last frame), one undoes the task.
PROGRESS_EPISODES = {
    "rises": ([0, 0, 1, 1], [0.1, 0.2, 0.7, 0.8], [0.1, 0.3, 0.6, 0.9]),  # VOC 1, return 0.1 + 0.3 + 1 + 1
    "dips": ([0, 0, 0, 1, 1], [0.1, 0.1, 0.2, 0.4, 0.6], [0.2, 0.1, 0.4, 0.5, 0.8]),  # VOC 1 - 6 * 2 / 120 = 0.9
    "fails": ([0, 0, 0, 0, 0, 0], [0.1, 0.1, 0.1, 0.1, 0.1, 0.6], [0.1, 0.2, 0.3, 0.3, 0.2, 0.1]),  # return 2.1
    "undoes": ([0, 1, 0], [0.2, 0.9, 0.3], [0.3, 0.95, 0.85]),  # final progress 0.85, return 2.15
}


class TimedClassifier:
    """One member with a timing path: the probabilities and progress stored for each demo, found by its length."""

    model_name = "timed"
    threshold = 0.5
    decoder = "frame"
    thresholds = {"frame": 0.5}
    decoder_states = {}
    has_progress = True

    def member_scores(self, demo, batch_size):
        from tasksuccess.decision.member_scores import MemberScores

        _, probabilities, progress = next(episode for episode in PROGRESS_EPISODES.values()
                                          if len(episode[0]) == len(demo))
        return MemberScores(np.array([probabilities], dtype=np.float64), np.array([progress], dtype=np.float64))

    def member_probabilities(self, demo, batch_size):
        return self.member_scores(demo, batch_size).probabilities

    def threshold_for(self, decoder):
        return self.threshold


def progress_demos() -> list[Demo]:
    return [Demo(np.zeros((len(labels), 4, 4, 3), dtype=np.uint8), np.array(labels, dtype=bool), name=name)
            for name, (labels, _, _) in PROGRESS_EPISODES.items()]


def test_the_progress_is_measured_as_a_dense_reward(tmp_path):
    report = evaluate(TimedClassifier(), progress_demos(), report_dir=tmp_path / "report", progress=False)
    measures = report.progress
    assert measures["voc"] == pytest.approx((1.0 + 0.9) / 2) and measures["voc_demos"] == 2
    assert (measures["successful"], measures["unsuccessful"]) == (2, 2)
    # final progress: 0.9 and 0.8 against 0.1 and 0.85: three of the four pairs right (0.8 < 0.85)
    assert measures["final_progress_ranked_right"] == 0.75
    # returns 2.4 and 2.2 against 2.1 and 2.15: every pair right
    assert measures["return_ranked_right"] == 1.0
    rows = {row["name"]: row for row in report.per_demo}
    assert rows["rises"]["progress_return"] == pytest.approx(2.4)
    assert rows["fails"]["progress_return"] == pytest.approx(2.1)
    assert rows["undoes"]["final_progress"] == pytest.approx(0.85) and not rows["undoes"]["ends_in_success"]
    saved = json.loads((tmp_path / "report" / "metrics.json").read_text())
    assert saved["progress"] == pytest.approx(measures)
    assert EvaluationReport.load(tmp_path / "report").progress == saved["progress"]
    lines = (tmp_path / "report" / "probabilities.csv").read_text().splitlines()
    assert lines[0].endswith(",probability,progress") and lines[1].endswith(",0.1,0.1")
    table = (tmp_path / "report" / "table.txt").read_text()
    assert "mean over the 2 demos that end in success) 0.950" in table
    assert "ranked right: by final progress 0.750, by return of the progress reward 1.000" in table


def test_a_model_without_a_timing_path_reports_the_progress_measures_as_n_a():
    report = evaluate(FixedClassifier(), make_demos(), progress=False)
    assert report.progress == {} and report.to_dict()["progress"] == {} and "voc" not in report.per_demo[0]
    assert ("Progress as a dense reward (VOC, episode pairs ranked right): n/a, fixed has no timing path"
            in report.table())
