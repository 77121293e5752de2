"""A trained classifier meets a new scene: BatchNorm statistics and thresholds from its unlabelled frames.

Nothing here reads a label of the new scene. `adapt_to_target` is what `fit`
does after training when it is given target demos, and it can be run later on a
saved model, once frames of the robot's new scene have been recorded.
"""

from __future__ import annotations

import copy
import warnings
from functools import partial

import numpy as np
import torch

from tasksuccess.decision.decoders import decoder_names, registered_decoder
from tasksuccess.decision.disagreement import members_disagree, unsure_warning
from tasksuccess.decision.threshold_rules import HeldOut, choose_threshold, validation_scores
from tasksuccess.demos.demo import Demo
from tasksuccess.demos.lazy import in_memory
from tasksuccess.core.errors import ConfigError, DataWarning
from tasksuccess.core.hardware import autocast, resolve_precision
from tasksuccess.scoring.classifier import SuccessClassifier
from tasksuccess.scoring.ensemble import ModelEnsemble
from tasksuccess.training.batch_norm import recalibrate_batch_norm
from tasksuccess.training.defaults import DECODER_BY_EVIDENCE, auto_decoder, auto_threshold
from tasksuccess.training.frames import FrameSet, with_new_target
from tasksuccess.core.training_record import DataSummary, ThresholdChoice


def set_target_batch_norm(classifier: SuccessClassifier, target: list[Demo], precision: str = "auto") -> None:
    """Every member's BatchNorm statistics from the target frames (AdaBN), in place."""
    device = torch.device(classifier.device)
    cameras = classifier.model_config.camera_names()
    images = torch.cat([classifier.preprocessing.resize_views(demo if cameras else demo.frames, cameras) for demo in target])
    context = partial(autocast, device, resolve_precision(precision, device))
    for network in classifier.networks:
        recalibrate_batch_norm(network, images, np.arange(len(images)), device, context)


def shift_calibration_to_target(classifier: SuccessClassifier, target: list[Demo], success_fraction: float) -> None:
    """Shift the calibrated logits so that the target frames' mean P(success) is `success_fraction`, in place."""
    logits = np.concatenate([classifier.member_logits(demo) for demo in target], axis=1)
    classifier.calibration = classifier.calibration.matched_to_prior(logits, success_fraction)


def choose_thresholds(classifier: SuccessClassifier, rule, target: list[Demo] | None = None) -> dict[str, dict]:
    """Set the threshold of each decoder by `rule` from the stored out-of-fold predictions (and target frames),
    each decoded demo by demo as the decoder decodes an episode.

    Returns the record of each choice, as model.json keeps it.
    """
    record, held_out = classifier.training, classifier.training.out_of_fold
    if held_out is None or held_out.logits is None:
        raise ConfigError(f"{classifier.model_name}: this classifier keeps no out-of-fold predictions to choose a "
                          "threshold from")
    logits, labels = np.asarray(held_out.logits), np.asarray(held_out.labels, dtype=bool)
    demo_of_frame = np.asarray(held_out.demos)
    success_fraction = record.data.success_fraction
    if rule == "auto":
        rule = auto_threshold(bool(target))
    held_out_probabilities = classifier.calibration.probability(logits)
    held_out_demos = [demo_of_frame == index for index in dict.fromkeys(demo_of_frame.tolist())]
    labels_in_order = np.concatenate([labels[frames] for frames in held_out_demos])
    # One pass of the networks over the target frames serves every decoder and the members' agreement.
    target_members = [classifier.member_probabilities(demo) for demo in target] if target else None
    target_frame_probabilities = [members.mean(axis=0) for members in target_members] if target else None
    records, held_out_of = {}, {}
    for name in decoder_names():
        decoder, state = registered_decoder(name), classifier.decoder_states.get(name)
        if not decoder.usable(state):
            continue
        episode = partial(decoder.episode, state=state)
        held_out_of[name] = HeldOut(labels_in_order, np.concatenate([episode(held_out_probabilities[frames])
                                                                     for frames in held_out_demos]), success_fraction)
        target_probabilities = (np.concatenate([episode(probabilities) for probabilities in target_frame_probabilities])
                                if target else None)
        classifier.thresholds[name], records[name] = choose_threshold(rule, held_out_of[name], target_probabilities)
    if record.config.get("decoder") == DECODER_BY_EVIDENCE:
        classifier.decoder, record.decoder_choice = decoder_by_evidence(held_out_of, classifier.thresholds,
                                                                        auto_decoder(bool(target)))
    chosen = {name: ThresholdChoice.from_dict(choice) for name, choice in records.items()}
    record.threshold = chosen[classifier.decoder]  # before `thresholds`: model.json has always had them in this order
    record.thresholds = chosen
    if target and len(classifier.networks) > 1:
        record_target_agreement(classifier, target_members)
    return records


