"""Learners over `TeamEnv`s and graph policies, registered by name (each entry is its config class,
which says what kind of network it trains and which of its settings name an expert)."""

from swarmgnn.algos.dqn import DQN, DQNConfig
from swarmgnn.algos.imitation import BC, BCConfig, DAgger, DAggerConfig
from swarmgnn.algos.ppo import PPO, PPOConfig
from swarmgnn.core.components import LearnerConfig
from swarmgnn.core.registry import Registry

LEARNERS: Registry[type[LearnerConfig]] = Registry("learner")
for _config in (DQNConfig, PPOConfig, BCConfig, DAggerConfig):
    LEARNERS.add(_config)

__all__ = [
    "BC",
    "BCConfig",
    "DAgger",
    "DAggerConfig",
    "DQN",
    "DQNConfig",
    "LEARNERS",
    "PPO",
    "PPOConfig",
]
