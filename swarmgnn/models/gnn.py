"""GAT Q-network: a stack of PyG `GATConv` layers, then an MLP head giving Q-values per robot."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn
from torch_geometric.nn import GATConv

from swarmgnn.core.errors import ConfigError
from swarmgnn.core.graph import GraphBatch


@dataclass
class GATQNetConfig:
    """Sizes of the GAT Q-network.

    `hidden`: widths of the GAT layers; `head`: widths of the Linear layers before the
    Q-value output. `self_loops` adds each node to its own neighbourhood so a robot's own
    state always reaches its output (the thesis network had none: preset `thesis`).
    `edge_features` passes the edge features (relative position, distance) to attention.
    `residual` adds a root weight (a linear map of the node's own input) to every layer.
    """

    hidden: tuple[int, ...] = (32, 32, 32)
    head: tuple[int, ...] = (32,)
    heads: int = 1
    self_loops: bool = True
    edge_features: bool = True
    residual: bool = True
    activation: str = "relu"


PRESETS: dict[str, dict[str, object]] = {
    "default": {},
    "thesis": {"self_loops": False, "edge_features": False, "residual": False},
}

ACTIVATIONS = {"relu": nn.ReLU, "elu": nn.ELU, "tanh": nn.Tanh, "leaky_relu": nn.LeakyReLU}


class GATQNet(nn.Module):
    """Maps a `GraphBatch` to Q-values `[B, N, n_actions]` for its robots.

    Args:
        node_dim: F of `x [V, F]`. edge_dim: D of `edge_attr [E, D]`.
        n_actions: number of discrete actions.
    """

    def __init__(self, node_dim: int, edge_dim: int, n_actions: int, config: GATQNetConfig) -> None:
        super().__init__()
        if config.activation not in ACTIVATIONS:
            raise ConfigError("model.activation", f"unknown {config.activation!r}; allowed: {', '.join(ACTIVATIONS)}")
        if not config.hidden or min(config.hidden) < 1 or config.heads < 1:
            raise ConfigError("model.hidden", f"needs at least one layer, all widths >= 1; got {list(config.hidden)}")
        self.config = config
        act = ACTIVATIONS[config.activation]
        self.convs = nn.ModuleList()
        width = node_dim
        for out in config.hidden:
            self.convs.append(
                GATConv(
                    width,
                    out,
                    heads=config.heads,
                    concat=False,
                    add_self_loops=config.self_loops,
                    edge_dim=edge_dim if config.edge_features else None,
                    residual=config.residual,
                )
            )
            width = out
        self.act = act()
        layers: list[nn.Module] = []
        for out in config.head:
            layers += [nn.Linear(width, out), act()]
            width = out
        layers.append(nn.Linear(width, n_actions))
        self.head = nn.Sequential(*layers)

    def node_embeddings(self, graph: GraphBatch) -> Tensor:
        """`[V, hidden[-1]]` node outputs of the GAT stack."""
        h = graph.x
        edge_attr = graph.edge_attr if self.config.edge_features else None
        for conv in self.convs:
            h = self.act(conv(h, graph.edge_index, edge_attr=edge_attr))
        return h

    def forward(self, graph: GraphBatch) -> Tensor:
        h = self.node_embeddings(graph)
        return self.head(h[graph.agent_index])


def count_parameters(module: torch.nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())
