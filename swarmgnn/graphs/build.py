"""Robot-only `GraphBatch`es for B environments: edges by topology, then edge features."""

from __future__ import annotations

from functools import lru_cache

import torch
from torch import Tensor

from swarmgnn.core.errors import ConfigError
from swarmgnn.core.graph import GraphBatch
from swarmgnn.graphs.checks import check_pos
from swarmgnn.graphs.features import edge_features
from swarmgnn.graphs.full import full_edges
from swarmgnn.graphs.knn import knn_edges
from swarmgnn.graphs.radius import radius_edges_with_stats, warn_dropped

TOPOLOGIES = ("full", "radius", "knn")


def build_graph(
    x: Tensor,
    pos: Tensor,
    topology: str,
    *,
    radius: float | None = None,
    k: int | None = None,
    loop: bool = False,
    vel: Tensor | None = None,
    max_neighbours: int | None = None,
) -> GraphBatch:
    """A robot-only `GraphBatch` for B environments.

    Args:
        x: `[B, N, F]` node features; pos: `[B, N, D]`; vel: `[B, N, D]` or None.
        topology: "full", "radius" (needs `radius`, optional `max_neighbours`) or "knn" (needs `k`).
    Returns:
        GraphBatch with x `[B N, F]`, edge_index `[2, E]` (sorted by target then source),
        edge_attr `[E, D + 1 (+ D)]` (see `edge_features`), pos `[B N, D]`, batch `[B N]`,
        node_type zeros `[B N]`, agent_index `[B, N]`.
    """
    check_pos(pos)
    if x.dim() != 3 or x.shape[:2] != pos.shape[:2]:
        raise ConfigError("x", f"expected [B, N, F] matching pos {tuple(pos.shape)}, got {tuple(x.shape)}")
    if vel is not None and vel.shape != pos.shape:
        raise ConfigError("vel", f"expected the shape of pos {tuple(pos.shape)}, got {tuple(vel.shape)}")
    b, n, d = pos.shape
    device = pos.device
    if topology == "full":
        edge_index = full_edges(b, n, loop=loop, device=device)
    elif topology == "radius":
        if radius is None:
            raise ConfigError("radius", "required for topology 'radius'")
        edge_index, dropped = radius_edges_with_stats(pos, radius, loop=loop, max_neighbours=max_neighbours)
        if dropped:
            warn_dropped(dropped, max_neighbours)
    elif topology == "knn":
        if k is None:
            raise ConfigError("k", "required for topology 'knn'")
        edge_index = knn_edges(pos, k, loop=loop)
    else:
        raise ConfigError("topology", f"unknown topology {topology!r}; allowed: {', '.join(TOPOLOGIES)}")
    flat_pos = pos.reshape(b * n, d)
    flat_vel = None if vel is None else vel.reshape(b * n, d)
    batch, agent_index = _robot_layout(b, n, str(device))
    return GraphBatch(
        x=x.reshape(b * n, -1),
        edge_index=edge_index,
        edge_attr=edge_features(flat_pos, edge_index, flat_vel),
        pos=flat_pos,
        batch=batch,
        node_type=torch.zeros_like(batch),
        agent_index=agent_index,
    )


@lru_cache(maxsize=32)
def _robot_layout(b: int, n: int, device: str) -> tuple[Tensor, Tensor]:
    """`batch [B N]` (each node's environment) and `agent_index [B, N]` (node ids)."""
    batch = torch.arange(b, device=device).repeat_interleave(n)
    return batch, torch.arange(b * n, device=device).view(b, n)
