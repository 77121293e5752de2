"""Rollout episodes ranked by the model's doubt, so that the few a person labels correct it the most.

HIL-SERL users correct a success classifier by labelling the agent's own rollouts;
labelling five or ten of them helps most where the model is least sure. One pass of
the model over an episode's frames gives three signs of doubt:

- flips: how often the call (the decoded P(success) against the decoder's threshold)
  changes besides the one start of success that a label can say. A label is a
  first success frame, so a call that goes from failure to success once is a shape
  the model is sure of; each change back to failure, and each new start after it,
  is a flip. Flips come first: such an episode holds a call that is wrong on some
  frames whatever the truth is.
- disagreement: the share of frames on which the members' own calls (at the frame
  decoder's threshold) are not all the same; zero for a model of one network. The
  members' spread is the model's own measure of what it has not seen, so it comes
  second.
- nearness: the share of frames whose decoded P(success) lies near the threshold
  (odds within a factor of e of the threshold's): the weakest sign, as a hedged but
  steady call is often right, so it comes last.

Episodes are ordered by (flips, disagreement, nearness), most first, the shares
compared in whole percent as the reasons show them, ties kept in episode order.
`rank_episodes` is a pure function of the classifier and the episodes, one forward
pass per frame, so a benchmark can call it with the simulator standing in for the person.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from tasksuccess.decision.calibration import probability_logit
from tasksuccess.decision.decoders import registered_decoder
from tasksuccess.demos.demo import Demo

NEAR_LOG_ODDS = 1.0  # a frame is near the threshold when its log-odds are within this of the threshold's


@dataclass(frozen=True)
class EpisodeDoubt:
    """How unsure the model is of one episode; `index` is its place among the episodes ranked."""

    index: int
    name: str
    flips: int
    disagreement: float  # share of frames on which the members' calls differ
    near_threshold: float  # share of frames whose P(success) lies near the threshold
    members: int
    decoded: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False, compare=False)  # P(success) per
    # frame as the decoder gives it, so that the page draws its curve without a second pass of the model

    @property
    def order_key(self) -> tuple:
        """Sorts the most doubtful first: flips, then disagreement, then nearness (in whole percent), then index."""
        return (-self.flips, -round(100 * self.disagreement), -round(100 * self.near_threshold), self.index)

    @property
    def reason(self) -> str:
        """Why the episode is where it is, in plain words for the labelling page."""
        times = "once" if self.flips == 1 else f"{self.flips} times"
        parts = [f"the call flips {times}" if self.flips else "the call never flips"]
        if self.members > 1:
            parts.append(f"the members disagree on {100 * self.disagreement:.0f}% of frames")
        parts.append(f"{100 * self.near_threshold:.0f}% of frames lie near the threshold")
        return "; ".join(parts)


def rank_episodes(classifier, demos: Iterable[Demo]) -> list[EpisodeDoubt]:
    """Each episode's doubt, most doubtful first (ties in the order given); one model pass per episode."""
    doubts = [episode_doubt(classifier, demo, index) for index, demo in enumerate(demos)]
    return sorted(doubts, key=lambda doubt: doubt.order_key)


def episode_doubt(classifier, demo: Demo, index: int = 0) -> EpisodeDoubt:
    """Flips, members' disagreement and nearness of one episode, from one pass of the model over its frames."""
    members = classifier.member_probabilities(demo)
    if not members.shape[1]:
        return EpisodeDoubt(index, demo.name, 0, 0.0, 0.0, len(members), np.zeros(0))
    threshold = classifier.threshold_for(classifier.decoder)
    decoded = registered_decoder(classifier.decoder).episode(members.mean(axis=0),
                                                             classifier.decoder_states.get(classifier.decoder))
    member_calls = members >= classifier.threshold_for("frame")
    near = np.abs(probability_logit(decoded) - probability_logit(threshold)) < NEAR_LOG_ODDS
    return EpisodeDoubt(index, demo.name, flips_of(decoded >= threshold),
                        float(np.mean(member_calls.any(axis=0) & ~member_calls.all(axis=0))),
                        float(np.mean(near)), len(members), decoded)


def flips_of(calls: np.ndarray) -> int:
    """Changes of a per-frame call besides the one start of success a first-success label describes."""
    changes = int(np.count_nonzero(calls[1:] != calls[:-1]))
    return changes - 1 if changes and not calls[0] else changes
