"""Score a trained classifier on labelled demos: metrics, timings, tables and plots."""

from __future__ import annotations

import csv
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tasksuccess.decision.decoders import decoder_names, registered_decoder
from tasksuccess.decision.disagreement import members_disagree
from tasksuccess.decision.member_scores import progress_or_success
from tasksuccess.demos.demo import Demo
from tasksuccess.core.errors import ConfigError, DataError
from tasksuccess.core.metrics import (binary_metrics, brier_score, expected_calibration_error, pairs_ranked_right,
                                      reliability_bins, roc_auc, value_order_correlation)
from tasksuccess.evaluation.text_tables import format_table, format_value, write_json
from tasksuccess.core.json_files import read_json
from tasksuccess.core.safe_outputs import check_folder, output_folder
from tasksuccess.core.progress import progress_bar
from tasksuccess.core.training_record import TrainingRecord

METRICS_FILE = "metrics.json"
PROBABILITIES_FILE = "probabilities.csv"
TABLE_FILE = "table.txt"
PROBABILITIES_PLOT = "probabilities.png"
ROC_PR_PLOT = "roc_pr.png"
RELIABILITY_PLOT = "reliability.png"

# (key in a metrics dict, column label). "ROC-AUC" and "AP (PR-AUC)" are two
# different areas; the paper's "AUC" is the second one.
METRIC_COLUMNS = (
    ("accuracy", "ACC"),
    ("precision", "Precision"),
    ("recall", "Recall"),
    ("f1", "F1"),
    ("roc_auc", "ROC-AUC"),
    ("average_precision", "AP (PR-AUC)"),
    ("tpr", "TPR"),
    ("tnr", "TNR"),
)
POOLED_ROW_NAME = "all frames (pooled)"
# The measures of the progress as a dense reward (`EvaluationReport.progress`) that a summary keeps.
PROGRESS_MEASURES = ("voc", "final_progress_ranked_right", "return_ranked_right")


