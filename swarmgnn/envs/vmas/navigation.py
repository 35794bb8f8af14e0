"""VMAS's own `navigation` scenario, with the few batched hooks `VmasTeamEnv` reads.

The world, observations (`[pos, vel, pos - own goal, lidar]` per robot), rewards and
resets are VMAS's (`vmas.scenarios.navigation.Scenario`) unchanged: each robot has a goal
of its own, is rewarded for getting closer to it, and is penalized for collisions. This
class only adds the team views the adapter uses: positions `[B, N, 2]`, task metrics,
the batched state for experts, and `shared_reward` (VMAS's `shared_rew`).
"""

from __future__ import annotations

import torch
from torch import Tensor
from vmas.scenarios.navigation import Scenario as VmasNavigation


class Navigation(VmasNavigation):
    """`vmas.scenarios.navigation` plus the hooks of a swarmgnn task.

    `team_state()` gives `pos`, `vel` `[B, N, 2]` and `goal` in each robot's own goal frame:
    `pos` is the robot's position minus its goal's and `goal` is the origin `[B, 2]`, so the
    controllers written for one team goal (`goal_seeking`: push along `goal - pos - lookahead *
    vel`) drive every robot at its own goal. `world_pos` and `goals` `[B, N, 2]` are the
    positions in the world frame.
    """

    landmark_dim = 0

    @property
    def shared_reward(self) -> bool:
        return bool(self.shared_rew)

    def positions(self) -> Tensor:
        """`[B, N, 2]` robot positions."""
        return torch.stack([a.state.pos for a in self.world.agents], dim=1)

    def velocities(self) -> Tensor:
        return torch.stack([a.state.vel for a in self.world.agents], dim=1)

    def goals(self) -> Tensor:
        """`[B, N, 2]` each robot's goal."""
        return torch.stack([a.goal.state.pos for a in self.world.agents], dim=1)

    def team_state(self) -> dict[str, Tensor]:
        pos, goals = self.positions(), self.goals()
        return {
            "pos": pos - goals,
            "vel": self.velocities(),
            "goal": torch.zeros_like(goals[:, 0]),
            "world_pos": pos,
            "goals": goals,
        }

    def landmark_features(self) -> tuple[Tensor, Tensor]:
        """No landmark nodes: `[B, 0, 0]` and `[B, 0, 2]` (the goals are in each robot's features)."""
        b, device = self.world.batch_dim, self.world.device
        return torch.zeros(b, 0, 0, device=device), torch.zeros(b, 0, 2, device=device)

    def step_metrics(self) -> dict[str, tuple[Tensor, str]]:
        """Robots on their goal and mean goal distance at the end, robot-robot contacts summed."""
        pos, goals = self.positions(), self.goals()
        distance = (pos - goals).norm(dim=-1)
        radius = torch.tensor([a.goal.shape.radius for a in self.world.agents], device=pos.device)
        gap = torch.cdist(pos, pos) - 2 * self.agent_radius
        touching = gap <= self.min_collision_distance
        touching.diagonal(dim1=1, dim2=2).fill_(False)
        return {
            "on_goal": ((distance < radius).float().sum(dim=-1), "last"),
            "final_goal_distance": (distance.mean(dim=-1), "last"),
            "robot_collisions": (touching.sum(dim=(1, 2)).float() / 2, "sum"),
        }
