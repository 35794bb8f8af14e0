"""Per-robot observations, team cost and team metrics of the point-mass flocking task.

Sign convention (as in the CoRL'19 setup, gym-flock's `diff = x_i - x_j`): every
difference is the robot's own state minus its neighbour's, `dx = x_i - x_j`,
`dvx = vx_i - vx_j`. All functions are batched over the B environments and take the
communication graph as `edge_index [2, E]` over flattened ids `b * N + i`
(source j -> target i).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
from torch import Tensor

from swarmgnn.graphs import knn_edges
from swarmgnn.graphs.distance import squared_norm

OBS_DIM = 6
AGGREGATIONS = ("sum", "mean")
_COMPILED_DTYPES = {torch.float32: np.float32, torch.float64: np.float64}


class NeighbourSums(NamedTuple):
    """Sums over each robot's incoming communication edges (neighbour j -> robot i), from one
    pass over the edges (`neighbour_sums`).

    Attributes:
        features: `[B, N, 6]` the summed local features (`local_features` with "sum").
        grad: `[B, N, 2]` `sum_j grad_{p_i} U(|p_i - p_j|)` (`potential_gradient`; nan for a
            neighbour at distance 0).
        degree: `[B, N]` the number of neighbours, in the dtype of the positions.
        close_pairs: `[B]` int64, the pairs (each once) closer than `close_dist`.
    """

    features: Tensor
    grad: Tensor
    degree: Tensor
    close_pairs: Tensor

    @property
    def dv(self) -> Tensor:
        """`[B, N, 2]` `sum_j (v_i - v_j)`: the velocity columns of `features`."""
        return self.features[..., 0::3]


def potential_gradient(dp: Tensor, s: Tensor) -> Tensor:
    """grad_{p_i} U of the flocking potential U(r) = 1/r^2 + log(r^2), for pair differences
    `dp = p_i - p_j` `[..., 2]` and squared distances `s` `[...]`, in gym-flock's order of
    operations: `-2 dp / (s s) + 2 dp / s`."""
    s = s.unsqueeze(-1)
    return -2.0 * (dp / (s * s)) + 2.0 * (dp / s)


def neighbour_sums(pos: Tensor, vel: Tensor, edge_index: Tensor, close_dist: float = 0.0) -> NeighbourSums:
    """The local features, the potential gradient, the degrees and the close pairs over the
    communication graph, each edge's differences computed once: a compiled pass over the edges
    for CPU float32/float64 tensors (`sums_kernel`), `neighbour_sums_torch` elsewhere (the same
    bits).

    Args:
        pos, vel: `[B, N, 2]`. edge_index: `[2, E]` (neighbour j -> robot i), both directions of
            every pair. close_dist: pairs with `s < close_dist^2` count as close.
    """
    scalar = _COMPILED_DTYPES.get(pos.dtype)
    if pos.device.type != "cpu" or scalar is None or vel.dtype != pos.dtype:
        return neighbour_sums_torch(pos, vel, edge_index, close_dist)
    from swarmgnn.envs.flocking.sums_kernel import edge_sums

    b, n, _ = pos.shape
    features = pos.new_empty(b, n, OBS_DIM)
    grad, degree = pos.new_empty(b, n, 2), pos.new_empty(b, n)
    close_pairs = torch.empty(b, dtype=torch.long)
    edge_sums(
        pos.detach().reshape(b * n, 2).contiguous().numpy(),
        vel.detach().reshape(b * n, 2).contiguous().numpy(),
        edge_index[0].contiguous().numpy(),
        edge_index[1].contiguous().numpy(),
        n,
        scalar(2.0),
        scalar(close_dist * close_dist),
        features.view(b * n, OBS_DIM).numpy(),
        grad.view(b * n, 2).numpy(),
        degree.view(b * n).numpy(),
        close_pairs.numpy(),
    )
    return NeighbourSums(features, grad, degree, close_pairs)


def neighbour_sums_torch(pos: Tensor, vel: Tensor, edge_index: Tensor, close_dist: float = 0.0) -> NeighbourSums:
    """`neighbour_sums` in torch (any device): the per-edge terms, then `index_add_` per target."""
    b, n, _ = pos.shape
    src, dst = edge_index[0], edge_index[1]
    flat_pos, flat_vel = pos.reshape(b * n, 2), vel.reshape(b * n, 2)
    dp = flat_pos[dst] - flat_pos[src]
    dv = flat_vel[dst] - flat_vel[src]
    s = squared_norm(dp)
    grad = potential_gradient(dp, s)
    positive = (s > 0).unsqueeze(-1)
    inv4 = torch.where(positive, dp / (s * s).unsqueeze(-1), torch.zeros_like(dp))
    inv2 = torch.where(positive, dp / s.unsqueeze(-1), torch.zeros_like(dp))
    per_edge = torch.stack([dv[:, 0], inv4[:, 0], inv2[:, 0], dv[:, 1], inv4[:, 1], inv2[:, 1]], dim=-1)
    features = pos.new_zeros(b * n, OBS_DIM).index_add_(0, dst, per_edge)
    grad_sum = pos.new_zeros(b * n, 2).index_add_(0, dst, grad)
    degree = pos.new_zeros(b * n).index_add_(0, dst, torch.ones_like(s))
    close = (src < dst) & (s < close_dist * close_dist)
    close_pairs = torch.zeros(b, dtype=torch.long, device=pos.device).index_add_(
        0, dst[close] // n, torch.ones_like(dst[close])
    )
    return NeighbourSums(features.view(b, n, OBS_DIM), grad_sum.view(b, n, 2), degree.view(b, n), close_pairs)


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
    return aggregate(neighbour_sums(pos, vel, edge_index), aggregation)


def aggregate(sums: NeighbourSums, aggregation: str) -> Tensor:
    """The local features `[B, N, 6]` from `neighbour_sums`: the sums, or with "mean" divided by
    the degree (zeros without neighbours)."""
    if aggregation == "mean":
        return sums.features / sums.degree.clamp_min(1.0).unsqueeze(-1)
    return sums.features


def velocity_variance(vel: Tensor) -> Tensor:
    """Team cost `[B]`: var(vx) + var(vy) over the N robots (population variance, two passes:
    the mean, then the mean squared deviation)."""
    deviation = vel - vel.mean(dim=1, keepdim=True)
    return (deviation * deviation).mean(dim=1).sum(-1)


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
