"""Learners over `TeamEnv`s and graph policies, registered by name."""

from swarmgnn.algos.dqn import DQN, DQNConfig
from swarmgnn.algos.imitation import BC, BCConfig, DAgger, DAggerConfig
from swarmgnn.algos.ppo import PPO, PPOConfig
from swarmgnn.core.registry import Registry

LEARNERS: Registry[type] = Registry("learner")
LEARNERS.register("dqn", "DQN with a tensor replay buffer, batched over B environments")(DQN)
LEARNERS.register("ppo", "PPO (IPPO or MAPPO by the model's critic_mode), batched rollouts, GAE")(PPO)
LEARNER_CONFIGS: dict[str, type] = {"dqn": DQNConfig, "ppo": PPOConfig}
LEARNERS.register("bc", "behaviour cloning from a recorded expert dataset (NLL / MSE)")(BC)
LEARNERS.register("dagger", "DAgger: beta-mixture rollouts labelled by the expert, FIFO aggregation")(DAgger)
LEARNER_CONFIGS.update({"bc": BCConfig, "dagger": DAggerConfig})

# Learners that train a Q-network (`models.build_model`); every other learner trains an
# `ActorCritic` (`models.actor_critic.build_actor_critic`).
Q_LEARNERS = frozenset({"dqn"})


def uses_q_network(name: str) -> bool:
    """Whether learner `name` trains a Q-network (else an `ActorCritic` policy)."""
    return name in Q_LEARNERS


__all__ = [
    "BC",
    "BCConfig",
    "DAgger",
    "DAggerConfig",
    "DQN",
    "DQNConfig",
    "LEARNERS",
    "LEARNER_CONFIGS",
    "PPO",
    "PPOConfig",
    "Q_LEARNERS",
    "uses_q_network",
]
