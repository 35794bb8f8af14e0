"""The backbone registry: name -> config class; a backbone maps a `GraphBatch` to node features `[V, out_dim]`.

A backbone spec in a config is a mapping `{backbone: NAME, **that backbone's settings}` (the actor
and critic of `actor_critic`, the network of `gnn_q`); `parse_backbone_spec` turns it into the
named backbone's config instance, `backbone_spec` turns one back.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch
from torch import Tensor, nn

from swarmgnn.core.config import Config, parse_config
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.graph import GraphBatch
from swarmgnn.core.registry import Registry
from swarmgnn.models.cnn import CNNConfig
from swarmgnn.models.delayed import DelayedFilterConfig
from swarmgnn.models.gnn import GNNConfig
from swarmgnn.models.graphnet import GraphNetConfig
from swarmgnn.models.hybrid import CNNGNNConfig
from swarmgnn.models.mlp import MLPConfig

BACKBONES: Registry[type[Config]] = Registry("backbone")
# cnn and cnn_gnn read graph.agent_image (tasks with image observations).
for _config in (GNNConfig, GraphNetConfig, MLPConfig, DelayedFilterConfig, CNNConfig, CNNGNNConfig):
    BACKBONES.add(_config)


def backbone_config(name: str, options: Mapping[str, Any] | Config | None, prefix: str = "model.options") -> Any:
    """The checked config of backbone `name` from its settings (a `preset` key picks presets)."""
    return parse_config(BACKBONES.get(name, field=f"{prefix}.backbone"), options, prefix)


def build_backbone(
    name: str, node_dim: int, edge_dim: int, options: Mapping[str, Any] | Config | None, prefix: str = "model.options"
) -> nn.Module:
    """Backbone `name`: `forward(graph) -> [V, out_dim]`, int attribute `out_dim`.

    Args:
        node_dim: F of `x [V, F]`. edge_dim: D of `edge_attr [E, D]`.
        options: the backbone's settings (its config class's fields); errors name `prefix.FIELD`.
    """
    return backbone_config(name, options, prefix).build(node_dim, edge_dim)


def parse_backbone_spec(raw: Any, path: str, default: str = "gnn") -> Config:
    """`{backbone: NAME, **settings}` -> the config instance of backbone NAME (default `default`)."""
    if isinstance(raw, Config):
        return parse_config(type(raw), raw, path)
    if not isinstance(raw, Mapping):
        raise ConfigError(path, f"expected a backbone spec {{backbone: NAME, ...}}, got {raw!r}")
    settings = dict(raw)
    name = settings.pop("backbone", default)
    return backbone_config(name, settings, path)


def backbone_spec(config: Config) -> dict[str, Any]:
    """The plain spec `{backbone: NAME, **settings}` of a backbone config."""
    return {"backbone": config.name, **config.to_dict()}


def backbone_outputs(backbone: nn.Module, graph: GraphBatch, nodes: Tensor) -> Tensor:
    """The backbone's node outputs `[V, H]`, exact at least at `nodes [M]` (repeats allowed).

    A backbone with `forward_at(graph, nodes)` (the Graph Network) computes only what those nodes'
    outputs need, and the other rows are zero (unless `nodes` are all the nodes); any other backbone
    computes every node.
    """
    forward_at = getattr(backbone, "forward_at", None)
    if forward_at is None:
        return backbone(graph)
    nodes = torch.unique(nodes)  # distinct rows: index_copy's gradient then reaches each row once
    if nodes.numel() == graph.num_nodes:  # every node is read (data distribution): no field to cut
        return backbone(graph)
    rows = forward_at(graph, nodes)
    return rows.new_zeros(graph.num_nodes, rows.shape[-1]).index_copy(0, nodes, rows)
