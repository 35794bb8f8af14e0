"""`gnn` backbone: a stack of PyG convolutions chosen by name, then an optional MLP head."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import torch
from torch import Tensor, nn
from torch_geometric.nn import GATConv, GATv2Conv, GCNConv, GraphConv, TransformerConv
from torch_geometric.utils import add_self_loops, remove_self_loops

from swarmgnn.core.components import BackboneConfig
from swarmgnn.core.config import setting
from swarmgnn.core.graph import GraphBatch
from swarmgnn.models.few import softmax_few
from swarmgnn.models.mlp import ACTIVATION_NAMES, activation, make_mlp

CONVS = ("gcn", "graphconv", "gat", "gatv2", "transformer")
ATTENTION = ("gat", "gatv2", "transformer")  # take `heads` and `edge_attr` (edge_dim)
AGGRS = ("add", "mean", "max")


@dataclass
class GNNConfig(BackboneConfig):
    """Options of the `gnn` backbone.

    - `conv`: "gcn" (`GCNConv`), "graphconv" (`GraphConv`), "gat" (`GATConv`), "gatv2"
      (`GATv2Conv`) or "transformer" (`TransformerConv`).
    - `hidden`: output width of each convolution, e.g. `[32, 16, 8]`; `activation` follows each.
    - `head`: widths of an MLP applied to every node after the convolutions (Linear + activation
      each); empty for none.
    - `aggr`: neighbourhood aggregation of `graphconv` ("add", "mean", "max"). The other layers
      ignore it: GCN sums with degree normalization, the attention layers sum with attention weights.
    - `heads`: attention heads of gat, gatv2 and transformer, averaged (so widths stay `hidden`);
      ignored by gcn and graphconv.
    - `edge_features`: gat, gatv2 and transformer attend with the edge features (`edge_dim`);
      gcn and graphconv take one scalar weight per edge at most, so for them each layer learns
      `sigmoid(Linear(edge_attr))` as that weight. False: edge features are not used.
    - `self_loops`: each node is its own neighbour (gcn, gat, gatv2; the self-loop edge feature
      of gat/gatv2 is the mean of the node's incoming ones, as `GATConv` makes it). For gat/gatv2
      the backbone adds the loops once per forward pass rather than in every layer (same result,
      less work). Ignored by graphconv and transformer, which see a node's own state through
      their root weight.
    - `residual`: add a linear map of each node's own input to every layer's output: `residual`
      of gat/gatv2, `root_weight` of transformer, a Linear skip for gcn. graphconv always has
      its root weight, so for it this is ignored.

    A robot with no neighbours still gets an output from its own state whenever `self_loops`
    or `residual` reaches it (the defaults do for every conv).
    """

    name: ClassVar[str] = "gnn"
    description: ClassVar[str] = "stack of PyG convolutions (gcn, graphconv, gat, gatv2, transformer) + optional MLP"
    presets: ClassVar[dict[str, dict[str, Any]]] = {
        # The CNN-vs-GNN comparison's best: 3 TransformerConv layers of 32, then a 2-layer MLP head.
        "transformer_mlp": {"conv": "transformer", "hidden": [32, 32, 32], "head": [32, 32]},
    }

    conv: str = setting("gat", "graph convolution of every layer", choices=CONVS)
    hidden: tuple[int, ...] = setting((32, 32, 32), "output width of each convolution", ge=1, min_len=1)
    head: tuple[int, ...] = setting((), "widths of the MLP after the convolutions (empty: none)", ge=1)
    activation: str = setting("relu", "activation after each layer", choices=ACTIVATION_NAMES)
    aggr: str = setting("add", "neighbourhood aggregation of graphconv", choices=AGGRS)
    heads: int = setting(1, "attention heads of gat, gatv2 and transformer (averaged)", ge=1, le=64)
    edge_features: bool = setting(True, "use the edge features (attention input, or a learned edge weight)")
    self_loops: bool = setting(True, "each node is its own neighbour (gcn, gat, gatv2)")
    residual: bool = setting(True, "linear map of each node's own input added to every layer's output")

    def build(self, node_dim: int, edge_dim: int) -> nn.Module:
        return GNNBackbone(node_dim, edge_dim, self)


def _conv(config: GNNConfig, in_dim: int, out_dim: int, edge_dim: int) -> nn.Module:
    edge = edge_dim if config.edge_features else None
    if config.conv == "gcn":
        return GCNConv(in_dim, out_dim, add_self_loops=config.self_loops)
    if config.conv == "graphconv":
        return GraphConv(in_dim, out_dim, aggr=config.aggr)
    if config.conv in ("gat", "gatv2"):
        attention = GATConv if config.conv == "gat" else GATv2Conv
        return attention(
            in_dim,
            out_dim,
            heads=config.heads,
            concat=False,
            add_self_loops=False,  # added once by the backbone
            edge_dim=edge,
            residual=config.residual,
        )
    return TransformerConv(
        in_dim, out_dim, heads=config.heads, concat=False, edge_dim=edge, root_weight=config.residual
    )


def dense_gat(conv: GATConv, x: Tensor, self_loops: bool, edge_scores: Tensor | None = None) -> Tensor:
    """`conv` (a PyG `GATConv`) on complete graphs, with its own weights: `x [B, n, F]` -> `[B, n, C]`
    (`[B, n, H * C]` with `concat`), robot i attending to every robot j of its environment (and
    itself with `self_loops`); `edge_scores [B, H, n, n]` are the edge features' attention terms
    (`dense_edge_scores`), None without edge features. The same values as `conv` on the complete
    graph's edge list, to float rounding, from per-environment `[B, H, n, n]` attention and one
    batched matmul instead of gathers and scatters over the edges."""
    b, n, _ = x.shape
    heads, width = conv.heads, conv.out_channels
    res = conv.res(x) if conv.res is not None else None
    h = conv.lin(x).view(b, n, heads, width)
    src = (h * conv.att_src).sum(dim=-1).transpose(1, 2)  # [B, H, n]
    dst = (h * conv.att_dst).sum(dim=-1).transpose(1, 2)
    scores = dst.unsqueeze(-1) + src.unsqueeze(-2)  # [B, H, i, j]: j's message to i
    if edge_scores is not None:
        scores = scores + edge_scores
    scores = nn.functional.leaky_relu(scores, conv.negative_slope)
    if not self_loops:
        scores = scores.masked_fill(torch.eye(n, dtype=torch.bool, device=x.device), float("-inf"))
    weights = nn.functional.dropout(softmax_few(scores), p=conv.dropout, training=conv.training)
    out = weights @ h.transpose(1, 2)  # [B, H, n, C]
    out = out.transpose(1, 2).reshape(b, n, heads * width) if conv.concat else out.mean(dim=1)
    if res is not None:
        out = out + res
    if conv.bias is not None:
        out = out + conv.bias
    return out


def dense_edge_scores(conv: GATConv, edge_index: Tensor, edge_attr: Tensor, num_nodes: int, n: int) -> Tensor:
    """The edge features' attention terms of `conv` on a batch of complete teams of `n` robots
    (`num_nodes` in all), placed densely: `[B, H, n, n]`, entry (i, j) from edge j -> i of
    `edge_index [2, E]` (every ordered pair of an environment, and the self loops when the stack
    adds them; an absent pair gets 0, and the caller masks it)."""
    heads = conv.heads
    terms = (conv.lin_edge(edge_attr).view(-1, heads, conv.out_channels) * conv.att_edge).sum(dim=-1)  # [E, H]
    src, dst = edge_index
    position = dst * n + (src - torch.div(dst, n, rounding_mode="floor") * n)  # (env * n + i) * n + j
    dense = terms.new_zeros(num_nodes * n, heads).index_put((position,), terms)
    return dense.view(num_nodes // n, n, n, heads).permute(0, 3, 1, 2)


class GNNBackbone(nn.Module):
    """A stack of PyG convolutions (`config.conv`) with an activation after each, then `head`.

    Args:
        node_dim: F of `x [V, F]`. edge_dim: D of `edge_attr [E, D]`.

    `forward(graph) -> [V, out_dim]` for every node; `out_dim` is `head[-1]`, else `hidden[-1]`.
    A K-layer stack sees K hops: a node's output depends only on nodes at most K edges away.

    Modules: `convs` (the convolutions), `edge_weights` (gcn/graphconv with edge features:
    one `Linear(D, 1)` per layer), `skips` (gcn with `residual`: one `Linear` per layer),
    `head` (the MLP).

    On a batch of complete teams (`graph.complete_team`), `gat` runs as `dense_gat` per
    environment (edge features through `dense_edge_scores`): the same layer and weights, fewer
    and cheaper kernels.
    """

    def __init__(self, node_dim: int, edge_dim: int, config: GNNConfig) -> None:
        super().__init__()
        act = activation(config.activation)
        self.config = config
        self.convs = nn.ModuleList()
        widths = (node_dim, *config.hidden)
        for in_dim, out_dim in zip(widths[:-1], widths[1:], strict=True):
            self.convs.append(_conv(config, in_dim, out_dim, edge_dim))
        scalar_weights = config.conv in ("gcn", "graphconv") and config.edge_features
        self.edge_weights = nn.ModuleList(nn.Linear(edge_dim, 1) for _ in config.hidden) if scalar_weights else None
        gcn_skip = config.conv == "gcn" and config.residual
        self.skips = (
            nn.ModuleList(nn.Linear(i, o, bias=False) for i, o in zip(widths[:-1], widths[1:], strict=True))
            if gcn_skip
            else None
        )
        self.nonlinearity = act()
        self.head = make_mlp(config.hidden[-1], config.head, act, last_activation=True)
        self.out_dim = config.head[-1] if config.head else config.hidden[-1]
        self._edge_attr = config.edge_features and config.conv in ATTENTION
        self._add_loops = config.self_loops and config.conv in ("gat", "gatv2")
        self._dense_gat = config.conv == "gat"

    def forward(self, graph: GraphBatch) -> Tensor:
        n = graph.complete_team
        dense = self._dense_gat and n is not None and (self._add_loops or n > 1)
        h, edge_index = graph.x, graph.edge_index
        edge_attr = graph.edge_attr if self._edge_attr else None
        if self._add_loops and (edge_attr is not None or not dense):  # the dense kernel adds its own loops
            edge_index, edge_attr = remove_self_loops(edge_index, edge_attr)
            edge_index, edge_attr = add_self_loops(edge_index, edge_attr, fill_value="mean", num_nodes=graph.num_nodes)
        if dense:
            assert n is not None
            h = h.view(-1, n, h.shape[-1])
            for conv in self.convs:
                scores = None
                if edge_attr is not None:
                    scores = dense_edge_scores(conv, edge_index, edge_attr, graph.num_nodes, n)
                h = self.nonlinearity(dense_gat(conv, h, self._add_loops, scores))
            return self.head(h.reshape(graph.num_nodes, -1))
        for layer, conv in enumerate(self.convs):
            if self._edge_attr:
                out = conv(h, edge_index, edge_attr=edge_attr)
            elif self.edge_weights is not None:
                weight = torch.sigmoid(self.edge_weights[layer](graph.edge_attr)).squeeze(-1)
                out = conv(h, edge_index, edge_weight=weight)
            else:
                out = conv(h, edge_index)
            if self.skips is not None:
                out = out + self.skips[layer](h)
            h = self.nonlinearity(out)
        return self.head(h)
