"""`fit`: demonstrations in, a trained `SuccessClassifier` out. One loop for every model."""

from __future__ import annotations

import copy
import random
import time
from functools import partial

import numpy as np
import torch
from tqdm.auto import tqdm

from tasksuccess.classifier import SuccessClassifier
from tasksuccess.demos.demo import Demo
from tasksuccess.errors import ConfigError, DataError
from tasksuccess.models.registry import build_network, model_spec
from tasksuccess.preprocessing import Preprocessing
from tasksuccess.training.augmentation import augment
from tasksuccess.training.batch_norm import recalibrate_batch_norm
from tasksuccess.training.config import TrainConfig
from tasksuccess.training.frames import FrameSet, check_labelled, epoch_batches, split_validation
from tasksuccess.training.hardware import autocast, resolve_device, resolve_precision
from tasksuccess.training.objectives import OBJECTIVES, Batch
from tasksuccess.training.threshold import choose_threshold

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
    }


def make_batch(frames: FrameSet, indices: torch.Tensor, device: torch.device) -> Batch:
    return Batch(
        images=Preprocessing.scale(frames.images[indices]).to(device),
        labels=frames.labels[indices].to(device),
        progress=frames.progress[indices].to(device),
    )


def validate(objective, frames: FrameSet, indices: np.ndarray, device: torch.device) -> dict[str, float]:
    """Validation loss (the objective's supervised loss) and accuracy/F1 at threshold 0.5."""
    objective.network.eval()
    total_loss, probabilities = 0.0, []
    indices = torch.as_tensor(indices, dtype=torch.int64)
    with torch.inference_mode():
        for chunk in indices.split(VALIDATION_BATCH_SIZE):
            batch = make_batch(frames, chunk, device)
            with objective.autocast():
                outputs = objective.network(batch.images)
            loss, _ = objective.supervised_loss(outputs, batch)
            total_loss += loss.item() * len(chunk)
            probabilities.append(torch.softmax(outputs["logits"].float(), dim=1)[:, 1].cpu())
    predicted = torch.cat(probabilities).numpy() >= 0.5
    truth = frames.labels[indices].numpy() == 1
    true_positives = int((predicted & truth).sum())
    f1_denominator = int(predicted.sum() + truth.sum())
    return {
        "val_loss": total_loss / len(indices),
        "val_accuracy": float((predicted == truth).mean()),
        "val_f1": 2 * true_positives / f1_denominator if f1_denominator else 0.0,
    }


def train_one_epoch(
    objective, frames: FrameSet, train_indices: np.ndarray, target_frames: FrameSet | None, config: TrainConfig,
    generator: torch.Generator, device: torch.device, progress_at,
) -> tuple[dict[str, float], int]:
    """One pass over the training frames; returns the mean of each logged loss and the images passed.

    Each source batch is paired with as many target frames drawn at random, for
    the objectives that adapt; `progress_at(fraction of this epoch)` is the
    training progress that schedules (DANN's lambda) follow.
    """
    objective.network.train()
    sums: dict[str, float] = {}
    image_passes = 0
    batches = epoch_batches(frames.labels, train_indices, config.batch_size, generator, config.class_balance == "sample")
    for number, indices in enumerate(batches):
        batch = make_batch(frames, indices, device)
        if config.augment:
            batch.images = augment(batch.images, generator)
        target_images = None
        if target_frames is not None:
            chosen = torch.randint(len(target_frames), (len(indices),), generator=generator)
            target_images = Preprocessing.scale(target_frames.images[chosen]).to(device)
            if config.augment:
                target_images = augment(target_images, generator)
        logs = objective.train_step(batch, target_images, progress=progress_at(number / len(batches)))
        image_passes += len(indices) + (0 if target_images is None else len(target_images))
        for key, value in logs.items():
            sums[key] = sums.get(key, 0.0) + value
    return {key: value / len(batches) for key, value in sums.items()}, image_passes


