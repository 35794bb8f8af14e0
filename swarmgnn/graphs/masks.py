"""Communication masks for robustness studies: drop edges at random (packet loss) or by a mask."""

from __future__ import annotations

from dataclasses import replace

import torch
from torch import Tensor

from swarmgnn.core.errors import ConfigError
from swarmgnn.core.graph import GraphBatch


def mask_edges(edge_index: Tensor, mask: Tensor, edge_attr: Tensor | None = None) -> tuple[Tensor, Tensor | None]:
    """Keeps the edges where `mask` is True.

    Args:
        edge_index: `[2, E]`; mask: `[E]` bool; edge_attr: `[E, D]` or None.
    Returns:
        `(edge_index [2, E'], edge_attr [E', D] or None)`, in the original edge order.
    """
    if mask.dtype != torch.bool or mask.shape != (edge_index.shape[1],):
        expected = f"a bool tensor [{edge_index.shape[1]}]"
        raise ConfigError("mask", f"expected {expected}, got {tuple(mask.shape)} {mask.dtype}")
    keep = mask.nonzero().squeeze(1)
    kept_attr = None if edge_attr is None else edge_attr.index_select(0, keep)
    return edge_index.index_select(1, keep), kept_attr


def drop_edges(
    edge_index: Tensor,
    p: float,
    generator: torch.Generator | None = None,
    edge_attr: Tensor | None = None,
) -> tuple[Tensor, Tensor | None]:
    """Drops each edge independently with probability `p` (packet loss on every link).

    Directed: j -> i and i -> j are dropped independently, like two separate transmissions.
    Reproducible with a seeded `generator` (on the device of `edge_index`).

    Returns:
        `(edge_index [2, E'], edge_attr [E', D] or None)`, in the original edge order.
    """
    if not 0.0 <= p <= 1.0:
        raise ConfigError("p", f"drop probability must be in [0, 1], got {p}")
    n_edges = edge_index.shape[1]
    keep = torch.rand(n_edges, generator=generator, device=edge_index.device) >= p
    return mask_edges(edge_index, keep, edge_attr)


def drop_graph_edges(graph: GraphBatch, p: float, generator: torch.Generator | None = None) -> GraphBatch:
    """A new `GraphBatch` with each edge (and its features) dropped with probability `p`."""
    edge_index, edge_attr = drop_edges(graph.edge_index, p, generator, graph.edge_attr)
    return replace(graph, edge_index=edge_index, edge_attr=edge_attr, complete_team=None)


def mask_graph_edges(graph: GraphBatch, mask: Tensor) -> GraphBatch:
    """A new `GraphBatch` with only the edges where `mask [E]` is True."""
    edge_index, edge_attr = mask_edges(graph.edge_index, mask, graph.edge_attr)
    return replace(graph, edge_index=edge_index, edge_attr=edge_attr, complete_team=None)
