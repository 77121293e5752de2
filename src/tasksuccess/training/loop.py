"""`fit`: demonstrations in, a trained `SuccessClassifier` out. One loop for every model.

Three steps: prepare the data (frames, folds, target frames), train the fold
networks side by side epoch by epoch and select the epoch on their pooled
held-out predictions, then finish the shipped model (its members, BatchNorm
statistics, calibration, temporal filter and thresholds).
"""

from __future__ import annotations

import copy
import random
import sys
import time
import warnings
from dataclasses import dataclass, field, fields
from functools import partial
from pathlib import Path

import numpy as np
import torch
from torch import nn

from tasksuccess.decision.calibration import fit_calibration, log_loss, sigmoid, success_logits
from tasksuccess.decision.decoders import fit_decoders
from tasksuccess.decision.threshold_rules import rules_needing_target
from tasksuccess.demos.demo import Demo
from tasksuccess.demos.formats import demo_format
from tasksuccess.demos.lazy import in_memory
from tasksuccess.core.errors import ConfigError, DataError, DataWarning
from tasksuccess.core.hardware import autocast, resolve_device, resolve_precision, resolve_threads, torch_threads
from tasksuccess.core.metrics import roc_auc
from tasksuccess.persistence.model_checks import non_finite_weight
from tasksuccess.models.backbone import BackboneConfig
from tasksuccess.models.cameras import ALL_CAMERAS
from tasksuccess.models.network import image_network
from tasksuccess.models.pretrained_trunk import load_pretrained_trunks
from tasksuccess.models.registry import ModelConfig, model_spec
from tasksuccess.core.preprocessing import Preprocessing
from tasksuccess.core.progress import progress_bar
from tasksuccess.scoring.classifier import SuccessClassifier
from tasksuccess.training.adapt import (choose_thresholds, set_target_batch_norm, shift_calibration_to_target,
                                        warn_if_few_target_frames)
from tasksuccess.training.backbone_features import FeatureCache, backbone_features
from tasksuccess.training.batch_norm import adaptable_batch_norm, recalibrate_batch_norm
from tasksuccess.training.bf16_check import bf16_check
from tasksuccess.training.config import TrainConfig
from tasksuccess.training.defaults import DECODER_BY_EVIDENCE, auto_decoder
from tasksuccess.training.embedder import reuse_embedder
from tasksuccess.training.folds import Split, make_folds
from tasksuccess.training.frames import (FrameSet, check_each_labelled, check_labelled, epoch_batches,
                                         quantisation_sample, split_validation)
from tasksuccess.training.memory import check_training_memory, describe_memory, training_memory
from tasksuccess.training.objectives import Stage, objective_class
from tasksuccess.training.samplers import FeatureSampler, FrameSampler, TargetSampler, WindowSampler, frame_embeddings
from tasksuccess.training.weight_average import WeightAverage
from tasksuccess.core.training_record import TrainingRecord

VALIDATION_BATCH_SIZE = 64


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)


def summarise_demos(demos: list[Demo]) -> dict:
    """What the model was trained on, for model.json: enough to tell data sets apart."""
    labels = [demo.success for demo in demos if demo.labelled]
    return {
        "demos": len(demos),
        "frames": int(sum(len(demo) for demo in demos)),
        "success_fraction": float(np.concatenate(labels).mean()) if labels else None,
        "tasks": sorted({demo.task for demo in demos if demo.task}),
        "conditions": sorted({demo.condition for demo in demos if demo.condition}),
        "names": [demo.name for demo in demos],
        "frame_sizes": sorted({f"{demo.frames.shape[2]}x{demo.frames.shape[1]}" for demo in demos}),
        "cameras": sorted({demo.camera for demo in demos}),  # the main camera each demo was read with
        "reading": next((demo.metadata["reading"] for demo in demos if "reading" in demo.metadata), None),
    }


