"""What a classifier and an ensemble of classifiers predict from their members' calibrated probabilities.

Both keep members (networks, or every network of every classifier), a decoder, the
decoders' fitted states and a threshold per decoder; from `member_scores` (their calibrated
P(success) and, for networks with a timing path, their timing, from one pass) alone the
answers are the same for both, so they are written once here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tasksuccess.core.errors import ConfigError
from tasksuccess.decision.decoders import registered_decoder
from tasksuccess.decision.disagreement import members_disagree
from tasksuccess.models.registry import MODELS


@dataclass(frozen=True)
class EpisodePrediction:
    """One episode's frames as `predict_episode` scores them: what predict_proba, predict_uncertainty and
    predict_uncertain give one by one."""

    probability: np.ndarray  # float32 (T,), decoded
    spread: np.ndarray  # float32 (T,), the members' standard deviation
    uncertain: np.ndarray  # bool (T,), the members decide differently
    progress: np.ndarray | None  # float32 (T,), as predict_progress gives it; None without a timing path


def timing_models() -> list[str]:
    """The registered models whose networks have a timing path, for messages."""
    return [name for name, spec in MODELS.items() if spec.config.predicts_timing]


def no_progress_error(model: str) -> ConfigError:
    """What asking a model without a timing path for its progress raises."""
    return ConfigError(f"{model} has no timing path, so it gives no progress (and no progress reward); models "
                       f"that have one: {', '.join(timing_models())}")


class MemberPredictions:
    """Mixed into `SuccessClassifier` and `ModelEnsemble`, which give `member_scores`, `has_progress`,
    `check_progress`, `decoder`, `decoder_states` and `threshold_for`."""

    def member_probabilities(self, frames, batch_size: int = 64) -> np.ndarray:
        """Calibrated P(success) of every member, float64 members x T."""
        return self.member_scores(frames, batch_size).probabilities

    def predict_progress(self, frames, batch_size: int = 64) -> np.ndarray:
        """Progress per frame, as float32 (T,): the members' mean timing output (t/(T-1), what the timing path
        learned), clipped to [0, 1]; a `ConfigError` for a model without a timing path."""
        self.check_progress()
        return self.member_scores(frames, batch_size).progress.astype(np.float32)

    def predict_proba(self, frames, batch_size: int = 64, decoder: str | None = None) -> np.ndarray:
        """P(success) per frame, as float32 (T,): the members' mean, decoded; frames are one episode in time order
        when filtering."""
        found = self._usable_decoder(decoder)
        return found.episode(self.member_probabilities(frames, batch_size).mean(axis=0),
                             self.decoder_states.get(found.name)).astype(np.float32)

    def predict_uncertainty(self, frames, batch_size: int = 64) -> np.ndarray:
        """The members' spread (standard deviation) of P(success) per frame; zeros for one network."""
        return self.member_probabilities(frames, batch_size).std(axis=0).astype(np.float32)

    def predict_uncertain(self, frames, batch_size: int = 64, decoder: str | None = None) -> np.ndarray:
        """Frames on which the members decide differently (never, with one network): the ones to label first."""
        found = self._usable_decoder(decoder)
        return members_disagree(self.member_probabilities(frames, batch_size), found.name,
                                self.decoder_states.get(found.name), self.threshold_for(found.name))

    def predict_episode(self, frames, batch_size: int = 64, decoder: str | None = None) -> EpisodePrediction:
        """P(success), the members' spread, the uncertain flag and (with a timing path) the progress of every frame
        from one pass of the members."""
        found = self._usable_decoder(decoder)
        scores, state = self.member_scores(frames, batch_size), self.decoder_states.get(found.name)
        members, progress = scores.probabilities, scores.progress
        return EpisodePrediction(found.episode(members.mean(axis=0), state).astype(np.float32),
                                 members.std(axis=0).astype(np.float32),
                                 members_disagree(members, found.name, state, self.threshold_for(found.name)),
                                 None if progress is None else progress.astype(np.float32))

    def predict(self, frames, batch_size: int = 64, decoder: str | None = None) -> np.ndarray:
        """Success decision per frame: P(success) >= the threshold of the decoder used."""
        decoder = decoder or self.decoder
        return self.predict_proba(frames, batch_size, decoder) >= self.threshold_for(decoder)

    def _usable_decoder(self, decoder: str | None):
        found = registered_decoder(decoder or self.decoder)
        found.check_usable(self.decoder_states.get(found.name))
        return found
