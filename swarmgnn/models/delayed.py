"""`delayed_filter` backbone: the CoRL'19 per-robot filter over K delayed aggregation levels.

The node features are the K levels of delayed multi-hop aggregation side by side
(`x [V, K * F]`, level k in columns k*F..(k+1)*F, built task-side, see
`swarmgnn.graphs.delayed`). The backbone applies one learned filter tap per level,
`h = sum_k z_k A_k` (`A_k` is `[F, filter_width]`, one bias), then tanh layers. It uses
node features only: the multi-hop information is already in the levels, so the policy is a
plain per-robot function and runs with any team size.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import torch
from torch import Tensor, nn

from swarmgnn.core.components import BackboneConfig
from swarmgnn.core.config import setting
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.graph import GraphBatch
from swarmgnn.models.mlp import ACTIVATION_NAMES, activation, make_mlp


@dataclass
class DelayedFilterConfig(BackboneConfig):
    """Options of the `delayed_filter` backbone.

    - `level_features`: F, the width of one level; K = node_dim / F.
    - `filter_width`: outputs of the filter taps (summed over the K levels).
    - `hidden`: widths of the tanh layers after the filter (CoRL'19: 32 units).
    - `activation`: after the filter and each hidden layer.
    """

    name: ClassVar[str] = "delayed_filter"
    description: ClassVar[str] = "CoRL'19 per-robot filter: one tap per delayed level, then tanh layers"

    level_features: int = setting(6, "F, the width of one delayed level (K = node features / F)", ge=1)
    filter_width: int = setting(32, "outputs of the filter taps", ge=1)
    hidden: tuple[int, ...] = setting((32,), "widths of the layers after the filter", ge=1)
    activation: str = setting("tanh", "after the filter and each hidden layer", choices=ACTIVATION_NAMES)

    def build(self, node_dim: int, edge_dim: int) -> nn.Module:
        return DelayedFilter(node_dim, edge_dim, self)


class DelayedFilter(nn.Module):
    """Per-robot filter over the stacked levels.

    Args:
        node_dim: K * F of `x [V, K * F]`. edge_dim: unused (kept so every backbone builds alike).

    `forward(graph) -> [V, out_dim]` with `out_dim = hidden[-1]` (or `filter_width` with no hidden layers).
    """

    def __init__(self, node_dim: int, edge_dim: int, config: DelayedFilterConfig) -> None:
        super().__init__()
        f = config.level_features
        if node_dim % f:
            raise ConfigError("model.level_features", f"must divide the node features ({node_dim}); got {f}")
        act = activation(config.activation)
        self.config = config
        self.levels = node_dim // f
        self.level_features = f
        self.taps = nn.Parameter(torch.empty(self.levels, f, config.filter_width))
        self.bias = nn.Parameter(torch.zeros(config.filter_width))
        bound = 1.0 / (self.levels * f) ** 0.5
        nn.init.uniform_(self.taps, -bound, bound)
        self.act = act()
        self.mlp = make_mlp(config.filter_width, config.hidden, act, last_activation=True)
        self.out_dim = config.hidden[-1] if config.hidden else config.filter_width

    def forward(self, graph: GraphBatch) -> Tensor:
        z = graph.x.view(-1, self.levels, self.level_features)
        h = torch.einsum("vkf,kfo->vo", z, self.taps) + self.bias
        return self.mlp(self.act(h))
