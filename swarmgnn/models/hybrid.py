"""`cnn_gnn` backbone: a CNN encodes each robot's image, a GNN runs over the graph with it.

The future work proposed by "Decentralized Multi-Robot Control with Deep Reinforcement Learning":
the CNN sees what the robot's image shows (obstacles), the GNN exchanges it with the other robots
and reads the task nodes. Each robot node's features get its CNN embedding appended (zeros for
the other nodes), then the `gnn` stack runs on `x [V, F + cnn.linear]`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar

import torch
from torch import Tensor, nn

from swarmgnn.core.components import BackboneConfig
from swarmgnn.core.config import setting
from swarmgnn.core.graph import GraphBatch
from swarmgnn.models.cnn import CNNBackbone, CNNConfig
from swarmgnn.models.gnn import GNNBackbone, GNNConfig


@dataclass
class CNNGNNConfig(BackboneConfig):
    """Options of the `cnn_gnn` backbone.

    - `cnn`: the `cnn` backbone's settings (`{channels: [16, 16, 8], kernel: 5, ...}`, or
      `{preset: c16_16_8}`); its `linear` width is appended to the robots' node features.
    - `gnn`: the `gnn` backbone's settings (`{conv: transformer, ...}`, or `{preset: transformer_mlp}`);
      its output is the backbone's output.
    """

    name: ClassVar[str] = "cnn_gnn"
    description: ClassVar[str] = "cnn embedding of each robot's image appended to its node features, then a gnn"

    cnn: CNNConfig = setting(CNNConfig(), "the cnn backbone's settings (see `swarmgnn list cnn`)")
    gnn: GNNConfig = setting(GNNConfig(), "the gnn backbone's settings (see `swarmgnn list gnn`)")

    def build(self, node_dim: int, edge_dim: int) -> nn.Module:
        return CNNGNNBackbone(node_dim, edge_dim, self)


class CNNGNNBackbone(nn.Module):
    """`cnn` on the robots' images, appended to `x`, then `gnn`: `forward(graph) -> [V, out_dim]`.

    Args:
        node_dim: F of `x [V, F]`. edge_dim: D of `edge_attr [E, D]` (the GNN's).

    Modules: `cnn` (a `CNNBackbone`), `gnn` (a `GNNBackbone` over `F + cnn.out_dim` node features).
    `out_dim` is the GNN's.
    """

    def __init__(self, node_dim: int, edge_dim: int, config: CNNGNNConfig) -> None:
        super().__init__()
        self.config = config
        self.cnn = CNNBackbone(node_dim, edge_dim, config.cnn)
        self.gnn = GNNBackbone(node_dim + self.cnn.out_dim, edge_dim, config.gnn)
        self.out_dim = self.gnn.out_dim

    def forward(self, graph: GraphBatch) -> Tensor:
        x = torch.cat([graph.x, self.cnn(graph).to(graph.x.dtype)], dim=-1)
        return self.gnn(dataclasses.replace(graph, x=x))