@dataclass
class Prepared:
    """Step 1's output: everything the epoch loop reads."""

    frames: FrameSet  # the labelled training frames
    validation_frames: FrameSet  # frames the splits' validation indices point into
    splits: list[Split]
    target_frames: FrameSet | None
    summary: dict
    feature_cache: FeatureCache | None = None
    features: dict = field(default_factory=dict)  # (frame set, backbone) -> a frozen backbone's features of its frames


@dataclass
class FoldRun:
    """One network in training, with the split it trains and validates on."""

    split: Split
    network: nn.Module
    objective: object
    generator: torch.Generator
    average: WeightAverage | None
    best_state: dict | None = None
    best_logits: np.ndarray | None = None  # held-out class logits at the selected epoch
    training_sampler: FrameSampler | WindowSampler | None = None  # the current stage's
    validation_sampler: FrameSampler | WindowSampler | None = None
    trunk_weights: dict | None = None  # where a pretrained trunk's starting weights came from

    @property
    def evaluated(self) -> nn.Module:
        """The network that validation, selection and shipping use (the weight average when on)."""
        return self.average.averaged if self.average is not None else self.network


def use_stage_samplers(run: FoldRun, stage: Stage, data: Prepared, config: TrainConfig, device: torch.device) -> None:
    """Give the run the samplers of this stage's samples: frames, a frozen backbone's features, or windows of its
    frozen embedder's embeddings."""
    if stage.samples == "frame":
        run.training_sampler = FrameSampler(data.frames, device, config.augmentation)
        run.validation_sampler = FrameSampler(data.validation_frames, device)
        return
    if stage.samples == "features":
        samplers = []
        for frames in (data.frames, data.validation_frames):
            key = (id(frames), id(run.network.backbone))  # frozen members share one backbone: computed once
            if key not in data.features:
                data.features[key] = backbone_features(run.network, frames.images, device, data.feature_cache,
                                                       config.progress)
            samplers.append(FeatureSampler(frames, data.features[key], device))
        run.training_sampler, run.validation_sampler = samplers
        return
    window = run.objective.options.window
    embeddings = frame_embeddings(run.evaluated, data.frames, device)
    run.training_sampler = WindowSampler(data.frames, embeddings, window, device, readable=run.split.train_indices,
                                         rewind=config.rewind)
    if data.validation_frames is not data.frames:
        embeddings = frame_embeddings(run.evaluated, data.validation_frames, device)
    run.validation_sampler = WindowSampler(data.validation_frames, embeddings, window, device)


def validate(run: FoldRun) -> dict:
    """Held-out class logits and the objective's supervised loss (the old early-stopping score)."""
    network, objective = run.evaluated, run.objective
    network.eval()
    total_loss, logits = 0.0, []
    indices = torch.as_tensor(run.split.validation_indices, dtype=torch.int64)
    with torch.inference_mode():
        for chunk in indices.split(VALIDATION_BATCH_SIZE):
            batch = run.validation_sampler.batch(chunk)
            with objective.autocast():
                outputs = objective.forward(batch, network)
            loss, _ = objective.supervised_loss(outputs, batch)
            total_loss += loss.item() * len(chunk)
            logits.append(outputs["logits"].float().cpu())
    return {"logits": torch.cat(logits).numpy().astype(np.float64), "loss": total_loss / len(indices)}


def train_one_epoch(run: FoldRun, target: TargetSampler | None, config: TrainConfig, training_fraction_at) -> tuple[dict[str, float], int]:
    """One pass over a run's training frames (or windows); returns the mean of each logged loss and the inputs passed.

    Each source batch is paired with as many target frames drawn at random, for
    the objectives that adapt; `training_fraction_at(fraction of this epoch)` is the
    fraction of training done that schedules (DANN's lambda) follow.
    """
    objective, generator, sampler = run.objective, run.generator, run.training_sampler
    run.network.train()
    sums: dict[str, float] = {}
    passes = 0
    batches = epoch_batches(sampler.frames.labels, run.split.train_indices, config.batch_size, generator,
                            config.class_balance == "sample")
    for number, indices in enumerate(batches):
        batch = sampler.training_batch(indices, generator)
        target_batch = target.draw(len(indices), generator) if target is not None and objective.reads_target else None
        logs = objective.train_step(batch, target_batch, training_fraction=training_fraction_at(number / len(batches)))
        if run.average is not None:
            run.average.update()
        passes += len(indices) + (0 if target_batch is None else len(target_batch.images))
        for key, value in logs.items():
            sums[key] = sums.get(key, 0.0) + value
    return {key: value / len(batches) for key, value in sums.items()}, passes