def fit(
    model_name: str,
    train: list[Demo],
    *,
    target: list[Demo] | None = None,
    target_validation: list[Demo] | None = None,
    config: TrainConfig | None = None,
    **options,
) -> SuccessClassifier:
    """Train `model_name` on labelled demos; keyword options are `TrainConfig` fields.

    A validation set is held out of `train` (whole demos when there are 5 or more);
    training stops when its loss has not improved for `patience` epochs, and the
    weights of the best epoch are restored. Domain-adaptation models also read
    `target` demos, whose labels are dropped before anything sees them. Only when
    `target_validation` (labelled target-domain demos) is passed explicitly does it
    replace the source validation set for early stopping; all source demos then train.
    """
    config = TrainConfig.from_options(**{**(config.to_dict() if config else {}), **options})
    spec = model_spec(model_name)
    train = list(train)
    check_labelled(train, "training")
    if spec.needs_target and not target:
        raise ConfigError(f"{model_name} adapts to a target domain: pass unlabelled target demos (target=... / --target DIR)")
    if target and not spec.needs_target:
        raise ConfigError(f"{model_name} does not use target demos; choose a domain-adaptation model or drop --target")
    if config.threshold == "target-prior" and not target:
        raise ConfigError("threshold=target-prior needs target demos; pass target=... (--target DIR) or a number")
    if target_validation:
        check_labelled(target_validation, "target-validation")

    seed_everything(config.seed)
    generator = torch.Generator().manual_seed(config.seed)
    device = resolve_device(config.device)
    dtype = resolve_precision(config.precision, device)
    preprocessing = Preprocessing(config.image_size)

    frames = FrameSet.from_demos(train, preprocessing)
    if target_validation:
        train_indices = np.arange(len(frames))
        validation_frames = FrameSet.from_demos(target_validation, preprocessing)
        validation_indices = np.arange(len(validation_frames))
        validation_summary = {"mode": "labelled target-validation demos", "demos": [demo.name for demo in target_validation],
                              "train_frames": len(frames), "validation_frames": len(validation_frames)}
    else:
        train_indices, validation_indices, validation_summary = split_validation(train, config.validation_fraction, config.seed)
        validation_frames = frames
    class_counts = torch.bincount(frames.labels[train_indices], minlength=2).float()
    if (class_counts == 0).any():
        raise DataError("after holding out validation demos, the training frames lack one class; add demos")
    class_weights = (class_counts.sum() / (2 * class_counts)).to(device) if config.class_balance == "weight" else None
    target_frames = validation_statistics = None
    if target:
        target_frames = FrameSet.from_demos([demo.without_labels() for demo in target], preprocessing, labelled=False)
        # Training normalises source and target frames apart, so the running averages of BatchNorm
        # mix two domains that no frame ever saw together: before each validation, set them from
        # the frames of the validation set's own domain (the source training frames, or the target's).
        validation_statistics = ((target_frames.images, np.arange(len(target_frames))) if target_validation
                                 else (frames.images, train_indices))

    network = build_network(spec.name, config.image_size).to(device).to(memory_format=torch.channels_last)
    objective = OBJECTIVES[spec.objective](network, config, class_weights, partial(autocast, device, dtype))

    history, image_passes = [], 0
    started = time.perf_counter()
    for stage in objective.stages:
        objective.begin_stage(stage)
        epochs = getattr(config, stage.epochs_option)
        selects = stage.selects_on_validation or target_validation is not None
        best = {"val_loss": float("inf"), "epoch": 0, "state": copy.deepcopy(network.state_dict())}
        epochs_without_improvement = 0
        label = model_name if len(objective.stages) == 1 else f"{model_name} ({stage.name})"
        progress = tqdm(range(1, epochs + 1), desc=f"training {label}", unit="epoch", disable=not config.progress)
        for epoch in progress:
            logs, passes = train_one_epoch(objective, frames, train_indices, target_frames, config, generator, device,
                                           progress_at=lambda fraction: (epoch - 1 + fraction) / epochs)
            image_passes += passes
            if validation_statistics is not None:
                recalibrate_batch_norm(network, *validation_statistics, device, objective.autocast)
            record = {"stage": stage.name, "epoch": epoch, **logs}
            record.update(validate(objective, validation_frames, validation_indices, device))
            history.append(record)
            improved = record["val_loss"] < best["val_loss"] - 1e-6
            if improved or not selects:
                best = {"val_loss": record["val_loss"], "epoch": epoch, "state": copy.deepcopy(network.state_dict())}
            epochs_without_improvement = 0 if improved else epochs_without_improvement + 1
            progress.set_postfix({key: f"{value:.3f}" for key, value in record.items() if isinstance(value, float)})
            if selects and epochs_without_improvement >= config.patience:
                break
        network.load_state_dict(best["state"])
    if target_frames is not None:
        recalibrate_batch_norm(network, target_frames.images, np.arange(len(target_frames)), device, objective.autocast)
    seconds = time.perf_counter() - started

    training = {
        "config": config.to_dict(),
        "device": str(device),
        "precision": "bf16" if dtype == torch.bfloat16 else "fp32",
        "seconds": seconds,
        "image_passes": image_passes,
        "time_per_image": seconds / max(image_passes, 1),
        "epochs_run": len(history),
        "best_epoch": best["epoch"],
        "best_val_loss": best["val_loss"],
        "validation": validation_summary,
        "batch_norm_statistics": "target frames (AdaBN)" if target_frames is not None else "running averages in training",
        "class_counts": {"non_success": int(class_counts[0]), "success": int(class_counts[1])},
        "data": summarise_demos(train),
        "target_data": summarise_demos(target) if target else None,
        "history": history,
    }
    classifier = SuccessClassifier(network=network, model_name=model_name, preprocessing=preprocessing, training=training, device=str(device))
    classifier.threshold, training["threshold"] = choose_threshold(config.threshold, classifier, train, target)
    return classifier
