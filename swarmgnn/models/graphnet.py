"""`graphnet` backbone: encode-process-decode Graph Network (one GN core block applied K times)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import torch
from torch import Tensor, nn
from torch_geometric.utils import scatter

from swarmgnn.core.components import BackboneConfig
from swarmgnn.core.config import setting
from swarmgnn.core.graph import GraphBatch
from swarmgnn.graphs.receptive import receptive_field
from swarmgnn.models.mlp import ACTIVATION_NAMES, activation, make_mlp

CORES = ("mlp", "linear")
AGGRS = ("mean", "sum", "max")


@dataclass
class GraphNetConfig(BackboneConfig):
    """Options of the `graphnet` backbone.

    - `core`: "mlp" (GN-MLP: edge update `MLP([edge, sender, receiver])`, aggregation `aggr`,
      node update `MLP([node, aggregated])`) or "linear" (GN-Linear: the message on an edge is
      its sender's latent, mean aggregation, node update one `Linear([node, aggregated])`; no
      learned edge function, so edge features are not used).
    - `latent`: width of node and edge latents (and of each decoded output).
    - `mlp_layers`: Linear layers in every MLP (encoders, core functions, decoder).
    - `steps`: K, how often the core (shared weights) is applied; the output sees K hops (K = 0:
      every node decoded from its own features alone).
    - `aggr`: "mean", "sum" or "max" over a node's incoming edges (GN-MLP; GN-Linear uses mean).
    - `out_dim`: width of the output layer.
    - `edge_features`: encode `edge_attr` into the initial edge latents (GN-MLP); False: they start at 0.
    - `layer_norm`: a `LayerNorm` after the encoders and the core's MLPs (not the decoder), so
      latents keep unit scale through the deep stack; without it a default-initialized GN-MLP
      passes almost nothing from a neighbour at the start of training.
    """

    name: ClassVar[str] = "graphnet"
    description: ClassVar[str] = "encode-process-decode Graph Network, GN-MLP or GN-Linear core applied K times"
    presets: ClassVar[dict[str, dict[str, Any]]] = {"gn_linear": {"core": "linear"}}

    core: str = setting("mlp", "core block: mlp (GN-MLP) or linear (GN-Linear)", choices=CORES)
    latent: int = setting(16, "width of node and edge latents", ge=1)
    mlp_layers: int = setting(3, "Linear layers in every MLP", ge=1, le=64)
    steps: int = setting(2, "K, applications of the core (hops seen; 0: each node decoded alone)", ge=0, le=256)
    aggr: str = setting("mean", "aggregation over incoming edges (GN-MLP)", choices=AGGRS)
    out_dim: int = setting(16, "width of the output layer", ge=1)
    activation: str = setting("relu", "activation of the MLPs", choices=ACTIVATION_NAMES)
    edge_features: bool = setting(True, "encode edge_attr into the initial edge latents (GN-MLP)")
    layer_norm: bool = setting(True, "LayerNorm after the encoders and the core's MLPs")

    def build(self, node_dim: int, edge_dim: int) -> nn.Module:
        return GraphNet(node_dim, edge_dim, self)


class GraphNet(nn.Module):
    """Encode-process-decode: encode nodes (and edges), apply the core K times, decode the
    encoded input and every step's node latents with one decoder, concatenate the K + 1
    decoded outputs `[V, (K+1) * latent]` and map them with `Linear + activation` to `out_dim`.

    Args:
        node_dim: F of `x [V, F]`. edge_dim: D of `edge_attr [E, D]`.

    `forward(graph) -> [V, out_dim]`; `forward_with_edges(graph)` also gives the final edge
    latents `[E, latent]` (GN-Linear: the sender's final node latent).
    """

    def __init__(self, node_dim: int, edge_dim: int, config: GraphNetConfig) -> None:
        super().__init__()
        act = activation(config.activation)
        self.config = config
        widths = (config.latent,) * config.mlp_layers

        def mlp(in_dim: int, norm: bool = config.layer_norm) -> nn.Sequential:
            layers = make_mlp(in_dim, widths, act, last_activation=False)
            return nn.Sequential(*layers, nn.LayerNorm(config.latent)) if norm else layers

        latent = config.latent
        self.node_encoder = mlp(node_dim)
        self.decoder = mlp(latent, norm=False)
        self.output = nn.Sequential(nn.Linear((config.steps + 1) * latent, config.out_dim), act())
        self.out_dim = config.out_dim
        self._reduce = "mean" if config.core == "linear" else config.aggr
        self.edge_encoder: nn.Module | None = None
        if config.core == "mlp":
            if config.edge_features:
                self.edge_encoder = mlp(edge_dim)
            self.edge_update: nn.Module = mlp(3 * latent)
            self.node_update: nn.Module = mlp(2 * latent)
        else:
            self.node_update = nn.Linear(2 * latent, latent)

    def forward(self, graph: GraphBatch) -> Tensor:
        return self.forward_with_edges(graph)[0]

    def forward_with_edges(self, graph: GraphBatch) -> tuple[Tensor, Tensor]:
        """`(node_out [V, out_dim], edge_latent [E, latent])` after K core steps."""
        src, dst = graph.edge_index
        h = self.node_encoder(graph.x)
        e = self._encode_edges(graph.edge_attr, h)
        decoded = [self.decoder(h)]
        for _ in range(self.config.steps):
            e, h = self._core(e, h, src, dst, graph.num_nodes)
            decoded.append(self.decoder(h))
        if self.config.core == "linear":
            e = h.index_select(0, src)
        return self.output(torch.cat(decoded, dim=-1)), e

    def forward_at(self, graph: GraphBatch, nodes: Tensor) -> Tensor:
        """`[T, out_dim]`: `forward(graph)[nodes]` for node ids `nodes [T]`, computing only their
        receptive field: step k updates only the nodes within K - k hops of `nodes` and the edges
        into them (`graphs.receptive`), and only the outputs at `nodes` are decoded. A mean or sum
        over incoming edges is one sparse (CSR) product with the edges grouped by target (GN-Linear:
        with the node latents directly, no `[E, latent]` messages). The same values as `forward`
        to float rounding."""
        steps = self.config.steps
        field = receptive_field(graph.edge_index, graph.num_nodes, nodes, steps)
        src, dst = field.edge_index
        h = self.node_encoder(graph.x.index_select(0, field.node_order))
        e = self._encode_edges(graph.edge_attr.index_select(0, field.edge_order), h)
        outputs = field.node_counts[steps]
        decoded = [self.decoder(h[:outputs])]
        sparse = self._reduce in ("mean", "sum")
        linear = self.config.core == "linear"
        positions = torch.arange(field.edge_counts[0], device=src.device)
        weights = field.edge_weights(mean=self._reduce == "mean")
        for k in range(1, steps + 1):
            edges, num_nodes = field.edge_counts[k], field.node_counts[k]
            if not sparse:
                e, h = self._core(e[:edges], h, src[:edges], dst[:edges], num_nodes)
            elif linear:  # the message is the sender's latent: aggregate the nodes themselves
                incoming = field.incoming(num_nodes, src[:edges], h.shape[0], weights)
                h = self._node_update(h, incoming @ h, num_nodes)
            else:
                e = self._edge_update(e[:edges], h, src[:edges], dst[:edges])
                incoming = field.incoming(num_nodes, positions[:edges], edges, weights)
                h = self._node_update(h, incoming @ e, num_nodes)
            decoded.append(self.decoder(h[:outputs]))
        return self.output(torch.cat(decoded, dim=-1)).index_select(0, field.target_rows)

    def _encode_edges(self, edge_attr: Tensor, h: Tensor) -> Tensor:
        """Initial edge latents `[E, latent]` (GN-MLP; GN-Linear has none: an empty `[E, 0]`)."""
        if self.config.core != "mlp":
            return edge_attr[:, :0]
        if self.edge_encoder is not None:
            return self.edge_encoder(edge_attr)
        return h.new_zeros(edge_attr.shape[0], self.config.latent)

    def _core(self, e: Tensor, h: Tensor, src: Tensor, dst: Tensor, num_nodes: int) -> tuple[Tensor, Tensor]:
        """One core step over edges `src, dst [E]` into the first `num_nodes` nodes of `h [V, latent]`:
        `(e' [E, latent], h' [num_nodes, latent])`."""
        if self.config.core == "mlp":
            e = self._edge_update(e, h, src, dst)
        else:
            e = h.index_select(0, src)
        aggregated = scatter(e, dst, dim=0, dim_size=num_nodes, reduce=self._reduce)
        return e, self._node_update(h, aggregated, num_nodes)

    def _node_update(self, h: Tensor, aggregated: Tensor, num_nodes: int) -> Tensor:
        """`node_update([h, aggregated])` of the first `num_nodes` nodes `[num_nodes, latent]`, its
        first layer as `W_h h + W_a aggregated + b` (no concatenation; same function, other rounding)."""
        first = self.node_update if isinstance(self.node_update, nn.Linear) else self.node_update[0]
        latent = self.config.latent
        z = torch.addmm(first.bias, h[:num_nodes], first.weight[:, :latent].t())
        z = z.addmm_(aggregated, first.weight[:, latent:].t())
        return z if first is self.node_update else self.node_update[1:](z)

    def _edge_update(self, e: Tensor, h: Tensor, src: Tensor, dst: Tensor) -> Tensor:
        """`edge_update([e, h[src], h[dst]])` with its first layer `W [e, h_s, h_d] + b` computed as
        `W_e e + (W_s h)[src] + (W_d h)[dst] + b`: the sender and receiver parts are projected once
        per node, not once per edge, and no `[E, 3 * latent]` input is built (same function, other
        rounding)."""
        first = self.edge_update[0]
        latent = self.config.latent
        w = first.weight
        z = torch.addmm(first.bias, e, w[:, :latent].t())
        z += (h @ w[:, latent : 2 * latent].t()).index_select(0, src)
        z += (h @ w[:, 2 * latent :].t()).index_select(0, dst)
        return self.edge_update[1:](z)
