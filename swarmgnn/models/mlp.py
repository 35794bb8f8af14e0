"""Per-robot MLP baseline (sees only its own features), and the MLP helpers the other models share."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import torch
from torch import Tensor, nn

from swarmgnn.core.components import BackboneConfig
from swarmgnn.core.config import setting
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.graph import GraphBatch

ACTIVATIONS: dict[str, type[nn.Module]] = {
    "relu": nn.ReLU,
    "elu": nn.ELU,
    "tanh": nn.Tanh,
    "leaky_relu": nn.LeakyReLU,
    "gelu": nn.GELU,
    "silu": nn.SiLU,
}
ACTIVATION_NAMES = tuple(ACTIVATIONS)


def activation(name: str, field: str = "model.activation") -> type[nn.Module]:
    """The activation class called `name`; ConfigError naming `field` otherwise."""
    if name not in ACTIVATIONS:
        raise ConfigError(field, f"unknown {name!r}; allowed: {', '.join(ACTIVATIONS)}")
    return ACTIVATIONS[name]


class InplaceTanh(nn.Tanh):
    """`tanh` written over its input (the gradient reads only the output, so autograd allows it)."""

    def forward(self, x: Tensor) -> Tensor:
        return torch.tanh_(x)


def after_linear(act: type[nn.Module]) -> nn.Module:
    """An instance of `act` for the output of a Linear layer: in place where the activation's gradient
    reads only its output (ReLU, Tanh), so no second `[*, width]` tensor is written; the same values."""
    if act is nn.ReLU:
        return nn.ReLU(inplace=True)
    if act is nn.Tanh:
        return InplaceTanh()
    return act()


def make_mlp(in_dim: int, widths: tuple[int, ...], act: type[nn.Module], last_activation: bool) -> nn.Sequential:
    """`Linear -> act` for each width in `widths`; the last activation only if `last_activation`.

    Maps `[*, in_dim]` to `[*, widths[-1]]` (to `[*, in_dim]`, the identity, when `widths` is empty).
    Activations act in place on the Linear's output where they can (`after_linear`).
    """
    layers: list[nn.Module] = []
    width = in_dim
    for i, out in enumerate(widths):
        layers.append(nn.Linear(width, out))
        if last_activation or i < len(widths) - 1:
            layers.append(after_linear(act))
        width = out
    return nn.Sequential(*layers)


@dataclass
class MLPConfig(BackboneConfig):
    """Options of the `mlp` backbone: Linear layers of widths `hidden`, each followed by `activation`."""

    name: ClassVar[str] = "mlp"
    description: ClassVar[str] = "per-robot MLP on its own features only (ignores edges)"

    hidden: tuple[int, ...] = setting((32, 32), "widths of the Linear layers", ge=1, min_len=1)
    activation: str = setting("relu", "activation after each layer", choices=ACTIVATION_NAMES)

    def build(self, node_dim: int, edge_dim: int) -> nn.Module:
        return MLPBackbone(node_dim, edge_dim, self)


class MLPBackbone(nn.Module):
    """Per-node MLP on `x` only: edges are ignored, so a robot sees just its own features.

    Args:
        node_dim: F of `x [V, F]`. edge_dim: unused (kept so every backbone builds alike).

    `forward(graph) -> [V, out_dim]`, `out_dim = hidden[-1]`.
    """

    def __init__(self, node_dim: int, edge_dim: int, config: MLPConfig) -> None:
        super().__init__()
        self.config = config
        self.mlp = make_mlp(node_dim, config.hidden, activation(config.activation), last_activation=True)
        self.out_dim = config.hidden[-1]

    def forward(self, graph: GraphBatch) -> Tensor:
        return self.mlp(graph.x)