@dataclass
class EvaluationReport:
    """What `evaluate` measured, with the per-frame probabilities kept for plots.

    `pooled` holds `binary_metrics` over every frame of every demo, as the paper
    reports them. Each `per_demo` entry holds the same metrics for one demo plus
    name, task, condition, frames, success_index (first labelled success),
    predicted_success_index (first frame with p >= threshold) and
    detection_delay (predicted minus true first success, in frames and seconds;
    None when either is missing), and for a model with a timing path the demo's
    voc, final_progress and progress_return (the sum of the `progress` reward).

    `progress` measures the progress as a dense reward (empty for a model without a
    timing path): `voc`, the mean value-order correlation (GVL, Ma et al. 2024:
    Spearman's rank correlation of the progress with the frame index) over the demos
    whose final frame is labelled success (an episode that fails or undoes the task
    should not rise to the end); and, when some demos end unsuccessful beside
    successful ones, the share of (successful, unsuccessful) pairs ranked right by
    final progress (`final_progress_ranked_right`) and by the return of the `progress`
    reward (`return_ranked_right`; ties count half).
    """

    model_name: str
    threshold: float
    pooled: dict
    per_demo: list[dict]
    timing: dict
    probabilities: list[np.ndarray] = field(repr=False)
    labels: list[np.ndarray] = field(repr=False)
    demo_names: list[str]
    decoder: str = "frame"
    decoders: dict = field(default_factory=dict)  # decoder name -> threshold, pooled metrics, detection delays
    calibration: dict = field(default_factory=dict)  # ECE, Brier score and reliability bins
    uncertainty: dict = field(default_factory=dict)  # members' spread, and how well it flags errors
    uncertainties: list[np.ndarray] | None = field(default=None, repr=False)
    progress: dict = field(default_factory=dict)  # the progress as a dense reward; empty: no timing path
    progresses: list[np.ndarray] | None = field(default=None, repr=False)

    def to_dict(self) -> dict:
        """Everything but the per-frame arrays (those go to probabilities.csv), JSON-safe."""
        return {
            "model_name": self.model_name,
            "threshold": float(self.threshold),
            "pooled": self.pooled,
            "per_demo": self.per_demo,
            "timing": self.timing,
            "demo_names": list(self.demo_names),
            "decoder": self.decoder,
            "decoders": self.decoders,
            "calibration": self.calibration,
            "uncertainty": self.uncertainty,
            "progress": self.progress,
        }

    def table(self) -> str:
        """The report as a person reads it in a terminal."""
        metric_rows = [[POOLED_ROW_NAME, self.pooled["n_frames"]] + [self.pooled[key] for key, _ in METRIC_COLUMNS]]
        metric_rows += [
            [demo["name"], demo["frames"]] + [demo[key] for key, _ in METRIC_COLUMNS] for demo in self.per_demo
        ]
        metrics = format_table(
            metric_rows,
            ["Demo", "Frames"] + [label for _, label in METRIC_COLUMNS],
            title=f"Model {self.model_name}: success when P(success) >= {self.threshold:g} ({self.decoder} decoder)",
        )
        detection = format_table(
            [
                [
                    demo["name"],
                    demo["success_index"],
                    demo["predicted_success_index"],
                    demo["detection_delay"],
                    demo["detection_delay_seconds"],
                ]
                for demo in self.per_demo
            ],
            ["Demo", "First success", "First predicted", "Delay (frames)", "Delay (s)"],
            digits=2,
            title="First success frame, labelled and predicted (a negative delay is an early call)",
        )
        confusion = self.pooled["confusion"]
        confusion_table = format_table(
            [
                ["labelled not success", confusion["tn"], confusion["fp"]],
                ["labelled success", confusion["fn"], confusion["tp"]],
            ],
            ["", "predicted not success", "predicted success"],
            title="Confusion matrix, all frames",
        )
        test_time = self.timing.get("test_seconds_per_image")
        train_time = self.timing.get("train_seconds_per_image")
        timings = [
            f"Test time: {_seconds(test_time)} per image "
            f"(batch size {self.timing.get('batch_size')}, {self.timing.get('test_frames')} frames)",
            f"Training time: {_seconds(train_time)} per image"
            + (
                f" ({self.timing['train_image_passes']} images through the network)"
                if self.timing.get("train_image_passes")
                else ""
            )
            if train_time is not None
            else "Training time: not recorded",
        ]
        note = (
            "ROC-AUC is the area under the ROC curve. AP (PR-AUC) is average precision, the area\n"
            "under the precision-recall curve; the paper's \"AUC\" column is AP (PR-AUC)."
        )
        sections = [metrics, note, detection, confusion_table]
        if len(self.decoders) > 1:
            sections.append(self._decoders_table())
        sections.append(self._progress_section())
        reliability = self._reliability_lines()
        if reliability:
            sections.append("\n".join(reliability))
        return "\n\n".join(sections + ["\n".join(timings)])

    def _decoders_table(self) -> str:
        rows = []
        for decoder, entry in self.decoders.items():
            pooled, delays = entry["pooled"], [delay for delay in entry["detection_delays"] if delay is not None]
            rows.append([decoder + (" (in use)" if decoder == self.decoder else ""), f"{entry['threshold']:.3g}", pooled["accuracy"],
                         pooled["f1"], pooled["roc_auc"], float(np.mean(np.abs(delays))) if delays else None,
                         entry["detection_delays"].count(None)])
        return format_table(rows, ["Decoder", "Threshold", "ACC", "F1", "ROC-AUC", "Mean |delay| (frames)", "Missed"],
                            title="Each frame on its own against the causal temporal filter, all frames")

    def _progress_section(self) -> str:
        """The progress as a dense reward: VOC and the episode pairs ranked right, then per demo; n/a without a
        timing path."""
        if not self.progress:
            return (f"Progress as a dense reward (VOC, episode pairs ranked right): n/a, {self.model_name} has no "
                    "timing path")
        progress = self.progress
        lines = [f"Progress as a dense reward: VOC (Spearman of the progress against the frame index, mean over the "
                 f"{progress['voc_demos']} demos that end in success) {format_value(progress['voc'])}",
                 f"Episode pairs (one of the {progress['successful']} that end in success, one of the "
                 f"{progress['unsuccessful']} that do not) ranked right: by final progress "
                 f"{format_value(progress['final_progress_ranked_right'])}, by return of the progress reward "
                 f"{format_value(progress['return_ranked_right'])}"]
        rows = [[demo["name"], demo["frames"], "yes" if demo["ends_in_success"] else "no", demo["voc"],
                 demo["final_progress"], demo["progress_return"]] for demo in self.per_demo]
        return "\n".join(lines) + "\n\n" + format_table(
            rows, ["Demo", "Frames", "Ends in success", "VOC", "Final progress", "Return"], digits=3,
            title="Progress per demo (return: the sum of the progress reward, 1 on the frames called success)")

    def _reliability_lines(self) -> list[str]:
        lines = []
        if self.calibration:
            lines.append(f"Calibration (frame probabilities): ECE {self.calibration['ece']:.3f} "
                         f"(10 bins), Brier score {self.calibration['brier']:.3f}")
        if self.uncertainty:
            auc = self.uncertainty.get("error_roc_auc")
            lines.append(f"Uncertainty ({self.uncertainty['members']} members): mean spread "
                         f"{self.uncertainty['mean_spread']:.3f}; ROC-AUC of the spread against the frames "
                         f"called wrong {format_value(auc)} (0.5: it does not flag errors)")
            if self.uncertainty.get("uncertain_share") is not None:
                lines.append(f"Frames on which the members decide differently ('uncertain'): "
                             f"{self.uncertainty['uncertain_share']:.1%}, accuracy on them "
                             f"{format_value(self.uncertainty['accuracy_uncertain'])}, on the others "
                             f"{format_value(self.uncertainty['accuracy_certain'])}")
        return lines

    def save(self, directory: str | Path, overwrite: bool = False) -> Path:
        """Write metrics.json, probabilities.csv, table.txt, probabilities.png, roc_pr.png and reliability.png,
        completely or not at all; `overwrite` replaces a report saved there before, nothing else."""
        with output_folder(directory, "report", overwrite, option="--report") as staging:
            self._write(staging)
        return Path(directory)

    def _write(self, directory: Path) -> None:
        from tasksuccess.evaluation.plots import plot_probabilities_over_time, plot_reliability, plot_roc_pr

        write_json(self.to_dict(), directory / METRICS_FILE)
        with open(directory / PROBABILITIES_FILE, "w", newline="", encoding="utf-8") as file:
            writer = csv.writer(file)
            extra = {name: values for name, values in (("uncertainty", self.uncertainties),
                                                       ("progress", self.progresses)) if values is not None}
            writer.writerow(["demo_index", "demo", "frame", "label", "probability", *extra])
            for index, (name, labels, probabilities) in enumerate(
                zip(self.demo_names, self.labels, self.probabilities)
            ):
                for frame, (label, probability) in enumerate(zip(labels, probabilities)):
                    writer.writerow([index, name, frame, int(label), f"{float(probability):.6g}"]
                                    + [f"{float(values[index][frame]):.6g}" for values in extra.values()])
        (directory / TABLE_FILE).write_text(self.table() + "\n", encoding="utf-8")
        plot_probabilities_over_time(self, directory / PROBABILITIES_PLOT)
        plot_roc_pr(self, directory / ROC_PR_PLOT)
        if self.calibration:
            plot_reliability(self, directory / RELIABILITY_PLOT)

    @classmethod
    def load(cls, directory: str | Path) -> EvaluationReport:
        """Read back a report that `save` wrote, so plots and tables can be remade later."""
        directory = Path(directory)
        metrics_path = directory / METRICS_FILE
        if not metrics_path.is_file():
            raise DataError(f"{metrics_path}: no such file; is {directory} an evaluation report folder?")
        data = read_json(metrics_path)
        count = len(data["demo_names"])
        labels: list[list[bool]] = [[] for _ in range(count)]
        probabilities: list[list[float]] = [[] for _ in range(count)]
        probabilities_path = directory / PROBABILITIES_FILE
        if probabilities_path.is_file():
            with open(probabilities_path, newline="", encoding="utf-8") as file:
                for row in csv.DictReader(file):
                    index = int(row["demo_index"])
                    labels[index].append(row["label"] == "1")
                    probabilities[index].append(float(row["probability"]))
        return cls(
            model_name=data["model_name"],
            threshold=float(data["threshold"]),
            pooled=data["pooled"],
            per_demo=data["per_demo"],
            timing=data["timing"],
            probabilities=[np.asarray(values, dtype=np.float64) for values in probabilities],
            labels=[np.asarray(values, dtype=bool) for values in labels],
            demo_names=list(data["demo_names"]),
            decoder=data.get("decoder", data.get("decode", "frame")),  # older metrics.json said decode, decoding
            decoders=data.get("decoders", data.get("decoding", {})),
            calibration=data.get("calibration", {}),
            uncertainty=data.get("uncertainty", {}),
            progress=data.get("progress", {}),  # reports from before the progress measures have none
        )


