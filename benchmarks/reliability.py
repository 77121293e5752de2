"""Reliability at five demos: old selection against the new defaults, on many tasks and looks.

Cells: 7 simulator tasks per split x 2 unseen looks (the task's `unseen` look and
a random look) x seeds 0 and 1, plus seed 2 on three chosen-on tasks: 34 + 28
cells (reliability_data.py `cells`; the seed-1 cells of most tasks were added for
issue 38 and are run as time allows). Per cell, 5
train-condition demos, 5 unlabelled target demos and 5 other test demos of the
look (benchmarks/reliability_data.py records them once).

For each cell and model, the trained networks' raw success logits on the target
and test demos are stored with the out-of-fold predictions, so that every
decision policy (calibration, threshold rule, frame or filter decoder, AdaBN or
not) is scored afterwards from one training run. A plain model's training reads
no target frames, so it is trained once per task and seed and shared by the two
looks; AdaBN and target-based thresholds are applied per look afterwards.
Finished results are never recomputed (runs/bench-reliability/results/).
Test labels are used for the printed scores only.

    .venv/bin/python benchmarks/reliability_data.py             # record the demos (about 4 minutes)
    .venv/bin/python benchmarks/reliability.py                  # train and score (resumable)
    .venv/bin/python benchmarks/reliability.py --report-only    # tables from what is stored
"""

from __future__ import annotations

import argparse
import json
import os
import re
import time
from itertools import product
from pathlib import Path

import numpy as np
from reliability_data import SPLITS, cells, load_cell, split_of

from tasksuccess.decision import TemporalFilter, fit_calibration
from tasksuccess.decision.disagreement import members_disagree
from tasksuccess.decision.mixture import TwoGroups
from tasksuccess.core.metrics import binary_metrics, expected_calibration_error, roc_auc
from tasksuccess.evaluation.text_tables import format_table
from tasksuccess.models.registry import model_spec
from tasksuccess.training import fit
from tasksuccess.training.adapt import adapt_to_target
from tasksuccess.training.config import TrainConfig
from tasksuccess.training.defaults import auto_decoder, auto_threshold
from tasksuccess.decision.threshold_rules import (HeldOut, best_threshold, blend, bounded_blend_rule,
                                                  mixture_valley_threshold, target_prior_threshold)

DEFAULTS_CHOSEN_ON = ("fcn", "t-fcn", "dann", "t-fcn-adda")  # the policy ranking (training/defaults.py) reads these
SEQUENCE_MODELS = ("attention-rnn", "transformer")  # issue 10: scored with the plain models' default policy
# issue 11: result name -> (model, options). Random initialisation: no pretrained weights can be downloaded here,
# so these figures are the architectures' and training path's, not those of ImageNet features.
BACKBONE_MODELS = {
    "nasnet": ("nasnet", {"random_init": True}),
    "nasnet-resnet18": ("nasnet", {"backbone": "resnet18", "random_init": True}),
    "spatial-mlp": ("spatial-mlp", {"random_init": True}),
    # issue 22: ImageNet weights that install from the package index (models/packaged_weights.py)
    "spatial-mlp-lite0": ("spatial-mlp", {"backbone_weights": "efficientnet-lite0"}),
    "spatial-mlp-lite0-last-stage": ("spatial-mlp", {"backbone_weights": "efficientnet-lite0", "finetune": "last-stage"}),
}
# issue 22: t-fcn runs on the ImageNet-trained early stages of EfficientNet-Lite0 since 2026-12-18; the paper's trunk,
# the default before (records named t-fcn until then are stored under this name)
TRUNK_MODELS = {"t-fcn-paper-trunk": ("t-fcn", {"trunk": "paper"})}
MODELS = DEFAULTS_CHOSEN_ON + SEQUENCE_MODELS + tuple(BACKBONE_MODELS) + tuple(TRUNK_MODELS)
SETTINGS = {  # name -> training options every cell starts from; results of each are kept apart
    "quick": dict(image_size=64, epochs=15, patience=5, folds=3, augment="on"),  # issue 8's, to fit 2 cores
    "demo": dict(image_size=96, epochs=40),  # what `make demo` runs (the library's defaults otherwise)
}
BACKBONE_BASE = dict(image_size=0)  # the backbone's own input size (331, 224, 176); frames are upscaled from 96
VARIANTS = {  # name -> training options on top of SETTINGS; "old" is the selection before out-of-fold validation
    "new": {},
    "old": {"validation": "holdout", "calibration": "none", "patience": 10},
    "strong-augment": {"augment": "strong"},
    "ema": {"ema_decay": 0.98},
    "retrain": {"ensemble": 1},
    # issue 40, part 4: the stem and first two blocks of the Lite0 trunk frozen, validation every other epoch (run
    # with PyTorch's fused Adam step, which the library took for a while and then left: rerun with the library's
    # own step, these options are t-fcn's defaults since, so "new" retrains them)
    "fast": {"frozen_trunk_stages": 3, "validate_every": 2},
    # the options of new with the fused Adam step (the same update, rounded in another order), run while the library
    # used it: how far a cell moves when nothing but the arithmetic's order changes, the per-cell comparison's noise
    "fused-adam": {"frozen_trunk_stages": 0, "validate_every": 1},
    "folds-5": {"folds": 5},
    "size-96": {"image_size": 96},
    "augment-off": {"augment": "off"},
    "no-balance": {"class_balance": "none"},
    "target-timing": {"target_timing": True},  # issue 22: timing loss on the unlabelled target frames too
    "target-consistency": {"target_consistency": 10.0},  # issue 22: two augmentations of a target frame agree
    "target-pseudo-labels": {"target_pseudo_labels": 1.0},  # issue 22: the network's confident target classes
    "randconv": {"augment": "randconv"},  # issue 22: augmentation towards new looks, one by one
    "camera-augment": {"augment": "camera"},
}
OLD_MODELS = ("fcn", "t-fcn-adda")
CALIBRATIONS = ("platt", "temperature", "platt+prior", "temperature+prior",  # "+prior": shifted to the target share
                "temperature+mixture", "temperature+entropy")  # issue 22: fitted to the target frames (no labels)
