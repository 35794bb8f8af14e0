"""Wiring: build the task, model, learner and expert that a config names, and hand them to each other."""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from swarmgnn.algos import LEARNERS
from swarmgnn.core.env import TeamEnv
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.options import options_dict
from swarmgnn.envs import make_task
from swarmgnn.experiment.config import ExperimentConfig, TaskSpec, learner_options
from swarmgnn.experts import EXPERTS
from swarmgnn.models import build_model, model_config


def resolve_device(name: str) -> str:
    if name == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device", "cuda was asked for but no CUDA device is available; allowed here: cpu")
    return name


def build_task(spec: TaskSpec, seed: int, device: str = "cpu", **overrides: Any) -> TeamEnv:
    return make_task(spec.name, device=device, seed=seed, **spec.make_kwargs(**overrides))


def model_meta(config: ExperimentConfig, env: TeamEnv) -> dict[str, Any]:
    """What a checkpoint needs to rebuild (and to check) the model."""
    return {
        "task": config.task.name,
        "model": config.model.name,
        "model_options": options_dict(model_config(config.model.name, config.model.options)),
        "node_dim": env.graph_builder.node_dim,
        "edge_dim": env.graph_builder.edge_dim,
        "n_actions": env.action_space.n,
    }


def build_policy_net(config: ExperimentConfig, env: TeamEnv) -> nn.Module:
    b = env.graph_builder
    return build_model(config.model.name, b.node_dim, b.edge_dim, env.action_space.n, config.model.options).to(
        env.device
    )


def build_learner(config: ExperimentConfig, env: TeamEnv, net: nn.Module) -> Any:
    learner_class = LEARNERS.get(config.learner.name, field="learner.name")
    options = learner_options(config)
    expert_name = getattr(options, "exploration_expert", None)
    if expert_name is None:
        return learner_class(env, net, options)
    if expert_name not in EXPERTS:
        raise ConfigError(
            "learner.options.exploration_expert", f"unknown {expert_name!r}; allowed: {', '.join(EXPERTS.names())}"
        )
    return learner_class(env, net, options, expert=build_expert(expert_name, env, seed=config.seed))


def build_expert(name: str, env: TeamEnv, seed: int = 0) -> Any:
    expert_class = EXPERTS.get(name, field="--policy")
    if name == "random":
        return expert_class(env.action_space, seed=seed)
    return expert_class(env.action_space)
