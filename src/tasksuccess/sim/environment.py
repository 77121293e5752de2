"""Meta-World environments with the object placement chosen by our seed, not by global numpy state.

Meta-World's own constructors draw placements from `np.random` and cap an
episode at 500 steps; slowed-down experts need longer, and reproducible demos
need the placement to come from a seed we own.
"""

from __future__ import annotations

import warnings

import numpy as np

from tasksuccess.core.errors import SimulatorUnavailableError
from tasksuccess.sim.render import settle_backend

MAX_STEPS = 1000  # 12.5 simulated seconds: three times what the slowest allowed expert needs


def _metaworld():
    settle_backend()
    try:
        from metaworld.env_dict import ALL_V3_ENVIRONMENTS
        from metaworld.policies import ENV_POLICY_MAP
    except ImportError as error:
        raise SimulatorUnavailableError(
            f"the simulator needs Meta-World and MuJoCo ({error}); install them with "
            "pip install 'tasksuccess[sim]' (metaworld==3.1.1 and packaging)"
        ) from None
    return ALL_V3_ENVIRONMENTS, ENV_POLICY_MAP


def make_environment(env_name: str):
    """A goal-observable environment (the scripted experts read the goal from the observation)."""
    environments, _ = _metaworld()
    environment = environments[env_name]()
    environment._partially_observable = False
    if "sawyer_observation_space" in environment.__dict__:
        del environment.sawyer_observation_space  # cached for the goal-hidden layout
    environment._set_task_called = True
    environment.max_path_length = MAX_STEPS
    return environment


def make_expert(env_name: str):
    _, policies = _metaworld()
    return policies[env_name]()


def expert_action(expert, observation: np.ndarray) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "Constant(s) may be too high", every step
        return np.asarray(expert.get_action(observation), dtype=np.float64)


def reset_to_placement(environment, placement_seed: int) -> np.ndarray:
    """Reset with the objects where `placement_seed` puts them; returns the first observation.

    The second reset replays the frozen placement from MuJoCo's reset state, so
    the result does not depend on what the environment did before.
    """
    environment._freeze_rand_vec = False
    environment.seeded_rand_vec = True
    environment.seed(int(placement_seed))
    environment.reset()
    environment._freeze_rand_vec = True
    observation, _ = environment.reset()
    return observation


def control_rate(environment) -> float:
    """Environment steps per simulated second (80 for Meta-World)."""
    return 1.0 / float(environment.dt)