RULES = (0.5, "f1", "balanced", "target-prior", "blend", "target-mixture", "bounded-blend")  # issue 38: bounded-blend
DECODERS = ("frame", "filter", "evidence")  # evidence: per model, the one better on the out-of-fold frames


def model_of(name: str) -> tuple[str, dict]:
    """The registered model and its options behind a result name."""
    return {**BACKBONE_MODELS, **TRUNK_MODELS}.get(name, (name, {}))


def record_of(classifier, target, test, seconds: float) -> dict:
    """What scoring needs: out-of-fold predictions and raw member logits on the target and test demos."""
    held_out = classifier.training.out_of_fold
    clock = time.perf_counter()
    test_logits = [classifier.member_logits(demo.frames).tolist() for demo in test]
    test_seconds_per_image = (time.perf_counter() - clock) / sum(len(demo) for demo in test)
    return {
        "oof_logits": np.asarray(held_out.logits).tolist(),
        "oof_labels": np.asarray(held_out.labels).astype(int).tolist(),
        "oof_demos": np.asarray(held_out.demos).tolist(),
        "success_fraction": classifier.training.data.success_fraction,
        "filter": classifier.decoder_states["filter"].to_dict(),
        "target_logits": [classifier.member_logits(demo.frames).tolist() for demo in target],
        "test_logits": test_logits,
        "test_seconds_per_image": test_seconds_per_image,
        "model": classifier.display_name,
        "test_labels": [demo.success.astype(int).tolist() for demo in test],
        "best_epochs": classifier.training["best_epochs"],
        "members": len(classifier.networks),
        "seconds": seconds,
    }


