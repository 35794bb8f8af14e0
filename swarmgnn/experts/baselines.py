"""Baseline controllers for the swarm tasks: random, idle, goal-seeking, obstacle-avoiding, nearest-task.

Each implements the `Expert` interface: `act(state) -> actions` (`[B, N]` grid pushes, or forces
`[B, N, 2]` where the env's action space is `ContinuousActions`) from the env's
`state()` (`pos [B, N, 2]`, `vel [B, N, 2]`, `goal [B, 2]`; T3 adds `obstacle [B, 2]` and
`obstacle_radius [B]`; task_allocation has `tasks [B, T, 2]` and `task_open [B, T]` instead
of a goal).
"""

from __future__ import annotations

import torch
from torch import Tensor

from swarmgnn.core.spaces import ActionSpace, ContinuousActions, DiscreteActions, grid_action_from_signs


class RandomExpert:
    """Uniformly random discrete actions."""

    def __init__(self, action_space: DiscreteActions | ContinuousActions, seed: int = 0) -> None:
        self.action_space = action_space
        self.generator = torch.Generator().manual_seed(seed)

    def act(self, state: dict[str, Tensor]) -> Tensor:
        b, n, _ = state["pos"].shape
        return self.action_space.sample((b, n), generator=self.generator).to(state["pos"].device)


class IdleExpert:
    """Never pushes (grid action 0, or a zero force)."""

    def __init__(self, action_space: ActionSpace) -> None:
        self.action_space = action_space

    def act(self, state: dict[str, Tensor]) -> Tensor:
        pos = state["pos"]
        if isinstance(self.action_space, ContinuousActions):
            return torch.zeros_like(pos)
        return torch.zeros(pos.shape[:2], dtype=torch.long, device=pos.device)


class GoalSeekingExpert:
    """Moves each robot straight at the goal, one of the 9 grid pushes (or a force) per step.

    Per axis it pushes toward the goal when the goal is further than `deadband`, taking
    the robot's velocity into account over `lookahead` seconds so it brakes instead of
    overshooting; it ignores the other robots and obstacles. With continuous actions the push
    is proportional, `gain` times that error per axis, clipped into the action box.
    """

    def __init__(
        self, action_space: ActionSpace, deadband: float = 0.01, lookahead: float = 0.1, gain: float = 10.0
    ) -> None:
        self.action_space = action_space
        self.deadband = deadband
        self.lookahead = lookahead
        self.gain = gain

    def act(self, state: dict[str, Tensor]) -> Tensor:
        return self.push_toward(state["goal"].unsqueeze(1), state)

    def push_toward(self, target: Tensor, state: dict[str, Tensor]) -> Tensor:
        """Actions that drive each robot to its `target [B, N, 2]` and brake there: grid pushes
        `[B, N]`, or forces `[B, N, 2]` for continuous actions."""
        error = target - state["pos"] - self.lookahead * state["vel"]
        space = self.action_space
        if isinstance(space, ContinuousActions):
            return (self.gain * error).clamp(space.low, space.high)
        signs = torch.sign(error) * (error.abs() > self.deadband)
        return grid_action_from_signs(signs)


class ObstacleAvoidingExpert(GoalSeekingExpert):
    """Goal-seeking that detours around T3's obstacle; it still ignores the other robots.

    A robot whose straight path to the goal passes within `clearance` of the obstacle's
    surface, with the obstacle ahead of it, heads for a waypoint beside the obstacle instead:
    the obstacle's centre plus (radius + clearance + `waypoint_margin`) along the direction
    from the centre to the path's closest point (a robot dead on the line goes left of it).
    Once past, the path is clear and it heads for the goal. Without an obstacle in the state
    it is the goal-seeking expert.
    """

    def __init__(
        self,
        action_space: ActionSpace,
        deadband: float = 0.01,
        lookahead: float = 0.1,
        clearance: float = 0.15,
        waypoint_margin: float = 0.1,
    ) -> None:
        super().__init__(action_space, deadband, lookahead)
        self.clearance = clearance
        self.waypoint_margin = waypoint_margin

    def act(self, state: dict[str, Tensor]) -> Tensor:
        goal = state["goal"].unsqueeze(1)
        if "obstacle" not in state:
            return self.push_toward(goal, state)
        pos = state["pos"]
        centre = state["obstacle"].unsqueeze(1)  # [B, 1, 2]
        keep_off = (state["obstacle_radius"] + self.clearance).view(-1, 1)  # [B, 1]
        path = goal - pos  # [B, N, 2]
        length2 = (path * path).sum(-1).clamp_min(1e-12)
        along = (((centre - pos) * path).sum(-1) / length2).clamp(0.0, 1.0)  # [B, N]
        closest = pos + along.unsqueeze(-1) * path
        away = closest - centre
        away_norm = away.norm(dim=-1)
        left = torch.stack([-path[..., 1], path[..., 0]], dim=-1)  # path rotated by +90 degrees
        side = torch.where((away_norm > 1e-6).unsqueeze(-1), away, left)
        side = side / side.norm(dim=-1, keepdim=True).clamp_min(1e-12)
        waypoint = centre + (keep_off + self.waypoint_margin).unsqueeze(-1) * side
        blocked = (away_norm < keep_off) & (along > 0.0) & (along < 1.0)
        return self.push_toward(torch.where(blocked.unsqueeze(-1), waypoint, goal), state)


class NearestTaskExpert(GoalSeekingExpert):
    """task_allocation's greedy baseline: each robot drives at its nearest open task, braking as
    goal-seeking does; a robot with no open task left brakes to a stop. It ignores the boxes (VMAS's
    collisions push it along them) and the other robots, so two robots may chase one task."""

    def act(self, state: dict[str, Tensor]) -> Tensor:
        pos, tasks, task_open = state["pos"], state["tasks"], state["task_open"]
        distance = torch.cdist(pos, tasks).masked_fill(~task_open.unsqueeze(1), float("inf"))  # [B, N, T]
        nearest = distance.argmin(dim=-1)  # [B, N]
        target = tasks.gather(1, nearest.unsqueeze(-1).expand(-1, -1, 2))  # [B, N, 2]
        target = torch.where(task_open.any(dim=-1).view(-1, 1, 1), target, pos)
        return self.push_toward(target, state)