def _seconds(value: float | None) -> str:
    if value is None:
        return format_value(None)
    if value >= 1.0:
        return f"{value:.3g} s"
    if value >= 1e-3:
        return f"{value * 1e3:.3g} ms"
    return f"{value * 1e6:.3g} µs"


def _distinct_name(demo: Demo, index: int, seen: dict[str, int]) -> str:
    """A distinct, readable name per demo, so rows, plots and CSV lines can be told apart."""
    name = demo.name or (Path(demo.source).name if demo.source else "") or f"demo {index + 1}"
    seen[name] = seen.get(name, 0) + 1
    return name if seen[name] == 1 else f"{name} ({seen[name]})"


@dataclass
class _ScoredDemo:
    """What scoring keeps of a demo once its frames are dropped."""

    name: str
    task: str
    condition: str
    success: np.ndarray
    fps: float

    def __len__(self) -> int:
        return len(self.success)

    @property
    def success_index(self) -> int | None:
        return int(np.argmax(self.success)) if self.success.any() else None


def _first_call(demo: Demo, probabilities: np.ndarray, threshold: float) -> tuple[int | None, int | None]:
    """First frame called success, and its delay after the first labelled success (None if either is missing)."""
    predicted = np.flatnonzero(probabilities >= threshold)
    predicted_index = int(predicted[0]) if predicted.size else None
    true_index = demo.success_index
    delay = predicted_index - true_index if predicted_index is not None and true_index is not None else None
    return predicted_index, delay