# ---- step 1: prepare the data --------------------------------------------------------------------


def prepare(train: list[Demo], extra: list[Demo], target: list[Demo] | None, target_validation: list[Demo] | None,
            config: TrainConfig, preprocessing: Preprocessing, cameras: list[str] | None = None) -> Prepared:
    """The training frames are the demos' then the extra episodes' (which have no timing target); the extra
    episodes are held out like demos, so everything chosen on held-out frames sees them too."""
    episodes = [*train, *extra]
    frames = FrameSet.from_demos(episodes, preprocessing, cameras=cameras,
                                 has_timing=[True] * len(train) + [False] * len(extra))
    validation_frames = frames
    if target_validation:
        validation_frames = FrameSet.from_demos(target_validation, preprocessing, cameras=cameras)
        splits = [Split(np.arange(len(frames)), np.arange(len(validation_frames)),
                        tuple(demo.name for demo in target_validation), ())]
        summary = {"mode": "labelled target-validation demos"}
    elif config.validation == "folds" and len(train) >= 2:
        splits = make_folds(train, config.folds, config.seed, extra)
        summary = {"mode": "out-of-fold over demos"}
    else:
        train_indices, validation_indices, holdout = split_validation(episodes, config.validation_fraction, config.seed)
        held = tuple(sorted({int(index) for index in frames.demo_index[validation_indices]}))
        splits = [Split(train_indices, validation_indices, tuple(holdout.get("demos", [""])), held)]
        summary = {"mode": "held-out " + holdout["mode"]}
    for split in splits:
        if len(split.validation_indices) == 0:
            raise DataError(f"{len(frames)} training frames in {len(episodes)} demos leave none to validate on; "
                            "give at least 2 frames of each class, or 2 demos")
        counts = torch.bincount(frames.labels[split.train_indices], minlength=2)
        if (counts == 0).any():
            raise DataError(f"holding out {', '.join(split.held_out) or 'validation frames'} leaves training frames "
                            "of one class only; add demos")
    summary["folds"] = [{"held_out": list(split.held_out),
                         "trained_on": sorted({episodes[int(i)].name for i in frames.demo_index[split.train_indices]}),
                         "train_frames": len(split.train_indices), "validation_frames": len(split.validation_indices)}
                        for split in splits]
    target_frames = FrameSet.from_demos(target, preprocessing, labelled=False, cameras=cameras) if target else None
    return Prepared(frames, validation_frames, splits, target_frames, summary)


# ---- step 2: the epoch loop ----------------------------------------------------------------------


def trained_state(network: nn.Module) -> dict:
    """A copy of the weights training can change (a frozen backbone's never change, and are large)."""
    frozen = getattr(network, "frozen", False)
    return {key: value.detach().clone() for key, value in network.state_dict().items()
            if not (frozen and key.startswith("backbone."))}


