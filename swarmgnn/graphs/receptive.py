"""The receptive field of K rounds of message passing that end at a set of nodes: which nodes and
edges each round must compute for those nodes' outputs, laid out so that every round's share is a
prefix of one node order and one edge order (views, no gather per round)."""

from __future__ import annotations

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

    Attributes:
        node_order: `[V']` original ids of the nodes within K hops, by distance (stable: ties keep
            id order).
        node_counts: K + 1 ints, `node_counts[k]` = nodes within K - k hops (`node_counts[K]`: the
            distinct targets).
        edge_order: `[E']` original ids of the edges whose target is within K - 1 hops, by that
            distance (stable: the edges into one node keep their order, so sums over them add in
            the same order as over the whole graph).
        edge_counts: K + 1 ints, `edge_counts[k]` = edges into nodes within K - k hops (k >= 1;
            `edge_counts[0]` = E', the edges round 1 reads).
        edge_index: `[2, E']` the kept edges in new node ids.
        target_rows: `[T]` the row of each entry of `targets` in `node_order` (repeats allowed).
    """

    node_order: Tensor
    node_counts: tuple[int, ...]
    edge_order: Tensor
    edge_counts: tuple[int, ...]
    edge_index: Tensor
    target_rows: Tensor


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

    target_distance = distance.index_select(0, dst)
    sorted_target_distance, edge_order = torch.sort(target_distance, stable=True)
    edges_within = torch.cumsum(torch.bincount(sorted_target_distance, minlength=hops + 1)[:hops], 0).tolist()
    kept = edges_within[-1] if hops else 0
    edge_counts = (kept, *(edges_within[hops - k] for k in range(1, hops + 1)))
    edge_order = edge_order[:kept]
    relabelled = new_id[edge_index[:, edge_order]]
    return ReceptiveField(node_order, node_counts, edge_order, edge_counts, relabelled, new_id[targets])
