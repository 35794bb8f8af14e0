"""The swarm tasks of the GNN + DQN thesis as VMAS scenarios: go to position, flocking,
obstacle avoidance.

Each is a real `vmas.simulator.scenario.BaseScenario`: `vmas.make_env(scenario=GoToPosition(),
num_envs=..., n_agents=..., continuous_actions=False)` and TorchRL's `VmasEnv` run it.
Rewards are computed once per step for the whole team `[B, N]` (when VMAS asks for the
first robot's reward) and handed out per robot.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor
from vmas.simulator.core import Agent, Landmark, Sphere, World
from vmas.simulator.scenario import BaseScenario
from vmas.simulator.utils import Color


def grid_offsets(n: int, spacing: float, device: torch.device) -> Tensor:
    """Offsets `[n, 2]` of n robots on a square grid with the given spacing, centred on 0."""
    side = math.ceil(math.sqrt(n))
    k = torch.arange(n, device=device)
    grid = torch.stack([k % side, k // side], dim=-1).float() * spacing
    return grid - grid.mean(dim=0, keepdim=True)


def pairwise_distance(pos: Tensor) -> Tensor:
    """`[B, N, N]` centre distances of `[B, N, 2]` positions."""
    return torch.cdist(pos, pos)


class GoToPosition(BaseScenario):
    """T1: every robot drives to one goal.

    Per robot: `r_i = progress_weight * (d_i_prev - d_i) + goal_bonus * [d_i < goal_radius]`.
    With `shared_reward` (default) every robot gets the team sum.
    """

    def _opt(self, kwargs: dict, name: str, default: object) -> object:
        """Take one scenario option out of `kwargs`, remembering its name for error messages."""
        self._known_options.append(name)
        return kwargs.pop(name, default)

    def make_world(self, batch_dim: int, device: torch.device, **kwargs: object) -> World:
        self._known_options: list[str] = []
        self.n_agents = int(self._opt(kwargs, "n_agents", 5))
        if self.n_agents < 1:
            raise ValueError(f"n_agents must be >= 1, got {self.n_agents}")
        self.agent_radius = float(self._opt(kwargs, "agent_radius", 0.05))
        self.dt = float(self._opt(kwargs, "dt", 0.1))
        self.drag = float(self._opt(kwargs, "drag", 0.25))
        self.u_range = float(self._opt(kwargs, "u_range", 1.0))
        self.grid_spacing = float(self._opt(kwargs, "grid_spacing", 0.15))
        self.spawn_range = float(self._opt(kwargs, "spawn_range", 1.0))
        self.goal = tuple(self._opt(kwargs, "goal", (-0.8, 0.8)))
        self.goal_radius = float(self._opt(kwargs, "goal_radius", 0.05))
        self.progress_weight = float(self._opt(kwargs, "progress_weight", 10.0))
        self.goal_bonus = float(self._opt(kwargs, "goal_bonus", 50.0))
        self.shared_reward = bool(self._opt(kwargs, "shared_reward", True))
        self.collision_gap = float(self._opt(kwargs, "collision_gap", 0.005))
        self.read_task_kwargs(kwargs)
        if kwargs:
            raise ValueError(
                f"unknown option(s) {', '.join(sorted(kwargs))} for {type(self).__name__}; "
                f"allowed: {', '.join(sorted(self._known_options))}"
            )

        world = World(batch_dim, device, dt=self.dt, drag=self.drag)
        for i in range(self.n_agents):
            agent = Agent(
                name=f"agent_{i}",
                shape=Sphere(self.agent_radius),
                u_range=self.u_range,
                discrete_action_nvec=[3, 3],
                color=Color.BLUE,
            )
            agent.team_index = i  # its column in the team's [B, N] tensors
            world.add_agent(agent)
        self.goal_landmark = Landmark(name="goal", collide=False, shape=Sphere(self.goal_radius), color=Color.GREEN)
        world.add_landmark(self.goal_landmark)
        self.add_landmarks(world)
        self._prev: dict[str, Tensor] = {}
        self._team_reward = torch.zeros(batch_dim, self.n_agents, device=device)
        return world

    # Hooks for the tasks that extend this one.
    def read_task_kwargs(self, kwargs: dict) -> None:
        pass

    def add_landmarks(self, world: World) -> None:
        pass

    def start_centres(self, batch: int) -> Tensor:
        """`[batch, 2]` centres of the start grid: uniform in the spawn square."""
        return (torch.rand(batch, 2, device=self.world.device) * 2 - 1) * self.spawn_range

    def place_landmarks(self, env_index: int | None, starts: Tensor) -> None:
        pass

    # --- batched state -----------------------------------------------------------
    def positions(self) -> Tensor:
        """`[B, N, 2]` robot positions."""
        return torch.stack([a.state.pos for a in self.world.agents], dim=1)

    def velocities(self) -> Tensor:
        return torch.stack([a.state.vel for a in self.world.agents], dim=1)

    def goal_pos(self) -> Tensor:
        """`[B, 2]`."""
        return self.goal_landmark.state.pos

    def team_state(self) -> dict[str, Tensor]:
        return {"pos": self.positions(), "vel": self.velocities(), "goal": self.goal_pos()}

    def landmark_features(self) -> tuple[Tensor, Tensor]:
        """Landmark node features `[B, L, Fl]` and positions `[B, L, 2]` (L = 0 here)."""
        b = self.world.batch_dim
        return torch.zeros(b, 0, 0, device=self.world.device), torch.zeros(b, 0, 2, device=self.world.device)

    landmark_dim = 0

    # --- VMAS scenario interface -------------------------------------------------------
    def reset_world_at(self, env_index: int | None = None) -> None:
        device = self.world.device
        batch = self.world.batch_dim if env_index is None else 1
        starts = self.start_centres(batch).unsqueeze(1) + grid_offsets(self.n_agents, self.grid_spacing, device)
        goal = torch.tensor(self.goal, device=device, dtype=torch.float32).expand(batch, 2)
        goal = self.sample_goal(goal)
        self.goal_landmark.set_pos(goal if env_index is None else goal[0], batch_index=env_index)
        for i, agent in enumerate(self.world.agents):
            agent.set_pos(starts[:, i] if env_index is None else starts[0, i], batch_index=env_index)
        self.place_landmarks(env_index, starts)
        terms = self.shaping_terms()
        for name, value in terms.items():
            if env_index is None or name not in self._prev:
                self._prev[name] = value.clone()
            else:
                self._prev[name][env_index] = value[env_index]

    def sample_goal(self, default_goal: Tensor) -> Tensor:
        return default_goal

    def goal_distance(self) -> Tensor:
        """`[B, N]`."""
        return (self.positions() - self.goal_pos().unsqueeze(1)).norm(dim=-1)

    def shaping_terms(self) -> dict[str, Tensor]:
        """Potentials `[B, N]` whose decrease is rewarded: here the distance to the goal."""
        return {"goal_distance": self.goal_distance()}

    def robot_contacts(self) -> Tensor:
        """`[B, N]` number of other robots each robot touches (surface gap <= collision_gap)."""
        pos = self.positions()
        gap = pairwise_distance(pos) - 2 * self.agent_radius
        touching = gap <= self.collision_gap
        touching.diagonal(dim1=1, dim2=2).fill_(False)
        return touching.sum(dim=-1).float()

    def team_reward(self) -> Tensor:
        """`[B, N]` per-robot rewards of the step just taken (and updates the potentials)."""
        terms = self.shaping_terms()
        d = terms["goal_distance"]
        reward = self.progress_weight * (self._prev["goal_distance"] - d)
        reward = reward + self.goal_bonus * (d < self.goal_radius).float()
        reward = reward + self.extra_reward(terms)
        self._prev = {k: v.clone() for k, v in terms.items()}
        return reward

    def extra_reward(self, terms: dict[str, Tensor]) -> Tensor:
        return torch.zeros_like(terms["goal_distance"])

    def reward(self, agent: Agent) -> Tensor:
        index = agent.team_index
        if index == 0:
            per_robot = self.team_reward()
            if self.shared_reward:
                per_robot = per_robot.sum(dim=-1, keepdim=True).expand(-1, self.n_agents)
            self._team_reward = per_robot
        return self._team_reward[:, index]

    def observation(self, agent: Agent) -> Tensor:
        return torch.cat([agent.state.pos, agent.state.vel, self.goal_pos()], dim=-1)

    def step_metrics(self) -> dict[str, tuple[Tensor, str]]:
        """Task metrics of the current state: name -> (`[B]` value, "last" or "sum" over the episode)."""
        d = self.goal_distance()
        contacts = self.robot_contacts().sum(dim=-1) / 2
        return {
            "on_goal": ((d < self.goal_radius).float().sum(dim=-1), "last"),
            "final_goal_distance": (d.mean(dim=-1), "last"),
            "robot_collisions": (contacts, "sum"),
        }

    def info(self, agent: Agent) -> dict[str, Tensor]:
        return {}


class Flocking(GoToPosition):
    """T2: go to position while holding `desired_distance` to the others, without touching.

    Adds `D_prev - D` with `D_i = cohesion_weight * mean_{j != i} (|p_i - p_j| - desired_distance)^2`,
    and `collision_penalty` for every robot touched.
    """

    def read_task_kwargs(self, kwargs: dict) -> None:
        self.cohesion_weight = float(self._opt(kwargs, "cohesion_weight", 10.0))
        self.desired_distance = float(self._opt(kwargs, "desired_distance", 0.15))
        self.collision_penalty = float(self._opt(kwargs, "collision_penalty", -1.0))

    def cohesion(self) -> Tensor:
        """`[B, N]` the D_i term."""
        n = self.n_agents
        if n < 2:
            return torch.zeros(self.world.batch_dim, n, device=self.world.device)
        sq = (pairwise_distance(self.positions()) - self.desired_distance) ** 2
        sq.diagonal(dim1=1, dim2=2).fill_(0.0)
        return self.cohesion_weight * sq.sum(dim=-1) / (n - 1)

    def shaping_terms(self) -> dict[str, Tensor]:
        return {"goal_distance": self.goal_distance(), "cohesion": self.cohesion()}

    def extra_reward(self, terms: dict[str, Tensor]) -> Tensor:
        return (self._prev["cohesion"] - terms["cohesion"]) + self.collision_penalty * self.robot_contacts()


class ObstacleAvoidance(Flocking):
    """T3: flocking to the goal past an obstacle; `obstacle_penalty` to a robot that touches it.

    Robots start around `start_centre`. `randomize_goal` draws the goal in the
    `goal_region` box; `randomize_obstacle` puts the obstacle at a random point of the
    way from the start to the goal (fraction 0.35-0.65, side offset up to 0.1).
    """

    landmark_dim = 3  # obstacle position and radius

    def read_task_kwargs(self, kwargs: dict) -> None:
        super().read_task_kwargs(kwargs)
        self.obstacle_radius = float(self._opt(kwargs, "obstacle_radius", 0.1))
        self.obstacle_xy = tuple(self._opt(kwargs, "obstacle_pos", (-0.1, 0.1)))
        self.obstacle_penalty = float(self._opt(kwargs, "obstacle_penalty", -10.0))
        self.start_centre = tuple(self._opt(kwargs, "start_centre", (0.6, -0.6)))
        self.start_jitter = float(self._opt(kwargs, "start_jitter", 0.1))
        self.randomize_goal = bool(self._opt(kwargs, "randomize_goal", False))
        self.randomize_obstacle = bool(self._opt(kwargs, "randomize_obstacle", False))
        self.goal_region = tuple(self._opt(kwargs, "goal_region", (-1.0, -0.2, 0.2, 1.0)))  # x0, x1, y0, y1

    def add_landmarks(self, world: World) -> None:
        self.obstacle = Landmark(name="obstacle", collide=True, shape=Sphere(self.obstacle_radius), color=Color.RED)
        world.add_landmark(self.obstacle)

    def start_centres(self, batch: int) -> Tensor:
        device = self.world.device
        centre = torch.tensor(self.start_centre, device=device, dtype=torch.float32)
        return centre + (torch.rand(batch, 2, device=device) * 2 - 1) * self.start_jitter

    def sample_goal(self, default_goal: Tensor) -> Tensor:
        if not self.randomize_goal:
            return default_goal
        x0, x1, y0, y1 = self.goal_region
        u = torch.rand_like(default_goal)
        return torch.stack([x0 + (x1 - x0) * u[:, 0], y0 + (y1 - y0) * u[:, 1]], dim=-1)

    def place_landmarks(self, env_index: int | None, starts: Tensor) -> None:
        device = self.world.device
        batch = starts.shape[0]
        if self.randomize_obstacle:
            start = starts.mean(dim=1)
            goal = self.goal_pos() if env_index is None else self.goal_pos()[env_index].unsqueeze(0)
            way = goal - start
            normal = torch.stack([-way[:, 1], way[:, 0]], dim=-1) / way.norm(dim=-1, keepdim=True).clamp_min(1e-6)
            frac = 0.35 + 0.3 * torch.rand(batch, 1, device=device)
            side = (torch.rand(batch, 1, device=device) * 2 - 1) * 0.1
            pos = start + frac * way + side * normal
        else:
            pos = torch.tensor(self.obstacle_xy, device=device, dtype=torch.float32).expand(batch, 2)
        self.obstacle.set_pos(pos if env_index is None else pos[0], batch_index=env_index)

    def obstacle_gap(self) -> Tensor:
        """`[B, N]` surface gap between each robot and the obstacle."""
        centre = self.obstacle.state.pos.unsqueeze(1)
        return (self.positions() - centre).norm(dim=-1) - self.agent_radius - self.obstacle_radius

    def obstacle_contacts(self) -> Tensor:
        return (self.obstacle_gap() <= self.collision_gap).float()

    def extra_reward(self, terms: dict[str, Tensor]) -> Tensor:
        return super().extra_reward(terms) + self.obstacle_penalty * self.obstacle_contacts()

    def observation(self, agent: Agent) -> Tensor:
        relative_obstacle = self.obstacle.state.pos - agent.state.pos
        return torch.cat([agent.state.pos, agent.state.vel, self.goal_pos(), relative_obstacle], dim=-1)

    def team_state(self) -> dict[str, Tensor]:
        state = super().team_state()
        state["obstacle"] = self.obstacle.state.pos
        state["obstacle_radius"] = torch.full((self.world.batch_dim,), self.obstacle_radius, device=self.world.device)
        return state

    def landmark_features(self) -> tuple[Tensor, Tensor]:
        pos = self.obstacle.state.pos.unsqueeze(1)
        radius = torch.full_like(pos[..., :1], self.obstacle_radius)
        return torch.cat([pos, radius], dim=-1), pos

    def step_metrics(self) -> dict[str, tuple[Tensor, str]]:
        metrics = super().step_metrics()
        metrics["obstacle_collisions"] = (self.obstacle_contacts().sum(dim=-1), "sum")
        return metrics
