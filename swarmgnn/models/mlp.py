"""Per-robot MLP baseline (sees only its own features), and the MLP helpers the other models share."""

from __future__ import annotations

from dataclasses import dataclass

from torch import Tensor, nn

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


def activation(name: str, field: str = "model.activation") -> type[nn.Module]:
    """The activation class called `name`; ConfigError naming `field` otherwise."""
    if name not in ACTIVATIONS:
        raise ConfigError(field, f"unknown {name!r}; allowed: {', '.join(ACTIVATIONS)}")
    return ACTIVATIONS[name]


def check_widths(widths: tuple[int, ...], field: str, allow_empty: bool = False) -> None:
    """Raise ConfigError naming `field` unless `widths` are integers >= 1 (and not empty unless allowed)."""
    if (not widths and not allow_empty) or (widths and min(widths) < 1):
        need = "all widths >= 1" if allow_empty else "at least one layer, all widths >= 1"
        raise ConfigError(field, f"needs {need}; got {list(widths)}")


def make_mlp(in_dim: int, widths: tuple[int, ...], act: type[nn.Module], last_activation: bool) -> nn.Sequential:
    """`Linear -> act` for each width in `widths`; the last activation only if `last_activation`.

    Maps `[*, in_dim]` to `[*, widths[-1]]` (to `[*, in_dim]`, the identity, when `widths` is empty).
    """
    layers: list[nn.Module] = []
    width = in_dim
    for i, out in enumerate(widths):
        layers.append(nn.Linear(width, out))
        if last_activation or i < len(widths) - 1:
            layers.append(act())
        width = out
    return nn.Sequential(*layers)


@dataclass
class MLPConfig:
    """Options of the `mlp` backbone.

    `hidden`: widths of the Linear layers (each followed by `activation`).
    """

    hidden: tuple[int, ...] = (32, 32)
    activation: str = "relu"

    def validate(self, prefix: str = "model") -> None:
        """ConfigError naming `prefix.field` for a bad value."""
        check_widths(self.hidden, f"{prefix}.hidden")
        activation(self.activation, f"{prefix}.activation")


class MLPBackbone(nn.Module):
    """Per-node MLP on `x` only: edges are ignored, so a robot sees just its own features.

    Args:
        node_dim: F of `x [V, F]`. edge_dim: unused (kept so every backbone builds alike).

    `forward(graph) -> [V, out_dim]`, `out_dim = hidden[-1]`.
    """

    def __init__(self, node_dim: int, edge_dim: int, config: MLPConfig) -> None:
        super().__init__()
        config.validate()
        self.config = config
        self.mlp = make_mlp(node_dim, config.hidden, activation(config.activation), last_activation=True)
        self.out_dim = config.hidden[-1]

    def forward(self, graph: GraphBatch) -> Tensor:
        return self.mlp(graph.x)
