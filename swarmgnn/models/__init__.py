"""Policies and critics over graph observations, registered by name.

Backbones (`BACKBONES`, `build_backbone`) map a `GraphBatch` to per-node features
`[V, out_dim]`; models (`MODELS`, `build_model`) put heads on them: Q-values for DQN
(`gat_q`, `gnn_q`), or an actor and a critic for PPO and imitation (`actor_critic`). Each
registry entry is the component's config class: its settings, what it builds, and its
capabilities (`network`: "q_network" or "actor_critic"; `action_types` it can act in).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from torch import nn

from swarmgnn.core.config import Config, parse_config
from swarmgnn.core.registry import Registry
from swarmgnn.core.spaces import ActionSpace, DiscreteActions
from swarmgnn.models.actor_critic import ActorCriticConfig
from swarmgnn.models.backbones import BACKBONES, backbone_config, build_backbone
from swarmgnn.models.delayed import DelayedFilter, DelayedFilterConfig
from swarmgnn.models.gnn import GNNBackbone, GNNConfig
from swarmgnn.models.graphnet import GraphNet, GraphNetConfig
from swarmgnn.models.mlp import MLPBackbone, MLPConfig
from swarmgnn.models.q_net import GATQNet, GATQNetConfig, GnnQConfig, QNetwork

MODELS: Registry[type[Config]] = Registry("model")
for _config in (GATQNetConfig, GnnQConfig, ActorCriticConfig):
    MODELS.add(_config)


def model_config(name: str, options: Mapping[str, Any] | Config | None, prefix: str = "model.options") -> Any:
    """The checked config of model `name` from its settings (a `preset` key picks presets)."""
    return parse_config(MODELS.get(name, field="model.name"), options, prefix)


def build_model(
    name: str, node_dim: int, edge_dim: int, action_space: ActionSpace | int, options: Mapping[str, Any] | Config | None
) -> nn.Module:
    """Model `name` for graphs of node width `node_dim` and edge width `edge_dim`.

    `action_space`: the task's (an int n means `DiscreteActions(n)`). Q-models map a graph to
    `[B, N, n_actions]`; `actor_critic` gives an `ActorCritic`.
    """
    space = DiscreteActions(action_space) if isinstance(action_space, int) else action_space
    return model_config(name, options).build(node_dim, edge_dim, space)


__all__ = [
    "BACKBONES",
    "MODELS",
    "ActorCriticConfig",
    "DelayedFilter",
    "DelayedFilterConfig",
    "GATQNet",
    "GATQNetConfig",
    "GNNBackbone",
    "GNNConfig",
    "GnnQConfig",
    "GraphNet",
    "GraphNetConfig",
    "MLPBackbone",
    "MLPConfig",
    "QNetwork",
    "backbone_config",
    "build_backbone",
    "build_model",
    "model_config",
]
