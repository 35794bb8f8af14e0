"""Baseline controllers for the swarm tasks: random, idle, goal-seeking.

Each implements the `Expert` interface: `act(state) -> actions [B, N]` from the env's
`state()` (`pos [B, N, 2]`, `vel [B, N, 2]`, `goal [B, 2]`).
"""

from __future__ import annotations

import torch
from torch import Tensor

from swarmgnn.core.spaces import DiscreteActions, grid_action_from_signs


class RandomExpert:
    """Uniformly random discrete actions."""

    def __init__(self, action_space: DiscreteActions, seed: int = 0) -> None:
        self.action_space = action_space
        self.generator = torch.Generator().manual_seed(seed)

    def act(self, state: dict[str, Tensor]) -> Tensor:
        b, n, _ = state["pos"].shape
        return self.action_space.sample((b, n), generator=self.generator).to(state["pos"].device)


class IdleExpert:
    """Never pushes (action 0)."""

    def __init__(self, action_space: DiscreteActions) -> None:
        self.action_space = action_space

    def act(self, state: dict[str, Tensor]) -> Tensor:
        b, n, _ = state["pos"].shape
        return torch.zeros(b, n, dtype=torch.long, device=state["pos"].device)


class GoalSeekingExpert:
    """Moves each robot straight at the goal, one of the 9 grid pushes per step.

    Per axis it pushes toward the goal when the goal is further than `deadband`, taking
    the robot's velocity into account over `lookahead` seconds so it brakes instead of
    overshooting; it ignores the other robots and obstacles.
    """

    def __init__(self, action_space: DiscreteActions, deadband: float = 0.01, lookahead: float = 0.1) -> None:
        self.action_space = action_space
        self.deadband = deadband
        self.lookahead = lookahead

    def act(self, state: dict[str, Tensor]) -> Tensor:
        error = state["goal"].unsqueeze(1) - state["pos"] - self.lookahead * state["vel"]
        signs = torch.sign(error) * (error.abs() > self.deadband)
        return grid_action_from_signs(signs)
