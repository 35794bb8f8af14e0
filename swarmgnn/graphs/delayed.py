"""Delayed multi-hop aggregation: K levels of neighbour means, one step of delay per hop.

Each robot i keeps K levels. At step t

    z0_i(t) = x_i(t)
    zk_i(t) = mean over neighbours j of i in the graph at time t of z(k-1)_j(t-1),   k = 1..K-1

so level k reaches k hops and is k steps old: what a robot has when, every step, it
sends its neighbours its current levels and hears theirs from the last step. A robot with
no neighbours gets zeros; at the start of an episode the levels of the step before are
zeros (no message has arrived yet).

`DelayedAggregation` is sparse and batched over the B environments (a scatter over the
edges, flattened node ids `b * N + i`): each step costs O(B * E * K * F) and the state is
O(B * N * K * F). `dense_delayed_step` is the dense operator of the original code (a
normalized N x N adjacency per environment, matrix products per level), kept only as the
reference for tests and `swarmgnn bench flocking`.
"""

from __future__ import annotations

import torch
from torch import Tensor

from swarmgnn.core.errors import ConfigError


def incoming_mean(edge_values: Tensor, edge_index: Tensor, num_nodes: int) -> Tensor:
    """Mean of per-edge values over each node's incoming edges.

    Args:
        edge_values: `[E, C]`, one row per edge of `edge_index [2, E]` (source, target).
        num_nodes: V.
    Returns:
        `[V, C]`; zeros for nodes without incoming edges.
    """
    dst = edge_index[1]
    total = edge_values.new_zeros(num_nodes, edge_values.shape[1]).index_add_(0, dst, edge_values)
    degree = edge_values.new_zeros(num_nodes).index_add_(0, dst, torch.ones_like(dst, dtype=edge_values.dtype))
    return total / degree.clamp_min(1.0).unsqueeze(-1)


def neighbour_mean(values: Tensor, edge_index: Tensor) -> Tensor:
    """Mean over each node's in-neighbours (sources of its incoming edges).

    Args:
        values: `[V, C]` node values.
        edge_index: `[2, E]` (source, target) node ids.
    Returns:
        `[V, C]`; zeros for nodes without incoming edges. CPU float32/float64 values go through
        one compiled pass over the edges (`mean_kernel`, the same bits).
    """
    if values.device.type == "cpu" and values.dtype in (torch.float32, torch.float64):
        from swarmgnn.graphs.mean_kernel import neighbour_mean_into

        out = torch.empty_like(values, memory_format=torch.contiguous_format)
        src, dst = edge_index[0].contiguous(), edge_index[1].contiguous()
        neighbour_mean_into(values.detach().contiguous().numpy(), src.numpy(), dst.numpy(), out.numpy())
        return out
    return incoming_mean(values.index_select(0, edge_index[0]), edge_index, values.shape[0])


class DelayedAggregation:
    """The K delayed levels of B environments of N robots with F features each.

    Args:
        levels: K >= 1 (K = 1 is the robot's own features only).
        num_envs: B. n_agents: N. features: F.
    """

    def __init__(
        self,
        levels: int,
        num_envs: int,
        n_agents: int,
        features: int,
        device: str | torch.device = "cpu",
        dtype: torch.dtype = torch.float32,
    ) -> None:
        if not isinstance(levels, int) or levels < 1:
            raise ConfigError("levels", f"must be an integer >= 1, got {levels!r}")
        self.levels = levels
        self.num_envs, self.n_agents, self.features = num_envs, n_agents, features
        self.state = torch.zeros(num_envs, n_agents, levels, features, device=device, dtype=dtype)

    @property
    def out_dim(self) -> int:
        return self.levels * self.features

    def state_dict(self) -> dict[str, Tensor]:
        """The levels of the last step, `levels [B, N, K, F]` (a copy)."""
        return {"levels": self.state.clone()}

    def load_state_dict(self, state: dict[str, Tensor]) -> None:
        """Continue from `state_dict()` of an aggregation of the same sizes."""
        levels = state["levels"]
        if levels.shape != self.state.shape:
            raise ValueError(f"delayed levels of shape {tuple(levels.shape)}; this one holds {tuple(self.state.shape)}")
        self.state = levels.to(device=self.state.device, dtype=self.state.dtype).clone()

    def reset(self, mask: Tensor | None = None) -> None:
        """Forget the levels of all environments, or of those where `mask [B]` is set."""
        # Not in place: observations handed out earlier may be views of the state.
        if mask is None:
            self.state = torch.zeros_like(self.state)
        else:
            self.state = self.state.clone()
            self.state[mask] = 0.0

    def restart(self, mask: Tensor, x: Tensor) -> Tensor:
        """Start new episodes where `mask [B]` is set, with first observations `x [B, N, F]`.

        Their levels become `[x, 0, ..., 0]` (no message has arrived yet); the other
        environments keep theirs. Returns all levels `[B, N, K * F]`.
        """
        self.state = self.state.clone()
        self.state[mask] = 0.0
        self.state[mask, :, 0] = x[mask]
        b, n, k, f = self.state.shape
        return self.state.reshape(b, n, k * f)

    def step(self, x: Tensor, edge_index: Tensor) -> Tensor:
        """Advance one step with the new observations and the graph at this step.

        Args:
            x: `[B, N, F]` the robots' own features at time t.
            edge_index: `[2, E]` the communication graph at time t over ids `b * N + i`.
        Returns:
            `[B, N, K * F]`: levels 0..K-1 side by side (level k in columns k*F..(k+1)*F).
        """
        b, n, f = x.shape
        new = torch.empty_like(self.state)
        new[:, :, 0] = x
        if self.levels > 1:
            previous = self.state[:, :, : self.levels - 1].reshape(b * n, (self.levels - 1) * f)
            new[:, :, 1:] = neighbour_mean(previous, edge_index).view(b, n, self.levels - 1, f)
        self.state = new
        return new.reshape(b, n, self.levels * f)


def normalized_adjacency(edge_index: Tensor, num_envs: int, n_agents: int) -> Tensor:
    """Dense row-normalized adjacency `[B, N, N]`: S[b, i, j] = 1/deg(i) when j -> i is an edge."""
    b, n = num_envs, n_agents
    adj = torch.zeros(b, n, n, device=edge_index.device)
    src, dst = edge_index[0], edge_index[1]
    adj[dst // n, dst % n, src % n] = 1.0
    return adj / adj.sum(-1, keepdim=True).clamp_min(1.0)


def dense_delayed_step(state: Tensor, x: Tensor, operator: Tensor) -> Tensor:
    """Reference: one step of the delayed levels with dense operator products.

    Args:
        state: `[B, N, K, F]` the levels of the step before.
        x: `[B, N, F]` own features now. operator: `[B, N, N]` normalized adjacency now.
    Returns:
        the new levels `[B, N, K, F]`.
    """
    levels = [x] + [torch.bmm(operator, state[:, :, k - 1]) for k in range(1, state.shape[2])]
    return torch.stack(levels, dim=2)
