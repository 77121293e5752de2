"""Rollouts ranked by the model's doubt: flips first, then the members' disagreement, then nearness to the threshold."""

from __future__ import annotations

import numpy as np

from helpers.demos import square_demo
from tasksuccess.label.ranking import flips_of, rank_episodes


class StandIn:
    """A model whose members' calibrated P(success) of each episode is given, at threshold 0.5."""

    decoder, decoder_states = "frame", {}

    def __init__(self, members_of: dict[str, list[list[float]]]) -> None:
        self.members_of = members_of

    def threshold_for(self, decoder):
        return 0.5

    def member_probabilities(self, demo):
        return np.array(self.members_of[demo.name], dtype=float)


def episodes(*names: str) -> list:
    demos = [square_demo(index, frames=6, size=8) for index in range(len(names))]
    for demo, name in zip(demos, names):
        demo.name = name
    return demos


SURE_FAILURE = [0.05] * 6
SURE_SUCCESS_FROM_3 = [0.05, 0.05, 0.05, 0.95, 0.95, 0.95]
FLIPPING = [0.05, 0.95, 0.05, 0.95, 0.05, 0.95]


def test_an_episode_whose_call_flips_ranks_before_ones_the_model_is_sure_of():
    model = StandIn({"failure": [SURE_FAILURE], "success": [SURE_SUCCESS_FROM_3], "flipping": [FLIPPING]})
    ranked = rank_episodes(model, episodes("failure", "success", "flipping"))
    assert [doubt.name for doubt in ranked] == ["flipping", "failure", "success"]  # sure ones keep their order
    assert [doubt.flips for doubt in ranked] == [4, 0, 0]  # the one start of success is no flip
    assert ranked[0].reason == "the call flips 4 times; 0% of frames lie near the threshold"  # one network: no members


def test_members_that_disagree_rank_before_members_that_agree_and_before_nearness():
    agree_near = [[0.45] * 6, [0.46] * 6]
    disagree = [[0.1, 0.1, 0.1, 0.9, 0.9, 0.9], [0.1, 0.1, 0.1, 0.1, 0.9, 0.9]]  # the same start in the mean
    model = StandIn({"agree": [SURE_FAILURE, SURE_FAILURE], "near": agree_near, "disagree": disagree})
    ranked = rank_episodes(model, episodes("agree", "near", "disagree"))
    assert [doubt.name for doubt in ranked] == ["disagree", "near", "agree"]
    assert ranked[0].flips == 0 and ranked[0].disagreement == 1 / 6
    assert ranked[0].reason == ("the call never flips; the members disagree on 17% of frames; "
                                "17% of frames lie near the threshold")
    assert ranked[1].near_threshold == 1.0


def test_ties_keep_episode_order_and_the_ranking_repeats():
    model = StandIn({name: [SURE_FAILURE] for name in "abcd"})
    ranked = rank_episodes(model, episodes("c", "a", "d", "b"))
    assert [doubt.index for doubt in ranked] == [0, 1, 2, 3]
    assert ranked == rank_episodes(model, episodes("c", "a", "d", "b"))


def test_flips_count_every_change_but_the_first_start_of_success():
    calls = [np.array(values, dtype=bool) for values in
             ([0, 0, 1, 1], [1, 1, 1], [0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 1], [])]
    assert [flips_of(call) for call in calls] == [0, 0, 0, 1, 1, 2, 0]


def test_a_real_models_doubt_follows_its_own_calls_with_its_decoder_and_threshold():
    from tasksuccess.training import fit

    model = fit("fcn", [square_demo(index, frames=12, size=64) for index in range(3)], epochs=1, image_size=64,
                width=4, folds=2, progress=False, seed=0)
    rollouts = [square_demo(index, frames=12, size=64, success_from=success_from, seed=1)
                for index, success_from in enumerate((4, 12, 0))]
    ranked = rank_episodes(model, rollouts)
    assert sorted(doubt.index for doubt in ranked) == [0, 1, 2]
    for doubt in ranked:
        calls = model.predict(rollouts[doubt.index])
        members = model.member_probabilities(rollouts[doubt.index]) >= model.threshold_for("frame")
        assert doubt.flips == flips_of(calls) and doubt.members == len(model.networks)
        assert doubt.disagreement == np.mean(members.any(axis=0) != members.all(axis=0))
    assert [doubt.order_key for doubt in ranked] == sorted(doubt.order_key for doubt in ranked)
