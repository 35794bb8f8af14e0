"""Flocking experts for the point-mass task: centralized (sees every robot) and local (Tanner et al. 2003).

Both compute, per robot, the acceleration

    u_i = - sum_j (v_i - v_j) - sum_j grad_{p_i} U(|p_i - p_j|),   U(r) = 1/r^2 + log(r^2)

over all other robots (centralized) or over the robots within the communication radius
(local). With s = r^2, dU/ds = 1/s - 1/s^2, so grad_{p_i} U = 2 (1/s - 1/s^2) (p_i - p_j).
U is smallest at r = 1: at a communication radius of 1 the local controller only repels, so
its flock breaks up; that is the expected baseline behaviour. The acceleration is clipped to
+-`clip` (default: the action range, `accel_scale` of the env) and divided by the env's
`accel_scale` to give actions in [-1, 1].

They read the env's `state()`: `pos`, `vel` `[B, N, 2]`, `comm_radius`, `accel_scale` `[B]`.
Dense pairwise differences: O(B * N^2) time and memory per call, fine up to N ~ 1,000-2,000
robots per environment (the centralized expert needs every pair anyway).
"""

from __future__ import annotations

import torch
from torch import Tensor

from swarmgnn.core.errors import ConfigError
from swarmgnn.core.spaces import ActionSpace, ContinuousActions

MIN_DIST_SQ = 1e-4  # as the task's observation: distances below 0.01 count as 0.01


def potential(r: Tensor) -> Tensor:
    """U(r) = 1/r^2 + log(r^2), elementwise."""
    return 1.0 / r**2 + torch.log(r**2)


def flocking_acceleration(pos: Tensor, vel: Tensor, mask: Tensor | None = None) -> Tensor:
    """Unclipped accelerations `[B, N, 2]`: velocity alignment + potential gradient.

    Args:
        pos, vel: `[B, N, 2]`.
        mask: `[B, N, N]` bool, pairs (i, j) that i takes into account; None: all j != i.
    """
    dp = pos.unsqueeze(2) - pos.unsqueeze(1)  # [B, N, N, 2]: p_i - p_j
    dv = vel.unsqueeze(2) - vel.unsqueeze(1)
    s = (dp * dp).sum(-1).clamp_min(MIN_DIST_SQ)
    n = pos.shape[1]
    eye = torch.eye(n, dtype=torch.bool, device=pos.device)
    weight = (~eye).to(pos.dtype).expand(pos.shape[0], n, n)
    if mask is not None:
        weight = weight * mask.to(pos.dtype)
    grad_scale = 2.0 * (1.0 / s - 1.0 / s**2) * weight
    alignment = (dv * weight.unsqueeze(-1)).sum(2)
    return -alignment - (grad_scale.unsqueeze(-1) * dp).sum(2)


class _FlockingExpert:
    def __init__(self, action_space: ActionSpace | None = None, clip: float | None = None) -> None:
        if action_space is not None and not isinstance(action_space, ContinuousActions):
            raise ConfigError("expert", f"flocking experts give continuous actions, not {type(action_space).__name__}")
        if clip is not None and clip <= 0:
            raise ConfigError("expert.clip", f"must be > 0, got {clip}")
        self.clip = clip

    def _mask(self, state: dict[str, Tensor]) -> Tensor | None:
        return None

    def act(self, state: dict[str, Tensor]) -> Tensor:
        """Actions `[B, N, 2]` in [-1, 1] (accelerations divided by the env's `accel_scale`)."""
        scale = state["accel_scale"].view(-1, 1, 1)
        accel = flocking_acceleration(state["pos"], state["vel"], self._mask(state))
        clip = scale if self.clip is None else torch.full_like(scale, self.clip)
        accel = torch.maximum(torch.minimum(accel, clip), -clip)
        return (accel / scale).clamp(-1.0, 1.0)


class CentralizedFlockingExpert(_FlockingExpert):
    """Sums over every other robot of the team (needs the whole state)."""


class LocalFlockingExpert(_FlockingExpert):
    """Sums over the robots within the communication radius only (Tanner et al. 2003)."""

    def _mask(self, state: dict[str, Tensor]) -> Tensor:
        pos = state["pos"]
        radius = state["comm_radius"].view(-1, 1, 1)
        return torch.cdist(pos, pos) <= radius
