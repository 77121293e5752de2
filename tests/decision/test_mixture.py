import numpy as np

from tasksuccess.decision.mixture import TwoGroups


def test_two_groups_are_found_and_their_posterior_crosses_one_half_at_the_valley():
    generator = np.random.default_rng(0)
    logits = np.concatenate([generator.normal(-3, 1, 200), generator.normal(4, 1, 100)])
    groups = TwoGroups.fit(1 / (1 + np.exp(-logits)))
    assert groups.separated
    np.testing.assert_allclose(groups.means, (-3, 4), atol=0.3)
    np.testing.assert_allclose(groups.weights, (2 / 3, 1 / 3), atol=0.03)
    assert abs(groups.posterior(np.array([groups.valley()]))[0] - 0.5) < 0.01
    assert groups.posterior(np.array([0.01]))[0] < 0.01 and groups.posterior(np.array([0.99]))[0] > 0.99
    assert TwoGroups.fit(1 / (1 + np.exp(-logits))) == groups  # deterministic


def test_one_group_is_not_taken_for_two():
    one = 1 / (1 + np.exp(-np.random.default_rng(2).normal(0, 1, 500)))
    assert not TwoGroups.fit(one).separated