def _training_seconds_per_image(training: TrainingRecord) -> tuple[float | None, int | None, float | None]:
    """Training wall time per image passed through the network, when training recorded it."""
    seconds, image_passes = training.seconds, training.image_passes
    if seconds is not None and image_passes:
        return float(seconds) / int(image_passes), int(image_passes), float(seconds)
    per_image = training.time_per_image
    return (
        float(per_image) if per_image is not None else None,
        int(image_passes) if image_passes else None,
        float(seconds) if seconds is not None else None,
    )


def evaluate(
    classifier,
    demos: Sequence[Demo],
    batch_size: int = 64,
    report_dir: str | Path | None = None,
    progress: bool = True,
    overwrite: bool = False,
) -> EvaluationReport:
    """Score `classifier` on labelled `demos`, pooled over all frames and per demo.

    The classifier needs `predict_proba(frames, batch_size) -> (T,) probabilities`,
    `threshold` and `model_name` (and optionally a `training` record, or a dict of
    its shape, with `seconds` and `image_passes`). predict_proba is called once per
    demo, from its first frame, so sequence models see each demo as they would
    live. Test time per image is the wall time of those calls over the number of
    frames. A classifier with a timing path (`has_progress`) gives each frame's
    progress from the same pass, and the report measures it as a dense reward. When
    `report_dir` is given the report is saved there as well (checked before the work:
    a folder holding anything but a report of ours is refused).
    """
    if report_dir is not None:
        check_folder(report_dir, "report", overwrite, option="--report")
    if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1:
        raise ConfigError(f"batch_size must be a whole number of at least 1, got {batch_size!r}")
    if not isinstance(demos, Sequence):
        demos = list(demos)
    if not len(demos):
        raise DataError("evaluate() needs at least one labelled demo, got none")
    model_name = str(getattr(classifier, "display_name", None) or getattr(classifier, "model_name", type(classifier).__name__))
    threshold = float(getattr(classifier, "threshold", 0.5))
    decoder = getattr(classifier, "decoder", "frame")

    scores = _scores(classifier, demos, batch_size, model_name, progress)
    all_probabilities = scores.by_decoder[decoder if decoder in scores.by_decoder else "frame"]
    demos, names = scores.demos, [demo.name for demo in scores.demos]
    all_labels = [demo.success.copy() for demo in demos]
    truth = np.concatenate(all_labels)
    frame_probabilities = np.concatenate(scores.by_decoder["frame"])
    uncertainty = _uncertainty(classifier, scores, np.concatenate(all_probabilities) >= threshold, truth)
    progress_rows = (_progress_rows(demos, scores.progress, all_probabilities, threshold) if scores.progress
                     else [{} for _ in demos])
    report = EvaluationReport(
        model_name=model_name,
        threshold=threshold,
        pooled=binary_metrics(truth, np.concatenate(all_probabilities), threshold),
        per_demo=[{**_demo_row(demo, probabilities, threshold), **row}
                  for demo, probabilities, row in zip(demos, all_probabilities, progress_rows)],
        timing=_timing(scores.seconds, int(sum(len(demo) for demo in demos)), batch_size,
                       TrainingRecord.coerce(getattr(classifier, "training", None))),
        probabilities=all_probabilities,
        labels=all_labels,
        demo_names=names,
        decoder=decoder,
        decoders=_by_decoder(classifier, scores.by_decoder, demos, truth, threshold),
        calibration={"ece": expected_calibration_error(truth, frame_probabilities),
                     "brier": brier_score(truth, frame_probabilities),
                     "bins": reliability_bins(truth, frame_probabilities)},
        uncertainty=uncertainty,
        uncertainties=scores.spreads if uncertainty else None,
        progress=_progress_measures(progress_rows) if scores.progress else {},
        progresses=scores.progress or None,
    )
    if report_dir is not None:
        report.save(report_dir, overwrite)
    return report


