"""Flocking experts of the point-mass task (Tolstaya et al., CoRL 2019; Tanner et al. 2003), as gym-flock has them.

Per robot the acceleration is

    u_i = - sum_j (v_i - v_j) - sum_j grad_{p_i} U(|p_i - p_j|),   U(r) = 1/r^2 + log(r^2),

with s = r^2 and grad_{p_i} U = -2 (p_i - p_j) / s^2 + 2 (p_i - p_j) / s, clipped to +-`clip`
(default: the env's `accel_scale`, which is gym-flock's +-10) and divided by `accel_scale` to give
actions in [-1, 1].

- **centralized** (`flocking_central`): velocity consensus over every robot of the team,
  `sum_j (v_i - v_j) = N (v_i - mean v)` (O(N)), and the potential over the robots within the
  communication radius only — gym-flock's `potential()` holds U constant beyond r, so its
  gradient is 0 there. Its `potential_grad` compares s with r rather than r^2 (the same at r = 1,
  a cutoff at sqrt(r) elsewhere): `cutoff="sqrt_radius"` replays that exactly
  (`flocking_central_sqrt_r`). `cutoff="all_pairs"` sums the potential over every pair, dense
  O(N^2) (`flocking_central_all_pairs`).
- **local** (`flocking_local`): both sums over the neighbours only (gym-flock's adjacency,
  s < r^2), and the potential cutoff on top.
- **cohesive** (`flocking_cohesive`, not gym-flock's): the centralized expert with the potential
  `U_a(r) = a^2/r^2 + log(r^2)`, whose minimum is at `a = spacing * r` instead of 1: within the
  radius it repels below `a` and attracts between `a` and r. gym-flock's U (a = 1) has its
  minimum at or beyond r = 1, so within the radius it only repels: it spreads every
  neighbourhood out toward distance 1, and the velocity variance pays for that spreading while
  the velocities align. With a < r the flock settles denser and the cost is lower, for the
  expert and for the K-hop policies that imitate it; its gradient is a linear function of the
  summed features (`sum dp/s^2`, `sum dp/s`) every robot observes
  (docs/results/flocking_delayed.md, "A cohesive teacher").

The sums run over the env's communication graph (`state["comm_edges"]`, neighbour j -> robot i,
s < r^2), so both experts cost O(B (N + E)); a cutoff beyond the graph builds its own radius graph.
They read the env's `state()`: `pos`, `vel` `[B, N, 2]`, `comm_radius`, `accel_scale` `[B]`, and
when the env provides them `comm_edges` `[2, E]` and the sums over those edges, `comm_dv_sum` and
`comm_grad_sum` `[B, N, 2]` and `comm_feature_sum` `[B, N, 6]` (the point_flocking env computes
them with its observation, `envs.flocking.features.neighbour_sums`; without them the experts
compute the same sums).
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from swarmgnn.core.errors import ConfigError
from swarmgnn.core.spaces import ActionSpace, ContinuousActions
from swarmgnn.envs.flocking.features import neighbour_sums, potential_gradient
from swarmgnn.graphs import open_radius_edges, radius_edges
from swarmgnn.graphs.distance import squared_norm

CUTOFFS = ("radius", "sqrt_radius", "all_pairs")


def potential(r: Tensor, minimum: float = 1.0) -> Tensor:
    """U(r) = a^2/r^2 + log(r^2) with a = `minimum`, where U is least (gym-flock's a = 1), elementwise."""
    return minimum**2 / r**2 + torch.log(r**2)


def consensus_all(vel: Tensor) -> Tensor:
    """`sum_j (v_i - v_j)` over the whole team `[B, N, 2]`: `N v_i - sum_j v_j`."""
    return vel.shape[1] * vel - vel.sum(dim=1, keepdim=True)


def dense_potential_sum(pos: Tensor) -> Tensor:
    """`sum_{j != i} grad U` over every pair `[B, N, 2]` (O(B N^2) memory)."""
    dp = pos.unsqueeze(2) - pos.unsqueeze(1)  # [B, N, N, 2]: p_i - p_j
    s = squared_norm(dp)
    s.diagonal(dim1=1, dim2=2).fill_(math.inf)
    return potential_gradient(dp, s).sum(2)


def comm_sums(state: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
    """`(sum_j (v_i - v_j), sum_j grad U)` `[B, N, 2]` each over the communication graph (s < r^2):
    the state's `comm_dv_sum` and `comm_grad_sum` where it has them, else computed from its
    `comm_edges` (or a radius graph of its own)."""
    if "comm_grad_sum" in state:
        return state["comm_dv_sum"], state["comm_grad_sum"]
    sums = neighbour_sums(state["pos"], state["vel"], _comm_edges(state))
    return sums.dv, sums.grad


def _comm_edges(state: dict[str, Tensor]) -> Tensor:
    """The communication edges `[2, E]` (s < r^2): the state's, or a radius graph of its own."""
    edges = state.get("comm_edges")
    if edges is None:
        edges = open_radius_edges(state["pos"], float(state["comm_radius"][0]))
    return edges


def spaced_grad_sum(state: dict[str, Tensor], minimum: float) -> Tensor:
    """`sum_j grad U_a` `[B, N, 2]` over the communication graph for `U_a = a^2/r^2 + log(r^2)`,
    a = `minimum`: `-2 a^2 sum dp/s^2 + 2 sum dp/s`, from the summed local features
    (`[dvx, dx/s^2, dx/s, dvy, dy/s^2, dy/s]`; the state's `comm_feature_sum` where it has it)."""
    features = state.get("comm_feature_sum")
    if features is None:
        features = neighbour_sums(state["pos"], state["vel"], _comm_edges(state)).features
    return -2.0 * minimum**2 * features[..., 1::3] + 2.0 * features[..., 2::3]


def sqrt_radius_edges(state: dict[str, Tensor]) -> Tensor:
    """The edges `[2, E]` that gym-flock's `potential_grad` cutoff as written can keep (s <= r, which
    reaches beyond the communication graph for r < 1)."""
    pos, radius = state["pos"], float(state["comm_radius"][0])
    edges = state.get("comm_edges")
    if edges is None or math.sqrt(radius) > radius:
        edges = radius_edges(pos, math.sqrt(radius) * (1 + 1e-12) + 1e-300)
    return edges


def grad_sum_within_sqrt_radius(state: dict[str, Tensor], edges: Tensor) -> Tensor:
    """`sum_j grad U` `[B, N, 2]` over the `edges` where s <= r: gym-flock's `potential_grad`
    compares s = r^2 with r itself."""
    pos = state["pos"]
    flat = pos.reshape(-1, 2)
    keep = squared_norm(flat[edges[1]] - flat[edges[0]]) <= float(state["comm_radius"][0])
    return neighbour_sums(pos, state["vel"], edges[:, keep]).grad


class _FlockingExpert:
    cutoffs: tuple[str, ...] = CUTOFFS

    def __init__(
        self, action_space: ActionSpace | None = None, clip: float | None = None, cutoff: str = "radius"
    ) -> None:
        if action_space is not None and not isinstance(action_space, ContinuousActions):
            raise ConfigError("expert", f"flocking experts give continuous actions, not {type(action_space).__name__}")
        if clip is not None and not clip > 0:
            raise ConfigError("expert.clip", f"must be > 0, got {clip}")
        if cutoff not in self.cutoffs:
            raise ConfigError("expert.cutoff", f"unknown {cutoff!r}; allowed: {', '.join(self.cutoffs)}")
        self.clip = clip
        self.cutoff = cutoff

    def acceleration(self, state: dict[str, Tensor]) -> Tensor:
        """Unclipped accelerations `[B, N, 2]`."""
        raise NotImplementedError

    def act(self, state: dict[str, Tensor]) -> Tensor:
        """Actions `[B, N, 2]` in [-1, 1] (accelerations clipped, divided by the env's `accel_scale`)."""
        scale = state["accel_scale"].view(-1, 1, 1).to(state["pos"].dtype)
        accel = self.acceleration(state)
        clip = scale if self.clip is None else torch.full_like(scale, self.clip)
        accel = torch.maximum(torch.minimum(accel, clip), -clip)
        return (accel / scale).clamp(-1.0, 1.0)


class CentralizedFlockingExpert(_FlockingExpert):
    """Velocity consensus over the whole team; the potential within the radius (or as `cutoff` says).

    `spacing`: when given, the potential's minimum sits at `spacing` times the communication radius
    (`U_a`, the cohesive expert; radius cutoff only) instead of at 1."""

    def __init__(
        self,
        action_space: ActionSpace | None = None,
        clip: float | None = None,
        cutoff: str = "radius",
        spacing: float | None = None,
    ) -> None:
        super().__init__(action_space, clip, cutoff)
        if spacing is not None and not 0 < spacing <= 1:
            raise ConfigError("expert.spacing", f"must be in (0, 1] (a share of the radius), got {spacing}")
        if spacing is not None and cutoff != "radius":
            raise ConfigError("expert.spacing", f"needs the radius cutoff, not {cutoff!r}")
        self.spacing = spacing

    def acceleration(self, state: dict[str, Tensor]) -> Tensor:
        pos, vel = state["pos"], state["vel"]
        if self.spacing is not None:
            grad_sum = spaced_grad_sum(state, self.spacing * float(state["comm_radius"][0]))
        elif self.cutoff == "all_pairs":
            grad_sum = dense_potential_sum(pos)
        elif self.cutoff == "sqrt_radius":
            grad_sum = grad_sum_within_sqrt_radius(state, sqrt_radius_edges(state))
        else:
            grad_sum = comm_sums(state)[1]
        return -grad_sum - consensus_all(vel)


class LocalFlockingExpert(_FlockingExpert):
    """Both sums over the neighbours within the communication radius (Tanner et al. 2003)."""

    cutoffs = ("radius", "sqrt_radius")

    def acceleration(self, state: dict[str, Tensor]) -> Tensor:
        dv_sum, grad_sum = comm_sums(state)
        if self.cutoff == "sqrt_radius":
            grad_sum = grad_sum_within_sqrt_radius(state, _comm_edges(state))
        return -grad_sum - dv_sum
