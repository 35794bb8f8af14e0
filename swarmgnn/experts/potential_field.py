"""A flocking expert that uses its neighbours: a potential field toward the goal that holds the spacing.

Implements the `Expert` interface on the swarm tasks' state (`pos [B, N, 2]`, `vel [B, N, 2]`,
`goal [B, 2]`). Every robot sums, as a desired acceleration `[B, N, 2]`:

- goal attraction: the robot nearest the goal (the leader) is pulled onto it with a spring
  of gain `leader_gain` (it earns the on-goal reward); every other robot is pulled toward the
  goal with a unit vector of gain `goal_gain`, saturated near the goal;
- spring forces to the robots within `neighbourhood`: `spring_gain * (d - spacing)` along the
  line between them, so pairs settle at `spacing` (0.15 on T2);
- short-range repulsion below `repulsion_range` (and, for followers, from the goal point),
  growing as `1 / d - 1 / range`, so robots do not touch and do not push the leader off;
- velocity damping `-damping * vel`.

The acceleration is mapped to the task's action: for the 3x3 grid (discrete 9 actions), per
axis a push of its sign where its size is above `deadband`; for continuous actions, the
acceleration clipped to the action box.
"""

from __future__ import annotations

import torch
from torch import Tensor

from swarmgnn.core.errors import ConfigError
from swarmgnn.core.spaces import ActionSpace, ContinuousActions, DiscreteActions, grid_action_from_signs


class PotentialFieldExpert:
    """Goal attraction + neighbour springs toward `spacing` + short-range repulsion + damping.

    Args:
        action_space: `DiscreteActions(9)` (the 3x3 grid) or `ContinuousActions(2, low, high)`.
        spacing: the distance pairs of robots are held at.
        neighbourhood: robots closer than this are the ones a robot's springs act on.
    """

    def __init__(
        self,
        action_space: ActionSpace,
        spacing: float = 0.15,
        neighbourhood: float = 0.3,
        goal_gain: float = 1.0,
        leader_gain: float = 20.0,
        spring_gain: float = 4.0,
        repulsion_range: float = 0.13,
        repulsion_gain: float = 1.0,
        goal_keepout: float = 0.15,
        damping: float = 2.0,
        deadband: float = 0.2,
    ) -> None:
        grid = isinstance(action_space, DiscreteActions) and action_space.n == 9
        planar = isinstance(action_space, ContinuousActions) and action_space.dim == 2
        if not (grid or planar):
            allowed = "the 3x3 grid (DiscreteActions(9)) or ContinuousActions(2)"
            raise ConfigError("expert", f"potential_field needs {allowed}, got {action_space}")
        self.action_space = action_space
        self.spacing = spacing
        self.neighbourhood = neighbourhood
        self.goal_gain = goal_gain
        self.leader_gain = leader_gain
        self.spring_gain = spring_gain
        self.repulsion_range = repulsion_range
        self.repulsion_gain = repulsion_gain
        self.goal_keepout = goal_keepout
        self.damping = damping
        self.deadband = deadband

    def acceleration(self, state: dict[str, Tensor]) -> Tensor:
        """Desired acceleration `[B, N, 2]` of every robot."""
        pos, vel, goal = state["pos"], state["vel"], state["goal"].unsqueeze(1)
        n = pos.shape[1]
        to_goal = goal - pos  # [B, N, 2]
        goal_dist = to_goal.norm(dim=-1, keepdim=True).clamp_min(1e-6)
        leader = torch.nn.functional.one_hot(goal_dist.squeeze(-1).argmin(dim=1), n).bool().unsqueeze(-1)

        follower_pull = self.goal_gain * to_goal / goal_dist * (goal_dist / self.spacing).clamp_max(1.0)
        keepout = self._repulsion(goal_dist, self.goal_keepout) * (-to_goal / goal_dist)
        follower = follower_pull + keepout
        leading = self.leader_gain * to_goal
        force = torch.where(leader, leading, follower)

        offset = pos.unsqueeze(1) - pos.unsqueeze(2)  # [B, N(i), N(j), 2]: p_j - p_i
        dist = offset.norm(dim=-1)  # [B, N, N]
        others = ~torch.eye(n, dtype=torch.bool, device=pos.device)
        unit = offset / dist.clamp_min(1e-6).unsqueeze(-1)
        near = (dist < self.neighbourhood) & others
        spring = self.spring_gain * (dist - self.spacing) * near
        magnitude = spring - self._repulsion(dist, self.repulsion_range) * others
        force = force + (magnitude.unsqueeze(-1) * unit).sum(dim=2)
        return force - self.damping * vel

    def _repulsion(self, dist: Tensor, reach: float) -> Tensor:
        """`repulsion_gain * (1/d - 1/reach)` where `d < reach`, else 0."""
        inside = dist < reach
        return self.repulsion_gain * (1.0 / dist.clamp_min(1e-3) - 1.0 / reach) * inside

    def act(self, state: dict[str, Tensor]) -> Tensor:
        accel = self.acceleration(state)
        if isinstance(self.action_space, ContinuousActions):
            return accel.clamp(self.action_space.low, self.action_space.high)
        signs = torch.sign(accel) * (accel.abs() > self.deadband)
        return grid_action_from_signs(signs)