def record_target_agreement(classifier: SuccessClassifier, target_members: list[np.ndarray]) -> None:
    """The share of target frames the members decide differently on, kept in model.json; a warning when many."""
    state = classifier.decoder_states.get(classifier.decoder)
    uncertain = np.concatenate([members_disagree(members, classifier.decoder, state, classifier.threshold)
                                for members in target_members])
    message = unsure_warning(float(uncertain.mean()), len(classifier.networks), uncertain.size)
    classifier.training.target_agreement = {"decoder": classifier.decoder, "frames": int(uncertain.size),
                                            "members_disagree_on": float(uncertain.mean()),
                                            "unsure": message is not None}
    if message:
        warnings.warn(message, DataWarning, stacklevel=4)


def decoder_by_evidence(held_out_of: dict[str, HeldOut], thresholds: dict[str, float],
                        default: str) -> tuple[str, dict]:
    """The decoder whose decisions at its own threshold are right on more out-of-fold frames, with its record.

    The filter helps some models and hurts others; the out-of-fold frames say which, and read no
    target or test label. A tie keeps `default` (what "auto" means), so only evidence changes it."""
    accuracy = {name: validation_scores(held_out, thresholds[name])["validation_accuracy"]
                for name, held_out in held_out_of.items()}
    chosen = max(accuracy, key=lambda name: (accuracy[name], name == default))
    others = ", ".join(f"{name} {value:.3f}" for name, value in accuracy.items() if name != chosen)
    tie = any(value == accuracy[chosen] for name, value in accuracy.items() if name != chosen)
    why = (f"{chosen}: out-of-fold accuracy {accuracy[chosen]:.3f} at its own threshold against {others}"
           + ("; a tie keeps the default" if tie else ""))
    return chosen, {"decoder": chosen, "out_of_fold_accuracy": accuracy, "why": why}


MIN_TARGET_FRAMES = 16  # below this, target statistics and thresholds rest on almost nothing


def warn_if_few_target_frames(target: list[Demo]) -> None:
    count = sum(len(demo) for demo in target)
    if count < MIN_TARGET_FRAMES:
        warnings.warn(f"only {count} target frame{'s' if count != 1 else ''} given; adaptation and target thresholds "
                      f"from fewer than {MIN_TARGET_FRAMES} frames are unreliable", DataWarning, stacklevel=3)


def adapt_to_target(classifier: SuccessClassifier, target: list[Demo], *, batch_norm: bool = True,
                    calibration: bool = True, threshold_rule="auto") -> SuccessClassifier:
    """A copy of `classifier` for the scene of the unlabelled `target` demos; the original is left as it was.

    `batch_norm`: BatchNorm statistics from the target frames (AdaBN); `calibration`:
    shift the calibration to the training success share on them; `threshold`: the rule.
    """
    if not target:
        raise ConfigError("adapting to a new scene needs unlabelled target demos")
    if isinstance(classifier, ModelEnsemble):  # each model adapts on its own; the threshold follows theirs
        return ModelEnsemble([adapt_to_target(each_classifier, target, batch_norm=batch_norm, calibration=calibration,
                                              threshold_rule=threshold_rule)
                              for each_classifier in classifier.classifiers],
                             decoder=classifier.decoder)
    trained = classifier.training
    if calibration and trained.data.success_fraction is None:
        raise ConfigError(f"{classifier.model_name}: this classifier keeps no training success share to shift its "
                          "calibration to; adapt it with calibration=False")
    target = [demo.without_labels() for demo in in_memory(target, classifier.preprocessing.image_size)]
    warn_if_few_target_frames(target)
    adapted = copy.deepcopy(classifier)
    if batch_norm:
        set_target_batch_norm(adapted, target)
    if calibration:
        shift_calibration_to_target(adapted, target, trained.data.success_fraction)
    if trained.config.get("decoder") == "auto":  # what fit would have chosen with these target demos, if it can
        with_target = auto_decoder(True)
        if registered_decoder(with_target).usable(adapted.decoder_states.get(with_target)):
            adapted.decoder = with_target
    adapted.training.calibration = adapted.calibration.to_dict()
    choose_thresholds(adapted, threshold_rule, target)
    adapted.training.batch_norm_statistics = "target frames (AdaBN)" if batch_norm else trained.batch_norm_statistics
    adapted.training.target_data = DataSummary(demos=len(target), frames=int(sum(len(demo) for demo in target)),
                                               names=[demo.name for demo in target])
    if adapted.quantisation_frames is not None:  # INT8 quantises on the quantisation frames: the new scene's too
        new_scene = FrameSet.from_demos(target, adapted.preprocessing, labelled=False,
                                        cameras=adapted.model_config.camera_names())
        adapted.quantisation_frames = with_new_target(adapted.quantisation_frames, new_scene,
                                                      trained.config.get("seed", 0))
    # the copy ran in PyTorch; now it runs as the original does (its backend and that backend's options)
    return adapted.use_backend(classifier.backend.name, **classifier.backend.options)
