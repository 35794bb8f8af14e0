"""Policies and critics over graph observations, registered by name."""

from __future__ import annotations

from typing import Any

from torch import nn

from swarmgnn.core.errors import ConfigError
from swarmgnn.core.options import build_options
from swarmgnn.core.registry import Registry
from swarmgnn.models.gnn import PRESETS, GATQNet, GATQNetConfig

MODELS: Registry[type[nn.Module]] = Registry("model")
MODELS.register("gat_q", "3 GATConv layers (hidden 32) + Linear 32 + Linear -> Q-values per robot")(GATQNet)

MODEL_CONFIGS: dict[str, type] = {"gat_q": GATQNetConfig}


def model_config(name: str, options: dict[str, Any]) -> Any:
    """Validated config dataclass of model `name` from `options` (a `preset` key picks presets)."""
    MODELS.get(name, field="model.name")
    config_class = MODEL_CONFIGS[name]
    options = dict(options)
    preset = options.pop("preset", "default")
    if preset not in PRESETS:
        raise ConfigError("model.preset", f"unknown preset {preset!r}; allowed: {', '.join(sorted(PRESETS))}")
    return build_options(config_class, {**PRESETS[preset], **options}, prefix="model")


def build_model(name: str, node_dim: int, edge_dim: int, n_actions: int, options: dict[str, Any]) -> nn.Module:
    return MODELS.get(name, field="model.name")(node_dim, edge_dim, n_actions, model_config(name, options))


__all__ = ["MODELS", "GATQNet", "GATQNetConfig", "build_model", "model_config"]