def write_atomic(path: Path, data: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_suffix(".partial")
    temporary.write_text(json.dumps(data))
    os.replace(temporary, path)


def result_path(root: Path, variant: str, model: str, task: str, seed: int, look: str) -> Path:
    return root / variant / model / f"{task}-seed{seed}-{look.replace(':', '-')}.json"


def results_root(args) -> Path:
    """Where the runs of one setting are kept ("quick" keeps issue 8's folder)."""
    return Path(args.out) / ("results" if args.settings == "quick" else f"results-{args.settings}")


def run(args) -> None:
    root, data = results_root(args), Path(args.out) / "data"
    jobs = [(variant, model) for variant in args.variants for model in args.models
            if variant != "old" or model in OLD_MODELS or args.old_for_all]
    every_cell = [cell for split in args.splits for cell in cells(split)]
    chosen = [cell for cell in every_cell if (not args.tasks or cell[0] in args.tasks)
              and (not args.looks or cell[2].split(":")[0] in args.looks) and (not args.seeds or cell[1] in args.seeds)]
    started = time.perf_counter()
    for variant, name in jobs:
        model, model_options = model_of(name)
        backbone = name in BACKBONE_MODELS
        if backbone:
            model_options = {**model_options, **BACKBONE_BASE, "feature_cache": str(Path(args.out) / "features")}
        adapts = model_spec(model).adapts_to_target
        reads_target = adapts or any(VARIANTS[variant].get(key) for key in
                                     ("target_timing", "target_consistency", "target_pseudo_labels"))
        shared = {}  # (task, seed) -> a plain model trained once for both looks
        for task, seed, look in chosen:
            path = result_path(root, variant, name, task, seed, look)
            if path.exists():
                continue
            train, target, test = load_cell(data, task, seed, look)
            target = [demo.without_labels() for demo in target]
            options = {**SETTINGS[args.settings], **VARIANTS[variant], **model_options, "seed": seed, "progress": False}
            clock = time.perf_counter()
            if reads_target:
                classifier = fit(model, train, target=target, **options)
                records = {"adabn": record_of(classifier, target, test, time.perf_counter() - clock)}
            else:
                if (task, seed) not in shared:
                    shared[(task, seed)] = (fit(model, train, **options), time.perf_counter() - clock)
                classifier, seconds = shared[(task, seed)]
                records = {"plain": record_of(classifier, target, test, seconds)}
                # a frozen backbone keeps its own BatchNorm statistics: AdaBN changes nothing, so it is not rerun
                frozen = backbone and model_options.get("finetune", "none") == "none"
                records["adabn"] = (records["plain"] if frozen else
                                    record_of(adapt_to_target(classifier, target), target, test, seconds))
            write_atomic(path, records)
            print(f"[{(time.perf_counter() - started) / 60:5.1f} min] {variant:14s} {name:10s} {task} seed {seed} "
                  f"{look}: {time.perf_counter() - clock:.0f} s", flush=True)


# ---- scoring ----------------------------------------------------------------------------------------


def score(record: dict, calibration: str, rule, decoder: str) -> dict:
    """Test metrics of one stored run under one decision policy."""
    if decoder == "evidence":  # as training/adapt.py's decoder_by_evidence: the tie goes to the filter
        frame, filtered = (score(record, calibration, rule, name) for name in ("frame", "filter"))
        return frame if frame["validation_accuracy"] > filtered["validation_accuracy"] else filtered
    labels = np.asarray(record["oof_labels"], dtype=bool)
    logits = np.asarray(record["oof_logits"])
    demos = np.asarray(record["oof_demos"])
    method, _, to_target = calibration.partition("+")
    calibrator = fit_calibration(logits, labels, method)
    if to_target == "prior":
        calibrator = calibrator.matched_to_prior(np.concatenate(record["target_logits"], axis=1), record["success_fraction"])
    temporal_filter = TemporalFilter.from_dict(record["filter"])
    target_mapping = target_calibration(to_target, calibrator, record)

    def decoded(member_logits, decoder=decoder):
        probabilities = target_mapping(calibrator.probability(np.asarray(member_logits)).mean(axis=0))
        return temporal_filter.filter(probabilities) if decoder == "filter" else probabilities

    def uncertain_frames(episodes):  # as SuccessClassifier.predict_uncertain: each member decoded as the model decodes
        return np.concatenate([members_disagree(target_mapping(calibrator.probability(np.asarray(member_logits))),
                                                decoder, temporal_filter, threshold) for member_logits in episodes])

    test = [decoded(member) for member in record["test_logits"]]
    order = list(dict.fromkeys(demos.tolist()))
    held = [calibrator.probability(logits[demos == index]) for index in order]
    held = np.concatenate([temporal_filter.filter(p) if decoder == "filter" else p for p in held])
    held_labels = np.concatenate([labels[demos == index] for index in order])
    target = np.concatenate([decoded(member) for member in record["target_logits"]])
    if rule in ("f1", "balanced"):
        threshold = best_threshold(held_labels, held, rule)
    elif rule == "target-prior":
        threshold = target_prior_threshold(target, record["success_fraction"])
    elif rule == "blend":
        threshold = blend(best_threshold(held_labels, held, "f1"), target_prior_threshold(target, record["success_fraction"]))
    elif rule == "target-mixture":
        threshold = mixture_valley_threshold(target)[0] or best_threshold(held_labels, held, "f1")
    elif rule == "bounded-blend":
        threshold = bounded_blend_rule(HeldOut(held_labels, held, record["success_fraction"]), target)[0]
    else:
        threshold = float(rule)
    truth = np.concatenate(record["test_labels"]).astype(bool)
    probabilities = np.concatenate(test)
    metrics = binary_metrics(truth, probabilities, threshold)
    spread = np.concatenate([calibrator.probability(np.asarray(member)).std(axis=0) for member in record["test_logits"]])
    wrong = (probabilities >= threshold) != truth
    uncertain, target_uncertain = uncertain_frames(record["test_logits"]), uncertain_frames(record["target_logits"])
    return {"accuracy": metrics["accuracy"], "f1": metrics["f1"], "roc_auc": metrics["roc_auc"],
            "uncertain_share": float(uncertain.mean()), "target_uncertain_share": float(target_uncertain.mean()),
            "target_separated": TwoGroups.fit(target).separated,
            "errors_flagged": float(uncertain[wrong].mean()) if wrong.any() else None,
            "accuracy_uncertain": float((~wrong[uncertain]).mean()) if uncertain.any() else None,
            "accuracy_certain": float((~wrong[~uncertain]).mean()) if not uncertain.all() else None,
            "ece": expected_calibration_error(truth, np.concatenate([decoded(member, "frame") for member in record["test_logits"]])),
            "ece_returned": expected_calibration_error(truth, probabilities),  # what predict_proba gives: decoded
            "threshold": threshold, "decoder": decoder,
            "validation_accuracy": float(((held >= threshold) == held_labels).mean()),
            "uncertainty_auc": roc_auc(wrong, spread) if wrong.any() and not wrong.all() and record["members"] > 1 else None}


def binary_entropy(probabilities: np.ndarray) -> float:
    clipped = np.clip(probabilities, 1e-7, 1 - 1e-7)
    return float(-(clipped * np.log(clipped) + (1 - clipped) * np.log(1 - clipped)).mean())


def target_calibration(kind: str, calibrator, record: dict):
    """A map of the calibrated probabilities fitted to the target frames (no label read), or the identity.

    "mixture": the posterior of the high group of a two-group mixture over the target frames' logits;
    "entropy": a temperature that gives the target frames the mean entropy of the out-of-fold predictions.
    """
    if kind not in ("mixture", "entropy"):
        return lambda probabilities: probabilities
    target = np.concatenate([calibrator.probability(np.asarray(member)).mean(axis=0) for member in record["target_logits"]])
    if kind == "mixture":
        groups = TwoGroups.fit(target)
        return groups.posterior if groups.separated else (lambda probabilities: probabilities)
    wanted = binary_entropy(calibrator.probability(np.asarray(record["oof_logits"])))
    target_logits = np.log(np.clip(target, 1e-7, 1)) - np.log(np.clip(1 - target, 1e-7, 1))
    low, high = np.log(0.05), np.log(20.0)  # entropy grows with the temperature: bisect on its log
    for _ in range(40):
        middle = 0.5 * (low + high)
        low, high = ((middle, high) if binary_entropy(1 / (1 + np.exp(-target_logits / np.exp(middle)))) < wanted
                     else (low, middle))
    temperature = np.exp(0.5 * (low + high))

    def rescaled(probabilities):
        logit = np.log(np.clip(probabilities, 1e-7, 1)) - np.log(np.clip(1 - probabilities, 1e-7, 1))
        return 1 / (1 + np.exp(-logit / temperature))

    return rescaled


def task_of(cell: str) -> str:
    return re.match(r"(.*)-seed\d+-", cell).group(1)


def load_results(root: Path, split: str = "chosen-on") -> dict:
    """variant -> model -> cell -> stored records, for the cells of one split."""
    results = {}
    for path in sorted(root.glob("*/*/*.json")):
        if split_of(task_of(path.stem)) != split:
            continue
        variant, model = path.parent.parent.name, path.parent.name
        results.setdefault(variant, {}).setdefault(model, {})[path.stem] = json.loads(path.read_text())
    return results


# ---- issue 22: both splits side by side ---------------------------------------------------------------


def policy_of(model: str, default_policy: dict) -> tuple:
    return default_policy[model_spec(model_of(model)[0]).adapts_to_target]


def ensemble_score(records: list[dict], rule) -> dict:
    """Test metrics of models averaged after calibration (ModelEnsemble) with the default policy: each model's
    temperature calibration shifted to the training share on its target frames, the first model's temporal filter,
    threshold `rule` (a number or "target-mixture")."""
    def calibrated(record, key):
        calibrator = fit_calibration(np.asarray(record["oof_logits"]), np.asarray(record["oof_labels"], dtype=bool),
                                     "temperature")
        calibrator = calibrator.matched_to_prior(np.concatenate(record["target_logits"], axis=1), record["success_fraction"])
        return [calibrator.probability(np.asarray(member)) for member in record[key]]

    temporal_filter = TemporalFilter.from_dict(records[0]["filter"])

    def pooled(key, decoder="filter"):
        means = [np.concatenate(members).mean(axis=0) for members in zip(*(calibrated(record, key) for record in records))]
        return np.concatenate([temporal_filter.filter(mean) if decoder == "filter" else mean for mean in means])

    probabilities, target = pooled("test_logits"), pooled("target_logits")
    threshold = (mixture_valley_threshold(target)[0] or 0.5) if rule == "target-mixture" else float(rule)
    truth = np.concatenate(records[0]["test_labels"]).astype(bool)
    metrics = binary_metrics(truth, probabilities, threshold)
    return {"accuracy": metrics["accuracy"], "f1": metrics["f1"], "roc_auc": metrics["roc_auc"],
            "ece": expected_calibration_error(truth, pooled("test_logits", "frame")),
            "ece_returned": expected_calibration_error(truth, probabilities), "threshold": threshold,
            "uncertainty_auc": None}


ENSEMBLES = {"t-fcn + spatial-mlp-lite0": ("t-fcn", "spatial-mlp-lite0")}  # issue 22, part 4


def paired_report(args, default_policy: dict) -> None:
    """Each variant against `new` on the cells both ran, split by split, with the default decision policy: whether
    it holds mean accuracy and how far its worst cell falls (issue 40, part 2's bar: within 0.3 points, no cell down
    more than 1 point)."""
    rows, cells = [], []
    for split in SPLITS:
        results = load_results(results_root(args), split)
        for variant in (name for name in VARIANTS if name != "new"):
            for model in args.models:
                other, new = (results.get(name, {}).get(model, {}) for name in (variant, "new"))
                shared = sorted(set(other) & set(new))
                if not shared:
                    continue
                batch_norm = policy_of(model, default_policy)[3]
                accuracy = {name: np.array([score(records[cell][batch_norm], *policy_of(model, default_policy)[:3])
                                            ["accuracy"] for cell in shared]) for name, records in (("new", new),
                                                                                                 (variant, other))}
                change = accuracy[variant] - accuracy["new"]
                rows.append({"model": model, "variant": variant, "split": split, "cells": len(shared),
                             "mean ACC new": accuracy["new"].mean(), "mean ACC variant": accuracy[variant].mean(),
                             "change": change.mean(), "worst change": change.min(),
                             "worst cell": shared[int(change.argmin())], "cells down > 1 pt": int((change < -0.01).sum())})
                cells += [{"model": model, "variant": variant, "split": split, "cell": cell, "ACC new": before,
                           "ACC variant": after, "change": after - before}
                          for cell, before, after in zip(shared, accuracy["new"], accuracy[variant])]
    if rows:
        print(format_table(rows, list(rows[0]), title=f"Settings {args.settings}: each variant against new on the "
                                                      "cells both ran, default decision policy"))
        print()
        print(format_table(cells, list(cells[0]), title="The same, cell by cell"))
        print()


def split_report(args, default_policy: dict) -> None:
    """Every variant and model on the chosen-on and the held-out split; decision policies ranked on the chosen-on
    split with their held-out figures beside them (which never chose anything)."""
    by_split = {split: load_results(results_root(args), split) for split in SPLITS}
    rows = []
    for variant in VARIANTS:
        for model in args.models:
            for split in SPLITS:
                cells_of = by_split[split].get(variant, {}).get(model, {})
                if not cells_of:
                    continue
                calibration, rule, decoder, batch_norm = policy_of(model, default_policy)
                scores = [score(record[batch_norm], calibration, rule, decoder) for record in cells_of.values()]
                rows.append({**summary_row(f"{model}: {variant}, {split}", scores),
                             "share >= 0.92": float(np.mean([entry["accuracy"] >= 0.92 for entry in scores])),
                             "mean ACC 95% interval": bootstrap_interval([entry["accuracy"] for entry in scores])})
    for name, members in ENSEMBLES.items():
        for split in SPLITS:
            found = [by_split[split].get("new", {}).get(member, {}) for member in members]
            shared = sorted(set.intersection(*(set(cells_of) for cells_of in found)))
            if not shared:
                continue
            for rule in (0.5, "target-mixture"):
                scores = [ensemble_score([cells_of[cell][policy_of(member, default_policy)[3]]
                                          for member, cells_of in zip(members, found)], rule) for cell in shared]
                rows.append({**summary_row(f"ensemble {name} ({rule}): new, {split}", scores),
                             "share >= 0.92": float(np.mean([entry["accuracy"] >= 0.92 for entry in scores])),
                             "mean ACC 95% interval": bootstrap_interval([entry["accuracy"] for entry in scores])})
    if not rows:
        return
    print(format_table(rows, list(rows[0]), title=f"Settings {args.settings}: each variant with the default decision "
                                                  "policy, chosen-on and held-out splits"))
    print()
    for variant in VARIANTS:
        for model in args.models:
            chosen, held = (by_split[split].get(variant, {}).get(model, {}) for split in SPLITS)
            if not chosen:
                continue
            batch_norm = policy_of(model, default_policy)[3]
            policy_rows = []
            for calibration, rule, decoder in product(CALIBRATIONS, RULES, DECODERS):
                row = summary_row(f"{calibration}, {rule}, {decoder}",
                                  [score(record[batch_norm], calibration, rule, decoder) for record in chosen.values()])
                if held:
                    held_row = summary_row("", [score(record[batch_norm], calibration, rule, decoder)
                                                for record in held.values()])
                    row.update({f"held-out {key}": held_row[key] for key in ("mean ACC", "worst ACC", "mean F1", "ECE",
                                                                                   "ECE returned")})
                policy_rows.append(row)
            policy_rows.sort(key=lambda row: -row["mean ACC"])
            print(format_table(policy_rows[:15], list(policy_rows[0]),
                               title=f"{model} ({variant}, settings {args.settings}): the 15 best decision policies on "
                                     "the chosen-on split, best mean first, beside the held-out split"))
            print()
    per_cell = []
    for split in SPLITS:
        for variant, models in by_split[split].items():
            for model, cells_of in models.items():
                calibration, rule, decoder, batch_norm = policy_of(model, default_policy)
                for name, record in cells_of.items():
                    entry = score(record[batch_norm], calibration, rule, decoder)
                    per_cell.append({"split": split, "variant": variant, "model": model, "cell": name,
                                     "ACC": entry["accuracy"], "F1": entry["f1"], "ROC-AUC": entry["roc_auc"],
                                     "ECE": entry["ece"], "ECE returned": entry["ece_returned"],
                                     "threshold": entry["threshold"], "uncertain": entry["uncertain_share"],
                                     "target uncertain": entry["target_uncertain_share"],
                                     "target separated": entry["target_separated"],
                                     "seconds": record[batch_norm]["seconds"]})
    print(format_table(per_cell, list(per_cell[0]), title=f"Settings {args.settings}: every cell, default policy"))
    print()
    print(unsure_report(by_split, args.models, default_policy))
    print()


def unsure_report(by_split: dict, models: list[str], default_policy: dict) -> str:
    """Issue 38, part 5: the frames on which the members decide differently, against the test labels."""
    rows = []
    for model in models:
        for split in SPLITS:
            cells_of = by_split[split].get("new", {}).get(model, {})
            if not cells_of:
                continue
            calibration, rule, decoder, batch_norm = policy_of(model, default_policy)
            scores = [score(record[batch_norm], calibration, rule, decoder) for record in cells_of.values()]
            def mean_of(key):
                values = [entry[key] for entry in scores if entry[key] is not None]
                return float(np.mean(values)) if values else None
            accuracy = np.array([entry["accuracy"] for entry in scores])
            target_share = np.array([entry["target_uncertain_share"] for entry in scores])
            rows.append({"model, split": f"{model}, {split}", "cells": len(scores),
                         "frames uncertain": mean_of("uncertain_share"), "errors flagged": mean_of("errors_flagged"),
                         "ACC uncertain": mean_of("accuracy_uncertain"), "ACC certain": mean_of("accuracy_certain"),
                         "target uncertain": float(target_share.mean()),
                         "cells not separated": int(sum(not entry["target_separated"] for entry in scores)),
                         "corr(target uncertain, ACC)": float(np.corrcoef(target_share, accuracy)[0, 1])
                         if target_share.std() > 0 else None})
    return format_table(rows, list(rows[0]), title="Frames on which the members decide differently (default policy; "
                                                   "means over cells; 'target' reads no label)") if rows else ""


def policy_ranking(results: dict) -> list[dict]:
    """Every policy scored over every cell of every model of a group (plain, adaptation): what the defaults are chosen on."""
    rows = []
    for adapts in (False, True):
        models = [model for model in DEFAULTS_CHOSEN_ON
                  if model_spec(model_of(model)[0]).adapts_to_target == adapts and results.get("new", {}).get(model)]
        for calibration, rule, decoder in product(CALIBRATIONS, RULES, DECODERS):
            per_model = [[score(record["adabn"], calibration, rule, decoder) for record in results["new"][model].values()]
                         for model in models]
            if not per_model:
                continue
            row = summary_row(f"{'adaptation' if adapts else 'plain'}: {calibration}, {rule}, {decoder}",
                              [entry for scores in per_model for entry in scores])
            row["worst model mean"] = min(np.mean([entry["accuracy"] for entry in scores]) for scores in per_model)
            rows.append(row)
    return rows


def bootstrap_interval(values: list[float], resamples: int = 2000, seed: int = 0) -> str:
    """The 2.5-97.5% range of the mean over cells resampled with replacement (issue 38, part 1)."""
    values = np.asarray(values, dtype=float)
    means = values[np.random.default_rng(seed).integers(0, len(values), (resamples, len(values)))].mean(axis=1)
    low, high = np.quantile(means, [0.025, 0.975])
    return f"{low:.3f}-{high:.3f}"


def summary_row(name: str, scores: list[dict]) -> dict:
    accuracy = np.array([entry["accuracy"] for entry in scores])
    uncertainty = [entry["uncertainty_auc"] for entry in scores if entry.get("uncertainty_auc") is not None]
    return {"model / policy": name, "cells": len(scores), "mean ACC": accuracy.mean(), "worst ACC": accuracy.min(),
            "share >= 0.9": float((accuracy >= 0.9).mean()), "mean F1": np.mean([entry["f1"] for entry in scores]),
            "ROC-AUC": np.mean([entry["roc_auc"] for entry in scores if entry["roc_auc"] is not None]),
            "ECE": np.mean([entry["ece"] for entry in scores]),
            "ECE returned": np.mean([entry["ece_returned"] for entry in scores]),
            "unc. AUC": float(np.mean(uncertainty)) if uncertainty else None}


def old_policy(model: str) -> tuple:
    """The decision before this benchmark: raw outputs, 0.5, or target-prior for adaptation models."""
    return ("none", "target-prior" if model_spec(model_of(model)[0]).adapts_to_target else 0.5, "frame")


def report(args, default_policy: dict) -> None:
    results = load_results(results_root(args))
    rows = []
    for model in args.models:
        for variant, label in (("old", "old selection"), ("new", "new defaults")):
            cells_of = results.get(variant, {}).get(model, {})
            if not cells_of:
                continue
            if variant == "old":
                calibration, rule, decoder = old_policy(model)
                batch_norm = "adabn" if model_spec(model_of(model)[0]).adapts_to_target else "plain"
            else:
                calibration, rule, decoder, batch_norm = default_policy[model_spec(model_of(model)[0]).adapts_to_target]
            scores = [score(record[batch_norm], calibration, rule, decoder) for record in cells_of.values()]
            rows.append(summary_row(f"{model}: {label}", scores))
    print(format_table(rows, list(rows[0]), title="Unseen-look test demos, per cell pooled over frames; "
                                                 "old selection against new defaults"))
    print()
    policy_rows = []
    for model in args.models:
        cells_of = results.get("new", {}).get(model, {})
        if not cells_of:
            continue
        for calibration, rule, decoder, batch_norm in product(CALIBRATIONS, RULES,
                                                              ("frame", "filter"), ("plain", "adabn")):
            if batch_norm == "plain" and model_spec(model_of(model)[0]).adapts_to_target:
                continue
            scores = [score(record[batch_norm], calibration, rule, decoder) for record in cells_of.values()]
            row = summary_row(f"{model}: {calibration}, {rule}, {decoder}, {'AdaBN' if batch_norm == 'adabn' else 'no AdaBN'}",
                              scores)
            policy_rows.append(row)
    if policy_rows:
        print(format_table(policy_rows, list(policy_rows[0]), title="Decision policies on the new training (folds)"))
        print()
    ranking = policy_ranking(results)
    if ranking:
        ranking.sort(key=lambda row: -row["mean ACC"])
        print(format_table(ranking, list(ranking[0]), title="Policies with AdaBN over all cells of each group's models, "
                                                           "best mean first (the defaults are chosen here)"))
        print()
    variant_rows = []
    for variant in VARIANTS:
        if variant in ("new", "old"):
            continue
        for model, cells_of in results.get(variant, {}).items():
            baseline = results.get("new", {}).get(model, {})
            shared = [name for name in cells_of if name in baseline]
            calibration, rule, decoder, batch_norm = default_policy[model_spec(model_of(model)[0]).adapts_to_target]
            for label, source in ((variant, cells_of), ("new (same cells)", baseline)):
                scores = [score(source[name][batch_norm], calibration, rule, decoder) for name in shared]
                variant_rows.append(summary_row(f"{model}: {label}", scores))
    if variant_rows:
        print(format_table(variant_rows, list(variant_rows[0]), title="Training variants against the new defaults, "
                                                                     "on the cells both ran"))
        print()
    per_cell = []
    for model in args.models:
        for name, record in results.get("new", {}).get(model, {}).items():
            calibration, rule, decoder, batch_norm = default_policy[model_spec(model_of(model)[0]).adapts_to_target]
            entry = score(record[batch_norm], calibration, rule, decoder)
            per_cell.append({"model": model, "cell": name, "ACC": entry["accuracy"], "F1": entry["f1"],
                             "ROC-AUC": entry["roc_auc"], "ECE": entry["ece"], "threshold": entry["threshold"],
                             "seconds": record[batch_norm]["seconds"]})
    backbone_rows = []
    for name in (name for name in BACKBONE_MODELS if name in args.models):
        cells_of = results.get("new", {}).get(name, {})
        if cells_of:
            calibration, rule, decoder, batch_norm = default_policy[False]
            row = summary_row(next(iter(cells_of.values()))["plain"]["model"],
                              [score(record["plain"], calibration, rule, decoder) for record in cells_of.values()])
            row["test ms/img"] = 1000 * np.mean([record["plain"]["test_seconds_per_image"] for record in cells_of.values()])
            backbone_rows.append(row)
    if backbone_rows:
        print(format_table(backbone_rows, list(backbone_rows[0]), title="Backbone models (issues 11 and 22; each "
                                                                       "row names where its weights came from); the "
                                                                       "plain models' default policy"))
        print()
    if per_cell:
        print(format_table(per_cell, list(per_cell[0]), title="New defaults, every cell"))
    print()
    print(training_time(results))


def training_time(results: dict) -> str:
    """Training seconds of the stored runs (a plain model trained once serves both looks of a task and seed)."""
    parts = []
    for variant, models in results.items():
        seconds = 0.0
        for model, cells_of in models.items():
            trainings = {}
            for name, record in cells_of.items():
                key = name if model_spec(model_of(model)[0]).adapts_to_target else re.match(r".*-seed\d+", name).group(0)
                trainings[key] = record["adabn"]["seconds"]
            seconds += sum(trainings.values())
        parts.append(f"{variant} {seconds / 60:.0f} min")
    return "Training time of the stored runs (wall clock, 2 cores shared by up to two runs): " + ", ".join(parts)


# The defaults that fit() uses, as (calibration, threshold rule, decoder, BatchNorm statistics) for
# plain models (False) and domain-adaptation models (True); a target scene is given in every cell.
DEFAULT_POLICY = {adapts: (TrainConfig().calibration + ("+prior" if TrainConfig().target_calibration == "on" else ""),
                           auto_threshold(True), auto_decoder(True), "adabn")
                  for adapts in (False, True)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/bench-reliability")
    parser.add_argument("--models", nargs="+", default=list(MODELS))
    parser.add_argument("--variants", nargs="+", default=["new", "old"], choices=list(VARIANTS))
    parser.add_argument("--tasks", nargs="+", help="only these tasks")
    parser.add_argument("--looks", nargs="+", choices=("unseen", "random"), help="only these looks")
    parser.add_argument("--seeds", nargs="+", type=int, help="only these seeds")
    parser.add_argument("--settings", default="quick", choices=list(SETTINGS),
                        help="quick: 64 px, up to 15 epochs (issue 8); demo: make demo's 96 px, up to 40 epochs")
    parser.add_argument("--splits", nargs="+", default=["chosen-on"], choices=SPLITS,
                        help="chosen-on: the cells defaults are chosen on; held-out: tasks that never choose anything")
    parser.add_argument("--old-for-all", action="store_true", help="the old selection for every model")
    parser.add_argument("--report-only", action="store_true")
    parser.add_argument("--no-report", action="store_true", help="train and store only")
    parser.add_argument("--paired-only", action="store_true", help="report only each variant against new")
    args = parser.parse_args()
    if not args.report_only:
        run(args)
    if args.no_report:
        return
    if args.settings == "quick" and not args.paired_only:
        report(args, DEFAULT_POLICY)
    if not args.paired_only:
        split_report(args, DEFAULT_POLICY)
    paired_report(args, DEFAULT_POLICY)


if __name__ == "__main__":
    main()
