"""Per-robot observations, team cost and team metrics of the point-mass flocking task.

Sign convention (as in the CoRL'19 setup, gym-flock's `diff = x_i - x_j`): every
difference is the robot's own state minus its neighbour's, `dx = x_i - x_j`,
`dvx = vx_i - vx_j`. All functions are batched over the B environments and take the
communication graph as `edge_index [2, E]` over flattened ids `b * N + i`
(source j -> target i).
"""

from __future__ import annotations

import torch
from torch import Tensor

from swarmgnn.graphs import knn_edges
from swarmgnn.graphs.delayed import incoming_mean
from swarmgnn.graphs.distance import squared_norm

OBS_DIM = 6
AGGREGATIONS = ("sum", "mean")


def local_features(pos: Tensor, vel: Tensor, edge_index: Tensor, aggregation: str = "mean") -> Tensor:
    """[dvx, dx/s^2, dx/s, dvy, dy/s^2, dy/s] over each robot's neighbours, s = dx^2 + dy^2.

    Summed over the neighbours (gym-flock: the local controller is then a linear function of
    the observation), or with `aggregation="mean"` divided by the degree. A neighbour at distance
    0 adds 0 to the 1/s terms (as a robot does to its own in gym-flock), not an infinity.

    Args:
        pos, vel: `[B, N, 2]`. edge_index: `[2, E]` (neighbour j -> robot i).
    Returns:
        `[B, N, 6]`; zeros for robots without neighbours.
    """
    b, n, _ = pos.shape
    src, dst = edge_index[0], edge_index[1]
    flat_pos, flat_vel = pos.reshape(b * n, 2), vel.reshape(b * n, 2)
    dp = flat_pos[dst] - flat_pos[src]
    dv = flat_vel[dst] - flat_vel[src]
    s = squared_norm(dp).unsqueeze(-1)
    safe = torch.where(s > 0, s, torch.ones_like(s))
    inv4 = torch.where(s > 0, dp / (safe * safe), torch.zeros_like(dp))
    inv2 = torch.where(s > 0, dp / safe, torch.zeros_like(dp))
    per_edge = torch.stack([dv[:, 0], inv4[:, 0], inv2[:, 0], dv[:, 1], inv4[:, 1], inv2[:, 1]], dim=-1)
    if aggregation == "mean":
        return incoming_mean(per_edge, edge_index, b * n).view(b, n, OBS_DIM)
    summed = torch.zeros(b * n, OBS_DIM, dtype=per_edge.dtype, device=per_edge.device)
    return summed.index_add_(0, dst, per_edge).view(b, n, OBS_DIM)


def velocity_variance(vel: Tensor) -> Tensor:
    """Team cost `[B]`: var(vx) + var(vy) over the N robots (population variance)."""
    return vel.var(dim=1, unbiased=False).sum(-1)


def degrees(edge_index: Tensor, num_nodes: int) -> Tensor:
    """In-degree `[V]` of each flattened node."""
    out = torch.zeros(num_nodes, dtype=torch.long, device=edge_index.device)
    return out.index_add_(0, edge_index[1], torch.ones_like(edge_index[1]))


def is_connected(edge_index: Tensor, num_envs: int, n_agents: int) -> Tensor:
    """`[B]` bool: is each environment's graph connected (undirected view)?

    Label propagation over the sparse edges: every node takes the smallest label among
    itself and its neighbours until nothing changes (at most N rounds, each O(E)).
    """
    v = num_envs * n_agents
    labels = torch.arange(v, device=edge_index.device)
    src = torch.cat([edge_index[0], edge_index[1]])
    dst = torch.cat([edge_index[1], edge_index[0]])
    for _ in range(n_agents):
        new = labels.scatter_reduce(0, dst, labels[src], reduce="amin", include_self=True)
        if torch.equal(new, labels):
            break
        labels = new
    per_env = labels.view(num_envs, n_agents)
    return (per_env == per_env[:, :1]).all(dim=1)


def nearest_distances(pos: Tensor) -> Tensor:
    """Distance from each robot to its nearest other robot `[B, N]` (inf for N = 1).

    From the 1-nearest-neighbour graph (`knn_edges`: a cell list for large teams), so the
    cost grows with N, not N^2.
    """
    b, n, d = pos.shape
    out = pos.new_full((b * n,), float("inf"))
    if n > 1:
        edges = knn_edges(pos, 1)  # exactly one source per target
        flat = pos.reshape(b * n, d)
        out[edges[1]] = torch.linalg.vector_norm(flat[edges[0]] - flat[edges[1]], dim=-1)
    return out.view(b, n)