@dataclass
class _Scores:
    """What one pass of the classifier over the demos gave: P(success) under each decoder, the members' spread."""

    demos: list[_ScoredDemo]
    by_decoder: dict[str, list[np.ndarray]]  # decoder name -> per demo
    spreads: list[np.ndarray]
    uncertain: list[np.ndarray]  # frames on which the members decide differently, with the decoder in use
    progress: list[np.ndarray]  # per demo, for a classifier with a timing path (else empty)
    seconds: float  # in the classifier's calls


def _scores(classifier, demos: Sequence[Demo], batch_size: int, model_name: str, progress: bool) -> _Scores:
    """One pass, one demo in memory at a time: a lazily read data set is decoded once, demo by demo.

    A classifier with members is scored under every decoder it can use and has a threshold for (otherwise, what
    predict_proba returns), and one with a timing path gives its progress from the same pass.
    """
    has_members = hasattr(classifier, "member_probabilities")
    has_progress = bool(getattr(classifier, "has_progress", False))
    states = getattr(classifier, "decoder_states", {})
    thresholds = getattr(classifier, "thresholds", None)
    decoded = ({name: [] for name in decoder_names() if registered_decoder(name).usable(states.get(name))
                and (thresholds is None or name in thresholds)} if has_members else {"frame": []})
    scores = _Scores([], decoded, [], [], [], 0.0)
    unlabelled: list[str] = []
    seen: dict[str, int] = {}
    for index, demo in enumerate(progress_bar(demos, desc=f"Evaluating {model_name}", unit="demo", enabled=progress)):
        name = _distinct_name(demo, index, seen)
        if not demo.labelled:
            unlabelled.append(name)
        if unlabelled:
            continue
        start = time.perf_counter()
        if has_members:
            members, progress = _member_scores(classifier, demo, batch_size, has_progress)
            if progress is not None:
                scores.progress.append(progress)
            probabilities = members.mean(axis=0)
            scores.spreads.append(members.std(axis=0))
            if hasattr(classifier, "threshold_for"):
                scores.uncertain.append(members_disagree(members, classifier.decoder, states.get(classifier.decoder),
                                                         classifier.threshold_for(classifier.decoder)))
        else:
            probabilities = classifier.predict_proba(demo.frames, batch_size=batch_size)
        scores.seconds += time.perf_counter() - start
        probabilities = np.asarray(probabilities, dtype=np.float64).reshape(-1)
        if probabilities.shape != (len(demo),):
            raise ValueError(f"{model_name}.predict_proba returned {probabilities.size} probabilities "
                             f"for the {len(demo)} frames of demo {name}")
        if not np.isfinite(probabilities).all():
            raise ValueError(f"{model_name}.predict_proba returned NaN or infinity for demo {name}")
        for decoder_name, sequences in decoded.items():
            sequences.append(registered_decoder(decoder_name).episode(probabilities, states.get(decoder_name)))
        scores.demos.append(_ScoredDemo(name, demo.task, demo.condition, demo.success.copy(), float(demo.fps)))
    if unlabelled:
        raise DataError(f"evaluation needs labelled demos; {len(unlabelled)} of {len(demos)} have no labels: "
                        + ", ".join(unlabelled[:10]) + (" ..." if len(unlabelled) > 10 else ""))
    return scores


