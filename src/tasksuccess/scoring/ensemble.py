"""`ModelEnsemble`: classifiers of different models judging together (say a `t-fcn` and a pretrained head).

Each classifier keeps its own preprocessing, calibration and BatchNorm statistics;
the ensemble's P(success) of a frame is the mean of every network's calibrated
P(success), and their spread is its uncertainty, as for the members of one
classifier; its progress, where every classifier has a timing path, is the mean
of every network's timing output, clipped to [0, 1]. Models that err in different
ways on a new look then correct each other. It offers what a `SuccessClassifier` offers to evaluation, streaming and
the reward wrappers, and it saves as one folder: `ensemble.json` and each
classifier's own saved folder under `members/`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from tasksuccess.decision.calibration import probability_logit, sigmoid
from tasksuccess.decision.decoders import decoder_names, registered_decoder, threshold_of
from tasksuccess.decision.member_scores import MemberScores
from tasksuccess.decision.stream import DecodedStream
from tasksuccess.demos.demo import MAIN_CAMERA
from tasksuccess.core.errors import ConfigError, ModelFileError
from tasksuccess.core.json_files import read_json
from tasksuccess.core.safe_outputs import output_folder
from tasksuccess.scoring.member_predictions import MemberPredictions, timing_models
from tasksuccess.scoring.classifier import SuccessClassifier
from tasksuccess.core.training_record import TrainingRecord

ENSEMBLE_FILE = "ensemble.json"
ENSEMBLE_FORMAT = 2  # 2: "decoder"; format 1 said "decode", and still loads


class ModelEnsemble(MemberPredictions):
    """Several trained classifiers averaged after calibration; `threshold` defaults to the logit-space mean of
    theirs (of the frame decoder), and its decoders use the first classifier's fitted decoder states (its temporal
    filter)."""

    model_name = "ensemble"

    def __init__(self, classifiers: list[SuccessClassifier], threshold: float | None = None, decoder: str = "frame") -> None:
        self.classifiers = list(classifiers)
        if len(self.classifiers) < 2:
            raise ConfigError("an ensemble of models needs at least two classifiers")
        cameras = {tuple(classifier.model_config.camera_names() or [MAIN_CAMERA]) for classifier in self.classifiers}
        if len(cameras) > 1:
            raise ConfigError("the classifiers of an ensemble must read the same cameras; they read "
                              + " / ".join(", ".join(names) for names in sorted(cameras)))
        self.decoder_states = self.classifiers[0].decoder_states
        registered_decoder(decoder).check_usable(self.decoder_states.get(decoder))
        self.decoder = decoder
        if threshold is None:  # the logit-space mean of the classifiers' own
            own = [classifier.threshold_for("frame") for classifier in self.classifiers]
            threshold = float(sigmoid(probability_logit(own).mean()))
        if not 0.0 < float(threshold) < 1.0:
            raise ConfigError(f"the ensemble's threshold must be in (0, 1), got {threshold!r}")
        self.thresholds = {name: float(threshold) for name in decoder_names()}

    @property
    def networks(self) -> list:
        return [network for classifier in self.classifiers for network in classifier.networks]

    @property
    def model_config(self):
        """One classifier's config, for callers that ask which cameras to pass (every classifier of the ensemble reads
        the same ones; one that names none takes plain frames, which a classifier that names the main camera alone
        also takes)."""
        return min((classifier.model_config for classifier in self.classifiers),
                   key=lambda config: len(config.camera_names() or []))

    @property
    def preprocessing(self):
        """The largest input size of the classifiers: frames read at it serve every classifier, which resizes them
        itself."""
        return max((classifier.preprocessing for classifier in self.classifiers), key=lambda item: item.image_size)

    @property
    def display_name(self) -> str:
        return "ensemble of " + " + ".join(classifier.display_name for classifier in self.classifiers)

    @property
    def training(self) -> TrainingRecord:
        """The classifiers' trainings together: their time and image passes summed, the models (`extra["members"]`),
        and what the first one learned from (its data is read again as theirs: every classifier reads the same
        cameras)."""
        records = [classifier.training for classifier in self.classifiers]
        return TrainingRecord(seconds=sum(record.seconds or 0.0 for record in records),
                              image_passes=sum(record.image_passes or 0 for record in records),
                              data=records[0].data,
                              extra={"members": [classifier.display_name for classifier in self.classifiers]})

    @property
    def threshold(self) -> float:
        return self.thresholds[self.decoder]

    def threshold_for(self, decoder: str) -> float:
        return threshold_of(self.thresholds, decoder)

    @property
    def has_progress(self) -> bool:
        """Whether every classifier's networks have a timing path: the ensemble's progress pools them all."""
        return all(classifier.has_progress for classifier in self.classifiers)

    def check_progress(self) -> None:
        """A `ConfigError` naming the classifiers without a timing path, if any."""
        without = [classifier.display_name for classifier in self.classifiers if not classifier.has_progress]
        if without:
            raise ConfigError(f"an ensemble gives progress only when every classifier has a timing path; "
                              f"{', '.join(without)} {'has' if len(without) == 1 else 'have'} none (models that have "
                              f"one: {', '.join(timing_models())})")

    def member_scores(self, frames, batch_size: int = 64) -> MemberScores:
        """Calibrated P(success) (and timing) of every network of every classifier, networks x T, from one pass."""
        return MemberScores.concatenate([classifier.member_scores(frames, batch_size)
                                         for classifier in self.classifiers])

    def export_onnx(self, path, overwrite: bool = False):
        raise ConfigError("an ensemble of models is exported classifier by classifier: export each saved model under "
                          "its members/ folder")

    def stream(self) -> EnsembleStream:
        return EnsembleStream(self)

    def save(self, directory: str | Path, overwrite: bool = False) -> Path:
        """One folder: ensemble.json and each classifier saved under members/<index>/, written completely or not at all."""
        directory = Path(directory)
        with output_folder(directory, "model", overwrite) as staging:
            names = []
            for index, classifier in enumerate(self.classifiers):
                names.append(f"members/{index}")
                classifier.save(staging / names[-1])
            description = {"format": ENSEMBLE_FORMAT, "kind": "ensemble", "members": names,
                           "member_models": [classifier.display_name for classifier in self.classifiers],
                           "decoder": self.decoder, "thresholds": self.thresholds}
            (staging / ENSEMBLE_FILE).write_text(json.dumps(description, indent=2) + "\n", encoding="utf-8")
        return directory

    @classmethod
    def load(cls, directory: str | Path, device: str = "cpu", backend: str = "auto",
             precision: str | None = None, threads: int | str | None = "auto") -> ModelEnsemble:
        path = Path(directory) / ENSEMBLE_FILE
        description = read_json(path, ModelFileError, want_object=True)
        if "format" not in description:
            raise ModelFileError(f"{path}: not an ensemble description (it has no format)")
        if description["format"] not in (1, ENSEMBLE_FORMAT):
            raise ModelFileError(f"{path}: ensemble format {description['format']!r}; this version reads "
                                 f"1 to {ENSEMBLE_FORMAT}")
        try:
            folders, thresholds = description["members"], description["thresholds"]
            decoder = description["decoder" if description["format"] == ENSEMBLE_FORMAT else "decode"]
        except KeyError as error:
            raise ModelFileError(f"{path}: not an ensemble description ({type(error).__name__}: {error})") from None
        for name in folders:
            if not isinstance(name, str) or Path(name).is_absolute() or ".." in Path(name).parts:
                raise ModelFileError(f"{path}: classifier {name!r} is not a folder inside the ensemble")
        classifiers = [SuccessClassifier.load(Path(directory) / name, device=device, backend=backend, precision=precision,
                                              threads=threads)
                       for name in folders]
        try:
            ensemble = cls(classifiers, threshold=thresholds["frame"], decoder=decoder)
        except ConfigError as error:
            raise ModelFileError(f"{path}: {error}") from None
        ensemble.thresholds = {name: float(value) for name, value in thresholds.items() if name in decoder_names()}
        return ensemble


class EnsembleStream(DecodedStream):
    """Each classifier's own stream (a sequence model keeps its window), their networks pooled frame by frame and
    decoded as `SuccessStream` decodes (decision/stream.py, with the ensemble's decoder, its state and threshold)."""

    def __init__(self, ensemble: ModelEnsemble) -> None:
        self.ensemble = ensemble
        self.streams = [classifier.stream() for classifier in ensemble.classifiers]
        super().__init__(ensemble)

    def reset(self) -> None:
        self.clear()
        for stream in self.streams:
            stream.reset()

    def member_scores(self, frame) -> MemberScores:
        return MemberScores.concatenate([stream.member_scores(frame) for stream in self.streams])

    def batch_member_scores(self, streams: list[EnsembleStream], frames: list) -> MemberScores:
        return MemberScores.concatenate([own.batch_member_scores([stream.streams[index] for stream in streams], frames)
                                         for index, own in enumerate(self.streams)])
