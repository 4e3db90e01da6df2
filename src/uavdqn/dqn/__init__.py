"""The DQN training module: networks, replay memory, learner, trainer, checkpoints."""

from uavdqn.dqn.agent import DQNAgent, double_dqn_targets
from uavdqn.dqn.config import ConfigError, TrainConfig
from uavdqn.dqn.replay import ReplayMemory

__all__ = ["ConfigError", "DQNAgent", "ReplayMemory", "TrainConfig", "double_dqn_targets"]
