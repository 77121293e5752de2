"""A trained classifier as a reward: `SuccessReward` for gymnasium, `RewardFunction` for any other loop."""

from tasksuccess.reward.function import REWARDS, RewardFunction
from tasksuccess.reward.wrapper import SuccessReward

__all__ = ["REWARDS", "RewardFunction", "SuccessReward"]
