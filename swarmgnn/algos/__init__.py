"""Learners over `TeamEnv`s and graph policies, registered by name."""

from swarmgnn.algos.dqn import DQN, DQNConfig
from swarmgnn.core.registry import Registry

LEARNERS: Registry[type] = Registry("learner")
LEARNERS.register("dqn", "DQN with a tensor replay buffer, batched over B environments")(DQN)
LEARNER_CONFIGS: dict[str, type] = {"dqn": DQNConfig}

__all__ = ["DQN", "DQNConfig", "LEARNERS", "LEARNER_CONFIGS"]
