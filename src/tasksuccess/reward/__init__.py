"""A trained classifier as a reward: `SuccessReward` for gymnasium (`SuccessRewardVector` for its vector environments), `RewardFunction` for any other loop, and
`relabel_lerobot` to write a classifier's rewards into a copy of a LeRobotDataset."""

from tasksuccess.reward.function import REWARDS, RewardFunction, register_reward, reward_names
from tasksuccess.reward.relabel import Relabelled, relabel_lerobot
from tasksuccess.reward.vector_wrapper import SuccessRewardVector
from tasksuccess.reward.wrapper import SuccessReward

__all__ = ["REWARDS", "RewardFunction", "Relabelled", "SuccessReward", "SuccessRewardVector", "register_reward",
           "relabel_lerobot", "reward_names"]