def selection_score(runs: list[FoldRun], results: list[dict], labels: np.ndarray, config: TrainConfig) -> dict:
    """The score epochs are chosen on, lower is better, with what else validation measured.

    Folds: log-loss of the pooled held-out predictions after calibration, so the
    choice rewards ranking and separation, not one demo's confidence. Holdout:
    the objective's supervised loss on the held-out demos, as before folds.
    """
    pooled = success_logits(np.concatenate([result["logits"] for result in results]))
    raw = sigmoid(pooled)
    record = {"val_loss": float(np.average([result["loss"] for result in results],
                                           weights=[len(run.split.validation_indices) for run in runs])),
              "val_accuracy": float(((raw >= 0.5) == labels).mean())}
    if not np.isfinite(pooled).all():  # diverged: no epoch like this may be chosen
        return {**record, "val_log_loss": float("nan"), "score": float("nan")}
    if labels.any() and not labels.all():
        calibration = fit_calibration(pooled, labels, config.calibration)
        record["val_log_loss"] = log_loss(labels, calibration.probability(pooled))
        record["val_roc_auc"] = roc_auc(labels, raw)
    else:
        record["val_log_loss"] = log_loss(labels, raw)
    record["score"] = record["val_log_loss"] if config.validation == "folds" and len(runs) > 1 else record["val_loss"]
    return record


def make_run(spec, config: TrainConfig, model_config, split: Split, frames: FrameSet, device, dtype, seed: int,
             embedder_state: dict | None = None, backbone: nn.Module | None = None) -> FoldRun:
    torch.manual_seed(seed)
    class_weights = None
    if config.class_balance == "weight":  # the rarer class of this run's training frames weighs more
        counts = torch.bincount(frames.labels[split.train_indices], minlength=2).float()
        class_weights = (counts.sum() / (2 * counts)).to(device)
    network = spec.build(model_config)
    trunk_weights = load_pretrained_trunks(network)
    if embedder_state is not None:
        network.frame_network.load_state_dict(embedder_state)
    if backbone is not None:  # frozen, every run reads the same one; fine-tuned, each trains its own copy
        network.use_backbone(backbone if network.frozen else copy.deepcopy(backbone))
    network = network.to(device).to(memory_format=torch.channels_last)
    objective = objective_class(spec.objective)(network, config, model_config, class_weights, partial(autocast, device, dtype))
    average = WeightAverage(network, config.ema_decay) if config.ema_decay > 0 else None
    return FoldRun(split, network, objective, torch.Generator().manual_seed(seed), average, trunk_weights=trunk_weights)


