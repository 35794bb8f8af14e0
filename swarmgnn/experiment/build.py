"""Wiring: build the task, model, learner and expert that a typed config names, and hand them to each other."""

from __future__ import annotations

import dataclasses
from typing import Any

import torch
from torch import nn

from swarmgnn.core.env import TeamEnv
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.learner import Learner
from swarmgnn.envs import TaskSpec
from swarmgnn.experiment.config import ExperimentConfig
from swarmgnn.experts import EXPERTS


def resolve_device(name: str) -> str:
    if name == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device", "cuda was asked for but no CUDA device is available; allowed here: cpu")
    return name


def build_task(spec: TaskSpec, seed: int, device: str = "cpu", **sizes: Any) -> TeamEnv:
    """The env of `spec`; `sizes` change its common settings (`n_agents=50`, `num_envs=100`), checked."""
    if sizes:
        spec = spec.with_sizes(**sizes)
    return spec.build(device=device, seed=seed)


def model_meta(config: ExperimentConfig, env: TeamEnv) -> dict[str, Any]:
    """What a checkpoint needs to rebuild (and to check) the model, and the team size and learner
    that a resumed run must keep (`checkpoint.check_compatible`)."""
    space = env.action_space
    return {
        "task": config.task.name,
        "n_agents": config.task.n_agents,
        "learner": config.learner.name,
        "model": config.model.name,
        "model_options": config.model_options.to_dict(),
        "node_dim": env.graph_builder.node_dim,
        "edge_dim": env.graph_builder.edge_dim,
        "n_actions": getattr(space, "n", None),
        "action_space": {"type": type(space).__name__, **dataclasses.asdict(space)},
    }


def build_policy_net(config: ExperimentConfig, env: TeamEnv) -> nn.Module:
    """The learner's network: the model config's build for the env's graphs and action space."""
    b = env.graph_builder
    return config.model_options.build(b.node_dim, b.edge_dim, env.action_space).to(env.device)


def build_learner(config: ExperimentConfig, env: TeamEnv, net: nn.Module) -> Learner:
    """The learner, given the env, its network and, when its options name one (the config class's
    `expert_fields`: DQN's `exploration_expert`, imitation's `expert`), that expert object."""
    options = config.learner_options.for_run(config.train.total_transitions)
    expert_name = options.expert_name()
    expert = build_expert(expert_name, env, seed=config.seed) if expert_name is not None else None
    return options.build(env, net, expert)


def build_expert(name: str, env: TeamEnv, seed: int = 0) -> Any:
    """The registered expert `name` for the env's action space (`seed`: the random baseline's draws)."""
    return EXPERTS.get(name, field="--policy")(env.action_space, seed)