def _member_scores(classifier, demo: Demo, batch_size: int,
                   has_progress: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """The members' P(success) of a demo (members x T) and, with a timing path, its progress, from one pass."""
    if not has_progress:
        return np.asarray(classifier.member_probabilities(demo, batch_size=batch_size), dtype=np.float64), None
    scores = classifier.member_scores(demo, batch_size=batch_size)
    return scores.probabilities, scores.progress


def _progress_rows(demos: list[_ScoredDemo], progress: list[np.ndarray], probabilities: list[np.ndarray],
                   threshold: float) -> list[dict]:
    """Per demo: whether its final frame is labelled success, the VOC of its progress, its final progress and the
    return of the `progress` reward (the progress, 1 on the frames called success at `threshold`)."""
    return [{"ends_in_success": bool(demo.success[-1]), "voc": value_order_correlation(values),
             "final_progress": float(values[-1]),
             "progress_return": float(np.sum(progress_or_success(values, called, threshold)))}
            for demo, values, called in zip(demos, progress, probabilities)]


def _progress_measures(rows: list[dict]) -> dict:
    """VOC over the demos that end in success, and the (successful, unsuccessful) pairs ranked right by final
    progress and by return (None without demos of both kinds)."""
    successful = [row for row in rows if row["ends_in_success"]]
    unsuccessful = [row for row in rows if not row["ends_in_success"]]
    vocs = [row["voc"] for row in successful if row["voc"] is not None]

    def ranked_right(key: str) -> float | None:
        return pairs_ranked_right([row[key] for row in successful], [row[key] for row in unsuccessful])

    return {"voc": float(np.mean(vocs)) if vocs else None, "voc_demos": len(vocs),
            "successful": len(successful), "unsuccessful": len(unsuccessful),
            "final_progress_ranked_right": ranked_right("final_progress"),
            "return_ranked_right": ranked_right("progress_return")}


def _demo_row(demo: _ScoredDemo, probabilities: np.ndarray, threshold: float) -> dict:
    predicted_index, delay = _first_call(demo, probabilities, threshold)
    return {
        "name": demo.name,
        "task": demo.task,
        "condition": demo.condition,
        "frames": len(demo),
        "success_index": demo.success_index,
        "predicted_success_index": predicted_index,
        "detection_delay": delay,
        "detection_delay_seconds": None if delay is None else delay / float(demo.fps),
        **binary_metrics(demo.success, probabilities, threshold),
    }


def _by_decoder(classifier, decoded: dict[str, list[np.ndarray]], demos: list[_ScoredDemo], truth: np.ndarray,
                threshold: float) -> dict:
    """Each decoder's scores at its own threshold, and the ECE of the probabilities it returns."""
    result = {}
    for name, sequences in decoded.items():
        cut = classifier.threshold_for(name) if hasattr(classifier, "threshold_for") else threshold
        returned = np.concatenate(sequences)
        result[name] = {"threshold": float(cut),
                        "pooled": binary_metrics(truth, returned, cut),
                        "ece": expected_calibration_error(truth, returned),
                        "detection_delays": [_first_call(demo, p, cut)[1] for demo, p in zip(demos, sequences)]}
    return result


def _uncertainty(classifier, scores: _Scores, decisions: np.ndarray, truth: np.ndarray) -> dict:
    """How far the members disagree, how well that spread flags the frames decided wrongly, and how right the
    decisions are on the frames the members decide differently on."""
    if not scores.spreads or len(getattr(classifier, "networks", [])) <= 1:
        return {}
    spread, right = np.concatenate(scores.spreads), decisions == truth
    result = {"members": len(classifier.networks), "mean_spread": float(spread.mean()),
              "error_roc_auc": roc_auc(~right, spread) if not right.all() and right.any() else None}
    if scores.uncertain:
        uncertain = np.concatenate(scores.uncertain)
        result.update({"uncertain_share": float(uncertain.mean()),
                       "accuracy_uncertain": float(right[uncertain].mean()) if uncertain.any() else None,
                       "accuracy_certain": float(right[~uncertain].mean()) if not uncertain.all() else None})
    return result


def _timing(predict_seconds: float, total_frames: int, batch_size: int, training: TrainingRecord) -> dict:
    train_per_image, train_image_passes, train_seconds = _training_seconds_per_image(training)
    return {
        "test_seconds_per_image": predict_seconds / total_frames,
        "test_seconds": predict_seconds,
        "test_frames": total_frames,
        "batch_size": int(batch_size),
        "train_seconds_per_image": train_per_image,
        "train_seconds": train_seconds,
        "train_image_passes": train_image_passes,
    }