def train_runs(runs: list[FoldRun], data: Prepared, config: TrainConfig, device: torch.device, label: str,
               epoch_budget: dict[str, int] | None = None, skip: tuple[str, ...] = ()) -> tuple[list[dict], dict[str, int], int]:
    """Train runs side by side; with validation, select each stage's epoch on their pooled held-out score.

    Returns the per-epoch history, the selected epoch of each stage and the inputs passed.
    `epoch_budget` (stage -> epochs) trains that many epochs without validation (retraining);
    stages named in `skip` are done already (an embedder from a trained classifier).
    """
    stages = [stage for stage in runs[0].objective.stages if stage.name not in skip]
    consistency = getattr(runs[0].objective.options, "target_consistency", 0) > 0
    target = (TargetSampler(data.target_frames, device, config.augmentation, second_view=consistency)
              if data.target_frames is not None else None)
    validating = epoch_budget is None
    labels = (np.concatenate([data.validation_frames.labels[run.split.validation_indices].numpy() for run in runs]) == 1
              if validating else None)
    history, best_epochs, image_passes = [], {}, 0
    for stage in stages:
        for run in runs:
            run.objective.begin_stage(stage)
            if run.average is not None:
                run.average.restart()
            use_stage_samplers(run, stage, data, config, device)
        options = runs[0].objective.options
        schedule_epochs = getattr(options if hasattr(options, stage.epochs_option) else config, stage.epochs_option)
        epochs = epoch_budget[stage.name] if epoch_budget else schedule_epochs
        selects = validating and stage.selects_on_validation
        best_score, stale = float("inf"), 0
        name = label if len(stages) == 1 else f"{label} ({stage.name})"
        progress = progress_bar(range(1, epochs + 1), desc=f"training {name}", unit="epoch", enabled=config.progress)
        for epoch in progress:
            logs: dict[str, list[float]] = {}
            for run in runs:
                run_logs, passes = train_one_epoch(run, target, config,
                                                   training_fraction_at=lambda fraction: min(1.0, (epoch - 1 + fraction) / schedule_epochs))
                image_passes += passes
                for key, value in run_logs.items():
                    logs.setdefault(key, []).append(value)
            record = {"stage": stage.name, "epoch": epoch, **{key: float(np.mean(values)) for key, values in logs.items()}}
            validated = validating and (epoch % config.validate_every == 0 or epoch == epochs)
            if validated:
                results = []
                for run in runs:
                    if data.target_frames is not None and run.objective.reads_target:
                        # Training normalises source and target frames apart, so BatchNorm's running averages
                        # mix two domains no frame ever saw together: set them from the validation domain first.
                        source = data.validation_frames is data.frames
                        statistics = ((data.frames.images, run.split.train_indices) if source
                                      else (data.target_frames.images, np.arange(len(data.target_frames))))
                        recalibrate_batch_norm(run.evaluated, *statistics, device, run.objective.autocast)
                    results.append(validate(run))
                record.update(selection_score(runs, results, labels, config))
            history.append(record)
            improved = validated and record["score"] < best_score - 1e-6
            if improved or not selects:
                best_score, best_epochs[stage.name] = record.get("score", float("nan")), epoch
                for run, result in zip(runs, results if validated else [None] * len(runs)):
                    run.best_state = trained_state(run.evaluated)
                    run.best_logits = None if result is None else result["logits"]
            stale = 0 if improved else stale + 1
            progress.set_postfix({key: f"{value:.3f}" for key, value in record.items() if isinstance(value, float)})
            if selects and stale >= config.patience:
                break
        if any(run.best_state is None or non_finite_weight(run.best_state) for run in runs):
            raise ConfigError(f"training {name} diverged: the held-out predictions or the weights were not finite; "
                              "lower the learning rate (nothing was saved)")
        for run in runs:
            run.network.load_state_dict(run.best_state, strict=not getattr(run.network, "frozen", False))
            if run.average is not None:
                run.average.restart()
    return history, best_epochs, image_passes


# ---- step 3: after training ----------------------------------------------------------------------


