"""Policies and critics over graph observations, registered by name.

Backbones (`BACKBONES`, `build_backbone`) map a `GraphBatch` to per-node features
`[V, out_dim]`; models (`MODELS`, `build_model`) put a head on one, e.g. Q-values for DQN.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from torch import nn

from swarmgnn.core.errors import ConfigError
from swarmgnn.core.options import build_options
from swarmgnn.core.registry import Registry
from swarmgnn.models import gnn
from swarmgnn.models.delayed import DelayedFilter, DelayedFilterConfig
from swarmgnn.models.gnn import GNNBackbone, GNNConfig
from swarmgnn.models.graphnet import GraphNet, GraphNetConfig
from swarmgnn.models.mlp import MLPBackbone, MLPConfig
from swarmgnn.models.q_net import GAT_Q_PRESETS, GATQNet, GATQNetConfig, QNetwork

BACKBONES: Registry[type[nn.Module]] = Registry("backbone")
BACKBONES.register("gnn", "stack of PyG convolutions (gcn, graphconv, gat, gatv2, transformer) + optional MLP")(
    GNNBackbone
)
BACKBONES.register("graphnet", "encode-process-decode Graph Network, GN-MLP or GN-Linear core applied K times")(
    GraphNet
)
BACKBONES.register("mlp", "per-robot MLP on its own features only (ignores edges)")(MLPBackbone)
BACKBONES.register("delayed_filter", "CoRL'19 per-robot filter: one tap per delayed level, then tanh layers")(
    DelayedFilter
)

BACKBONE_CONFIGS: dict[str, type] = {
    "gnn": GNNConfig,
    "graphnet": GraphNetConfig,
    "mlp": MLPConfig,
    "delayed_filter": DelayedFilterConfig,
}
BACKBONE_PRESETS: dict[str, dict[str, dict[str, object]]] = {
    "gnn": gnn.PRESETS,
    "graphnet": {"default": {}, "gn_linear": {"core": "linear"}},
    "mlp": {"default": {}},
    "delayed_filter": {"default": {}},
}


def _with_preset(options: dict[str, Any], presets: dict[str, dict[str, object]], prefix: str) -> dict[str, Any]:
    options = dict(options)
    preset = options.pop("preset", "default")
    if preset not in presets:
        raise ConfigError(f"{prefix}.preset", f"unknown preset {preset!r}; allowed: {', '.join(sorted(presets))}")
    return {**presets[preset], **options}


def backbone_config(name: str, options: dict[str, Any], prefix: str = "model") -> Any:
    """Validated config dataclass of backbone `name` from `options` (a `preset` key picks presets)."""
    BACKBONES.get(name, field=f"{prefix}.backbone")
    config = build_options(BACKBONE_CONFIGS[name], _with_preset(options, BACKBONE_PRESETS[name], prefix), prefix=prefix)
    if hasattr(config, "validate"):
        config.validate(prefix)
    return config


def build_backbone(
    name: str, node_dim: int, edge_dim: int, options: dict[str, Any], prefix: str = "model"
) -> nn.Module:
    """Backbone `name` ("gnn", "graphnet", "mlp"): `forward(graph) -> [V, out_dim]`, int attribute `out_dim`.

    Args:
        node_dim: F of `x [V, F]`. edge_dim: D of `edge_attr [E, D]`.
        options: the backbone's config fields (see `GNNConfig`, `GraphNetConfig`, `MLPConfig`);
            errors name `prefix.field`.
    """
    return BACKBONES.get(name, field=f"{prefix}.backbone")(node_dim, edge_dim, backbone_config(name, options, prefix))


# gnn_q's options are its backbone's, plus the field `backbone` that names it.
_Q_CONFIGS: dict[str, type] = {
    name: dataclasses.make_dataclass(
        f"Q{config.__name__}", [("backbone", str, dataclasses.field(default=name))], bases=(config,)
    )
    for name, config in BACKBONE_CONFIGS.items()
}


def _gnn_q(node_dim: int, edge_dim: int, n_actions: int, config: Any) -> nn.Module:
    return QNetwork(BACKBONES.get(config.backbone)(node_dim, edge_dim, config), n_actions)


MODELS: Registry[Callable[..., nn.Module]] = Registry("model")
MODELS.register("gat_q", "3 GATConv layers (hidden 32) + Linear 32 + Linear -> Q-values per robot")(GATQNet)
MODELS.register("gnn_q", "any registered backbone (option `backbone`, default gnn) + Linear -> Q-values per robot")(
    _gnn_q
)


def model_config(name: str, options: dict[str, Any]) -> Any:
    """Validated config dataclass of model `name` from `options` (a `preset` key picks presets)."""
    MODELS.get(name, field="model.name")
    if name == "gat_q":
        return build_options(GATQNetConfig, _with_preset(options, GAT_Q_PRESETS, "model"), prefix="model")
    options = dict(options)
    backbone = options.pop("backbone", "gnn")
    BACKBONES.get(backbone, field="model.backbone")
    merged = _with_preset(options, BACKBONE_PRESETS[backbone], "model")
    config = build_options(_Q_CONFIGS[backbone], merged, prefix="model")
    if hasattr(config, "validate"):
        config.validate("model")
    return config


def build_model(name: str, node_dim: int, edge_dim: int, n_actions: int, options: dict[str, Any]) -> nn.Module:
    """Model `name` ("gat_q", "gnn_q"): `forward(graph) -> [B, N, n_actions]`."""
    return MODELS.get(name, field="model.name")(node_dim, edge_dim, n_actions, model_config(name, options))


__all__ = [
    "BACKBONES",
    "BACKBONE_CONFIGS",
    "MODELS",
    "GATQNet",
    "GATQNetConfig",
    "GNNBackbone",
    "GNNConfig",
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
