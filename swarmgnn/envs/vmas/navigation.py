"""VMAS's own `navigation` scenario, with the few batched hooks `VmasTeamEnv` reads.

The world, observations (`[pos, vel, pos - own goal, lidar]` per robot), rewards, `done()`
and resets are VMAS's (`vmas.scenarios.navigation.Scenario`): each robot has a goal of its
own, is rewarded for getting closer to it, and is penalized for collisions; an environment
is done when every robot is on its goal. This class adds:

- rewards computed once per step in `post_step` (VMAS's own reward code, run for the whole
  team), so that `reward(agent)` only reads them and asking it again gives the same answer;
- `info(agent)`: VMAS's own (`pos_rew`, `final_rew`, `agent_collisions`, per agent) plus the
  task metrics of the current state as `[B]` team values, the same for every agent
  (`on_goal`, `final_goal_distance`, `robot_collisions`: this step's contacts);
- the team views the adapter uses: positions `[B, N, 2]`, task metrics, the batched state for
  experts, and `shared_reward` (VMAS's `shared_rew`; `make_world` takes either name).
"""

from __future__ import annotations

import torch
from torch import Tensor
from vmas.scenarios.navigation import Scenario as VmasNavigation
from vmas.simulator.core import Agent, World

from swarmgnn.core.errors import ConfigError
from swarmgnn.envs.vmas.swarm import TeamMetrics


class Navigation(VmasNavigation, TeamMetrics):  # VMAS's info() first: info() below extends it
    """`vmas.scenarios.navigation` plus the hooks of a swarmgnn task.

    `team_state()` gives `pos`, `vel` `[B, N, 2]` and `goal` in each robot's own goal frame:
    `pos` is the robot's position minus its goal's and `goal` is the origin `[B, 2]`, so the
    controllers written for one team goal (`goal_seeking`: push along `goal - pos - lookahead *
    vel`) drive every robot at its own goal. `world_pos` and `goals` `[B, N, 2]` are the
    positions in the world frame.
    """

    landmark_dim = 0

    def make_world(self, batch_dim: int, device: torch.device, **kwargs: object) -> World:
        if "shared_reward" in kwargs:
            shared = kwargs.pop("shared_reward")
            vmas_name = kwargs.setdefault("shared_rew", shared)
            if vmas_name != shared:
                raise ConfigError(
                    "shared_reward",
                    f"is another name for shared_rew; got shared_rew: {vmas_name} and shared_reward: {shared}",
                )
        world = super().make_world(batch_dim, device, **kwargs)
        for i, agent in enumerate(world.agents):
            agent.team_index = i  # its column in the team's [B, N] tensors
        # What reward() and info() read: the last step's rewards `[B, N]` and the current metrics `{name: [B]}`.
        self._rewards = torch.zeros(batch_dim, self.n_agents, device=device)
        self._info: dict[str, Tensor] = {}
        return world

    @property
    def shared_reward(self) -> bool:
        return bool(self.shared_rew)

    def reset_world_at(self, env_index: int | None = None) -> None:
        super().reset_world_at(env_index)
        # No step taken yet in the environments reset: reward 0 there.
        if env_index is None:
            self._rewards.zero_()
        else:
            self._rewards[env_index] = 0.0
        self._info = self.info_metrics()

    def post_step(self) -> None:
        """Once per step, after the physics step: every robot's reward `[B, N]` of the step.

        VMAS's `reward` updates the shaping potentials and the collision terms of the whole team
        when asked for the first robot and reads them for the others; here it is asked once per
        robot, in order, and its answers are kept.
        """
        rewards = [VmasNavigation.reward(self, agent) for agent in self.world.agents]
        self._rewards = torch.stack(rewards, dim=1)
        self._info = self.info_metrics()

    def reward(self, agent: Agent) -> Tensor:
        """`[B]` this agent's reward of the last step (0 where no step was taken since the reset)."""
        return self._rewards[:, agent.team_index]

    def info(self, agent: Agent) -> dict[str, Tensor]:
        """VMAS's per-agent reward terms `[B]` and the team's metrics of the current state `[B]`."""
        return {**super().info(agent), **self._info}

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
