"""Wiring: build the task, model, learner and expert that a config names, and hand them to each other."""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from swarmgnn.algos import LEARNERS, uses_q_network
from swarmgnn.core.env import TeamEnv
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.options import options_dict
from swarmgnn.envs import make_task
from swarmgnn.experiment.config import ExperimentConfig, TaskSpec, learner_options, network_config
from swarmgnn.experts import EXPERTS
from swarmgnn.models import build_model
from swarmgnn.models.actor_critic import build_actor_critic

EXPERT_FIELDS = ("exploration_expert", "expert")  # learner options that name an expert to build and hand over


def resolve_device(name: str) -> str:
    if name == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device", "cuda was asked for but no CUDA device is available; allowed here: cpu")
    return name


def build_task(spec: TaskSpec, seed: int, device: str = "cpu", **overrides: Any) -> TeamEnv:
    return make_task(spec.name, device=device, seed=seed, **spec.make_kwargs(**overrides))


def model_meta(config: ExperimentConfig, env: TeamEnv) -> dict[str, Any]:
    """What a checkpoint needs to rebuild (and to check) the model."""
    space = env.action_space
    return {
        "task": config.task.name,
        "model": config.model.name,
        "model_options": options_dict(network_config(config)),
        "node_dim": env.graph_builder.node_dim,
        "edge_dim": env.graph_builder.edge_dim,
        "n_actions": getattr(space, "n", None),
        "action_space": {"type": type(space).__name__, **options_dict(space)},
    }


def build_policy_net(config: ExperimentConfig, env: TeamEnv) -> nn.Module:
    """The learner's network: a Q-network (`models.build_model`) for Q-learners such as DQN, an
    `ActorCritic` for every other learner (PPO, imitation)."""
    b = env.graph_builder
    if uses_q_network(config.learner.name):
        net = build_model(config.model.name, b.node_dim, b.edge_dim, env.action_space.n, config.model.options)
    else:
        net = build_actor_critic(env.action_space, b.node_dim, b.edge_dim, config.model.options)
    return net.to(env.device)


def build_learner(config: ExperimentConfig, env: TeamEnv, net: nn.Module) -> Any:
    """The learner, given the env, its network and, when its options name one (`EXPERT_FIELDS`:
    DQN's `exploration_expert`, imitation's `expert`), an expert object as `expert=`."""
    learner_class = LEARNERS.get(config.learner.name, field="learner.name")
    options = learner_options(config)
    if getattr(options, "total_steps", None) == 0:  # schedules over the whole run (PPO's lr) default to its length
        options.total_steps = config.train.total_transitions
    for field in EXPERT_FIELDS:
        expert_name = getattr(options, field, None)
        if expert_name is None:
            continue
        if expert_name not in EXPERTS:
            raise ConfigError(
                f"learner.options.{field}", f"unknown {expert_name!r}; allowed: {', '.join(EXPERTS.names())}"
            )
        return learner_class(env, net, options, expert=build_expert(expert_name, env, seed=config.seed))
    return learner_class(env, net, options)


def build_expert(name: str, env: TeamEnv, seed: int = 0) -> Any:
    expert_class = EXPERTS.get(name, field="--policy")
    if name == "random":
        return expert_class(env.action_space, seed=seed)
    return expert_class(env.action_space)