def held_out_predictions(runs: list[FoldRun], data: Prepared) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pooled held-out success logits, their labels and the demo each frame belongs to."""
    logits, labels, demos = [], [], []
    for run in runs:
        indices = run.split.validation_indices
        logits.append(success_logits(run.best_logits))
        labels.append(data.validation_frames.labels[indices].numpy() == 1)
        demos.append(data.validation_frames.demo_index[indices].numpy())
    return np.concatenate(logits), np.concatenate(labels), np.concatenate(demos)


def fit(
    model_name: str,
    train: list[Demo],
    *,
    extra: list[Demo] | None = None,
    target: list[Demo] | None = None,
    target_validation: list[Demo] | None = None,
    config: TrainConfig | None = None,
    model_config: ModelConfig | None = None,
    embedder: str | Path | SuccessClassifier | None = None,
    **options,
) -> SuccessClassifier:
    """Train `model_name` on labelled demos; keyword options are `TrainConfig` fields or the model's own
    options (its config's fields: `image_size`, `width`, ...).

    By default one network per fold of the demos trains on the others, the epoch
    is chosen on their pooled out-of-fold predictions, and the fold networks ship
    as an ensemble, with calibration and thresholds fitted on those predictions.
    `target` demos (labels dropped before anything sees them) give domain
    adaptation models their target frames and every model its BatchNorm
    statistics and target-prior threshold. Only when `target_validation`
    (labelled target-domain demos) is passed explicitly does it replace the
    out-of-fold validation; all source demos then train.

    `extra` episodes are labelled ones that are no expert demos (a policy's rollouts,
    which may never succeed, or succeed and fail again): they train and are held out
    by the folds like demos, with their own labels, but teach no timing, since how far
    into an expert's demo a frame lies means nothing in a rollout.

    Sequence models train their FCN embedder first, on each fold's training demos;
    `embedder` (a saved fcn / t-fcn folder or classifier) reuses a trained one instead.
    """
    spec = model_spec(model_name)
    config, model_config, embedder_state, embedder_record = resolve_options(spec, config, model_config, embedder, options)
    spec.check_target(model_config, bool(target))
    config.check_for_model(spec)
    if config.threshold_rule in rules_needing_target() and not target:
        raise ConfigError(f"threshold_rule={config.threshold_rule} needs target demos; pass target=... (--target DIR) "
                          "or a number")
    preprocessing = Preprocessing(model_config.image_size)
    memory = training_memory({"training": train, "extra": extra, "target": target, "target-validation": target_validation},
                             preprocessing.image_size, len(model_config.camera_names() or [None]))
    check_training_memory(memory)
    if config.progress:
        print(describe_memory(memory), file=sys.stderr)
    train, extra, target, target_validation = checked_demos(train, extra, target, target_validation, preprocessing,
                                                            model_config)

    seed_everything(config.seed)
    device = resolve_device(config.device)
    dtype = resolve_precision(config.precision, device)
    threads = resolve_threads(config.threads)
    with torch_threads(threads):
        data = prepare(train, extra, target, target_validation, config, preprocessing, model_config.camera_names())  # 1
        trained = train_members(spec, config, model_config, data, device, dtype, embedder_state)  # step 2
        classifier = assemble_classifier(spec, config, model_config, preprocessing, trained, data, train, extra,
                                         target)  # step 3
    classifier.training.update(memory=memory, threads=threads or torch.get_num_threads(),
                               **({"embedder": embedder_record} if embedder_record else {}))
    return classifier


def resolve_options(spec, config: TrainConfig | None, model_config: ModelConfig | None, embedder,
                    options: dict) -> tuple[TrainConfig, ModelConfig, dict | None, dict | None]:
    """The training and model configs from fit's keyword options (each name belongs to one of them), and a reused
    embedder's weights and record (a model that reads windows trains its own embedder unless given one)."""
    training_options = {key: value for key, value in options.items() if key in TrainConfig.field_names()}
    model_options = {key: value for key, value in options.items() if key not in training_options}
    unknown = sorted(set(model_options) - {item.name for item in fields(spec.config)})
    if unknown:
        raise ConfigError(f"unknown option(s) {', '.join(unknown)} for {spec.name}; training options: "
                          f"{', '.join(sorted(TrainConfig.field_names()))}; {spec.name} options: "
                          f"{', '.join(item.name for item in fields(spec.config))}")
    config = TrainConfig.from_options(**{**spec.training_defaults, **(config.to_dict() if config else {}),
                                         **training_options})
    model_options = {**(model_config.to_dict() if model_config else {}), **model_options}
    embedder_state, embedder_record = None, None
    if spec.config.has_embedder:
        embedder_record = {"source": "trained in this fit, on each fold's training demos"}
    if embedder is not None:
        if not spec.config.has_embedder:
            raise ConfigError(f"{spec.name} reads single frames and takes no embedder; sequence models do")
        embedder_state, fixed, embedder_record = reuse_embedder(embedder, model_options)
        model_options.update(fixed)
    return config, spec.make_config(**model_options), embedder_state, embedder_record


def warn_if_every_camera_is_one(model_config: ModelConfig, train: list[Demo]) -> None:
    """cameras="all" on demos read with one camera of a format that holds several learns from that one alone."""
    reading = next((demo.metadata["reading"] for demo in train if "reading" in demo.metadata), None)
    if getattr(model_config, "cameras", None) != ALL_CAMERAS or reading is None or any(demo.views for demo in train):
        return
    if demo_format(reading["format"]).reads_every_camera and reading["options"].get("camera") != ALL_CAMERAS:
        warnings.warn(f"cameras='all', but the training demos were read with one camera "
                      f"({', '.join(sorted({demo.camera for demo in train}))}) of the {reading['format']} data; read "
                      f"them with camera='all' (--camera all) to learn from every camera", DataWarning, stacklevel=4)


def checked_demos(train: list[Demo], extra: list[Demo] | None, target: list[Demo] | None,
                  target_validation: list[Demo] | None, preprocessing: Preprocessing, model_config: ModelConfig):
    """The demos in memory at the training size, labels checked where they are needed and dropped where they are
    not to be read (target demos). Extra episodes need labels each, not both classes (a rollout may never succeed)."""
    train = in_memory(train, preprocessing.image_size)
    check_labelled(train, "training")
    extra = in_memory(extra or [], preprocessing.image_size)
    check_each_labelled(extra, "extra episode")
    warn_if_every_camera_is_one(model_config, train)
    model_config.resolve_cameras(train)
    if target_validation:
        target_validation = in_memory(target_validation, preprocessing.image_size)
        check_labelled(target_validation, "target-validation")
    if target:
        target = [demo.without_labels() for demo in in_memory(target, preprocessing.image_size)]
        warn_if_few_target_frames(target)
    return train, extra, target or None, target_validation or None


@dataclass
class Trained:
    """Step 2's output: the fold runs (their held-out predictions choose everything after) and the members to ship."""

    runs: list[FoldRun]
    members: list[nn.Module]
    history: list[dict]
    best_epochs: dict[str, int]
    image_passes: int
    seconds: float
    device: str
    precision: str  # what training computed in: "fp32" or "bf16"
    backbone: dict | None  # model.json's training.backbone, for a model on a shared pretrained backbone


def train_members(spec, config: TrainConfig, model_config: ModelConfig, data: Prepared, device, dtype,
                  embedder_state: dict | None) -> Trained:
    """The fold networks side by side, and the members retrained on every demo when the ensemble is not the folds."""
    backbone, backbone_record = model_config.shared_backbone()
    if backbone is not None and model_config.frozen and config.feature_cache:
        data.feature_cache = FeatureCache(config.feature_cache, backbone)
    started = time.perf_counter()
    skip = ("embedder",) if embedder_state is not None else ()

    def runs_of(splits: list[Split], first_seed: int) -> list[FoldRun]:
        return [make_run(spec, config, model_config, split, data.frames, device, dtype, first_seed + index,
                         embedder_state, backbone) for index, split in enumerate(splits)]

    runs = runs_of(data.splits, config.seed)
    history, best_epochs, image_passes = train_runs(runs, data, config, device, spec.name, skip=skip)
    members = [run.evaluated for run in runs]
    if config.ensemble != "folds":
        everything = Split(np.arange(len(data.frames)), np.zeros(0, dtype=np.int64), (), ())
        retrained = runs_of([everything] * config.ensemble, config.seed + 1000)
        _, _, passes = train_runs(retrained, data, config, device, f"{spec.name} on all demos", epoch_budget=best_epochs,
                                  skip=skip)
        image_passes += passes
        members = [run.evaluated for run in retrained]
    summary = _backbone_summary(model_config, backbone_record, data) if backbone is not None else None
    return Trained(runs, members, history, best_epochs, image_passes, time.perf_counter() - started, str(device),
                   "bf16" if dtype == torch.bfloat16 else "fp32", summary)


def assemble_classifier(spec, config: TrainConfig, model_config: ModelConfig, preprocessing: Preprocessing,
                        trained: Trained, data: Prepared, train: list[Demo], extra: list[Demo],
                        target: list[Demo] | None) -> SuccessClassifier:
    """The shipped classifier: members, calibration, BatchNorm statistics, fitted decoder states and thresholds, and
    its record.

    The decoders are fitted on every labelled episode, extra ones too (the filter's switching counts then see a
    rollout's success -> failure switches, which expert demos never have); the target prior stays the expert demos'
    own."""
    runs, members = trained.runs, trained.members
    logits, labels, demo_of_frame = held_out_predictions(runs, data)
    calibration = fit_calibration(logits, labels, config.calibration)
    classifier = SuccessClassifier(members, spec.name, preprocessing, model_config=model_config,
                                   calibration=calibration,
                                   decoder_states=fit_decoders([demo.success for demo in [*train, *extra]]),
                                   decoder=(auto_decoder(bool(target)) if config.decoder in ("auto", DECODER_BY_EVIDENCE)
                                            else config.decoder),
                                   device=trained.device, precision=config.precision,
                                   quantisation_frames=quantisation_sample(data.frames, data.target_frames, config.seed))
    target_statistics = (target is not None and (spec.adapts_to_target or config.target_batch_norm != "off")
                         and bool(adaptable_batch_norm(image_network(members[0]))))
    if target_statistics:
        set_target_batch_norm(classifier, target, config.precision)
    if target and config.target_calibration == "on":
        shift_calibration_to_target(classifier, target, float(np.concatenate([demo.success for demo in train]).mean()))
    class_counts = torch.bincount(data.frames.labels, minlength=2)
    frozen_backbone = trained.backbone is not None and model_config.frozen
    classifier.training = TrainingRecord.from_dict({  # in the order model.json has always had its keys
        "config": config.to_dict(),
        "device": trained.device,
        "precision": trained.precision,
        "seconds": trained.seconds,
        "image_passes": trained.image_passes,
        "time_per_image": trained.seconds / max(trained.image_passes, 1),
        "epochs_run": len(trained.history),
        "best_epoch": trained.best_epochs.get(runs[0].objective.stages[-1].name),
        "best_epochs": trained.best_epochs,
        "selection": "pooled out-of-fold log-loss after calibration" if len(runs) > 1 else "held-out supervised loss",
        "members": len(members),
        **({"backbone": trained.backbone} if trained.backbone is not None else {}),
        **({"trunk_weights": runs[0].trunk_weights} if runs[0].trunk_weights else {}),
        "validation": data.summary,
        "out_of_fold": _held_out_summary(logits, labels, demo_of_frame, calibration),
        "calibration": classifier.calibration.to_dict(),
        "batch_norm_statistics": ("target frames (AdaBN)" if target_statistics else "the frozen backbone's own"
                                  if frozen_backbone else "running averages in training"),
        "class_counts": {"non_success": int(class_counts[0]), "success": int(class_counts[1])},
        "data": summarise_demos(train),
        "extra_data": summarise_demos(extra) if extra else None,
        "target_data": summarise_demos(target) if target else None,
        "history": trained.history,
    })
    choose_thresholds(classifier, config.threshold_rule, target)
    classifier.training.bf16_check = bf16_check(classifier, train)
    return classifier


def _backbone_summary(model_config: BackboneConfig, weights: dict, data: Prepared) -> dict:
    """Where the backbone's weights came from, and how its features were had (model.json's training.backbone)."""
    summary = {"name": model_config.backbone, "weights": weights, "finetune": model_config.finetune}
    if model_config.frozen:
        summary["features"] = "computed once per frame, no augmentation (frozen backbone)"
        if data.feature_cache is not None:
            summary["feature_cache"] = {"folder": str(data.feature_cache.folder), "hits": data.feature_cache.hits,
                                        "computed": data.feature_cache.computed}
    return summary


def _held_out_summary(logits: np.ndarray, labels: np.ndarray, demo_of_frame: np.ndarray, calibration) -> dict:
    """How well the held-out frames were predicted, and the predictions themselves (thresholds are chosen on them)."""
    raw = sigmoid(logits)
    calibrated = calibration.probability(logits)
    both = labels.any() and not labels.all()
    return {
        "frames": int(labels.size),
        "success_fraction": float(labels.mean()),
        "roc_auc": roc_auc(labels, raw) if both else None,
        "log_loss_raw": log_loss(labels, raw),
        "log_loss_calibrated": log_loss(labels, calibrated),
        "logits": logits,
        "labels": labels,
        "demos": demo_of_frame,
    }
