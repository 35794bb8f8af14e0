"""The receptive field of K rounds of message passing that end at a set of nodes: which nodes and
edges each round must compute for those nodes' outputs, laid out so that every round's share is a
prefix of one node order and one edge order (views, no gather per round), and the edges grouped
by target so that a round's sum or mean over incoming edges is one sparse (CSR) product."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import torch
from torch import Tensor


@dataclass(frozen=True)
class ReceptiveField:
    """Nodes and edges that K rounds of message passing (source -> target) need for the outputs at
    `targets`, sorted by their hop distance to the targets.

    A node at distance d (the fewest edges on a directed path from it to a target) matters to the
    targets' round-k latents only while d <= K - k. Nodes are listed nearest first, so the nodes a
    round k in 0..K computes are `node_order[:node_counts[k]]`, and the edges into them (every edge
    whose target is at distance <= K - k) `edge_index[:, :edge_counts[k]]`, in the new node ids.
    The edges are sorted by their target's new id, so `row_offsets[:n + 1]` are the CSR row
    pointers of the edges into the first n nodes.

    Attributes:
        node_order: `[V']` original ids of the nodes within K hops, by distance (stable: ties keep
            id order).
        node_counts: K + 1 ints, `node_counts[k]` = nodes within K - k hops (`node_counts[K]`: the
            distinct targets).
        edge_order: `[E']` original ids of the edges whose target is within K - 1 hops, by their
            target's new id (stable: the edges into one node keep their order, so sums over them
            add in the same order as over the whole graph).
        edge_counts: K + 1 ints, `edge_counts[k]` = edges into nodes within K - k hops (k >= 1;
            `edge_counts[0]` = E', the edges round 1 reads).
        edge_index: `[2, E']` the kept edges in new node ids.
        row_offsets: `[V' + 1]` where the edges into each node start in `edge_index` (CSR pointers).
        target_rows: `[T]` the row of each entry of `targets` in `node_order` (repeats allowed).
    """

    node_order: Tensor
    node_counts: tuple[int, ...]
    edge_order: Tensor
    edge_counts: tuple[int, ...]
    edge_index: Tensor
    row_offsets: Tensor
    target_rows: Tensor

    def edge_weights(self, mean: bool) -> Tensor:
        """`[E']` the weight of each kept edge in a sum (1) or a mean (1 / its target's in-degree)."""
        counts = self.row_offsets[1:] - self.row_offsets[:-1]
        if not mean:
            return torch.ones(self.edge_order.numel(), device=counts.device)
        return (1.0 / counts.clamp_min(1).float()).index_select(0, self.edge_index[1])

    def incoming(self, nodes: int, columns: Tensor, width: int, weights: Tensor) -> Tensor:
        """`[nodes, width]` sparse CSR matrix of the edges into the first `nodes` nodes: row i holds,
        for each edge into node i (in edge order), its weight (`edge_weights`) at column
        `columns[edge]`. `columns`: the first `row_offsets[nodes]` edges' columns (their source
        node ids, or their own positions to sum edge values)."""
        rows = self.row_offsets[: nodes + 1]
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Sparse CSR tensor support is in beta state")
            return torch.sparse_csr_tensor(
                rows, columns, weights[: columns.numel()], size=(nodes, width), check_invariants=False
            )


def receptive_field(edge_index: Tensor, num_nodes: int, targets: Tensor, hops: int) -> ReceptiveField:
    """The `ReceptiveField` of `hops` rounds over `edge_index [2, E]` ending at `targets [T]` (node
    ids; repeats allowed). Breadth-first search backwards along the edges, one hop per iteration,
    stopping early once nothing new is reached."""
    src, dst = edge_index
    device = edge_index.device
    unreached = hops + 1
    distance = torch.full((num_nodes,), unreached, dtype=torch.long, device=device)
    distance[targets] = 0
    for level in range(hops):
        into_level = distance.index_select(0, dst) == level
        sources = src[into_level]
        fresh = sources[distance.index_select(0, sources) > level + 1]
        if fresh.numel() == 0:
            break
        distance[fresh] = level + 1
    sorted_distance, node_order = torch.sort(distance, stable=True)
    per_distance = torch.bincount(sorted_distance, minlength=hops + 2)[: hops + 1]
    within = torch.cumsum(per_distance, 0).tolist()  # within[d] = nodes at distance <= d
    node_counts = tuple(within[hops - k] for k in range(hops + 1))
    node_order = node_order[: node_counts[0]]
    new_id = torch.full((num_nodes,), -1, dtype=torch.long, device=device)
    new_id[node_order] = torch.arange(node_order.numel(), device=device)

    # Edges into a node beyond K - 1 hops get the key V' (after every kept edge) and are cut off.
    target_id = new_id.index_select(0, dst)
    target_key = torch.where(distance.index_select(0, dst) < hops, target_id, node_order.numel())
    sorted_key, edge_order = torch.sort(target_key, stable=True)
    per_target = torch.bincount(sorted_key, minlength=node_order.numel() + 1)[: node_order.numel()]
    row_offsets = torch.zeros(node_order.numel() + 1, dtype=torch.long, device=device)
    torch.cumsum(per_target, 0, out=row_offsets[1:])
    offsets = row_offsets.tolist()
    edge_counts = tuple(offsets[node_counts[max(k, 1)]] if hops else 0 for k in range(hops + 1))
    edge_order = edge_order[: edge_counts[0]]
    relabelled = new_id[edge_index[:, edge_order]]
    return ReceptiveField(node_order, node_counts, edge_order, edge_counts, relabelled, row_offsets, new_id[targets])
