"""The swarm tasks of the GNN + DQN thesis as VMAS scenarios: go to position, flocking,
obstacle avoidance.

Each is a real `vmas.simulator.scenario.BaseScenario`: `vmas.make_env(scenario=GoToPosition(),
num_envs=..., n_agents=..., continuous_actions=False)` and TorchRL's `VmasEnv` run it.

- Rewards: `post_step` (VMAS calls it once per step, after the physics step and before it reads
  rewards) computes the whole team's `[B, N]` rewards and moves the shaping potentials on;
  `reward(agent)` only reads that agent's column, so asking it again gives the same answer.
- `info(agent)`: the task metrics of the current state (`step_metrics()`), `[B]` float tensors,
  the same for every agent (they are team values): `on_goal`, `final_goal_distance`,
  `robot_collisions` and, in T3, `obstacle_collisions`. The metrics summed over an episode
  (collisions) are this step's counts here; `VmasTeamEnv` reports their episode sums.
- `done()`: all False; the tasks have no terminal state, VMAS truncates at `max_steps`.
- The shared-reward setting is `shared_reward`, or `shared_rew` (VMAS's name) as well.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import torch
from torch import Tensor
from vmas.simulator.core import Agent, Landmark, Sphere, World
from vmas.simulator.scenario import BaseScenario
from vmas.simulator.utils import Color

from swarmgnn.core.config import Config, parse_config, setting
from swarmgnn.core.errors import ConfigError


def settle_alias(config: Config, name: str, alias: str, default: bool) -> None:
    """Give both spellings `name` and `alias` of one setting the value the user gave either.

    `None` means "not given": given one, both take its value; given neither, both take
    `default`; given both, they are left as they are and `check_alias` reports a difference.
    """
    values = {getattr(config, key) for key in (name, alias)} - {None}
    if len(values) <= 1:
        value = values.pop() if values else default
        setattr(config, name, value)
        setattr(config, alias, value)


def check_alias(config: Config, name: str, alias: str, path: str) -> None:
    """One `ConfigError` where `name` and its other spelling `alias` were both given, with different values."""
    if getattr(config, name) != getattr(config, alias):
        raise ConfigError(
            f"{path}.{alias}",
            f"is another name for {name}; got {name}: {getattr(config, name)} and {alias}: {getattr(config, alias)}",
        )


class TeamMetrics:
    """The metric methods of swarmgnn's VMAS scenarios. A scenario gives `step_metrics()` (name ->
    (`[B]` value, "last" or "sum" over an episode)) and keeps `_info`, the values its post_step (or
    reset) computed once; `info(agent)` and the adapter read that."""

    _info: dict[str, Tensor]

    def step_metrics(self) -> dict[str, tuple[Tensor, str]]:
        raise NotImplementedError

    def info_metrics(self) -> dict[str, Tensor]:
        """`step_metrics()` values alone: `{name: [B] float}`."""
        return {name: value for name, (value, _) in self.step_metrics().items()}

    def current_metrics(self) -> dict[str, Tensor]:
        """The metrics of the current state `{name: [B]}`, as computed once in the last `post_step` or reset."""
        return self._info

    def info(self, agent: Agent) -> dict[str, Tensor]:
        """The team's metrics of the current state, `{name: [B] float}`, the same for every agent."""
        return self._info


def grid_offsets(n: int, spacing: float, device: torch.device) -> Tensor:
    """Offsets `[n, 2]` of n robots on a square grid with the given spacing, centred on 0."""
    side = math.ceil(math.sqrt(n))
    k = torch.arange(n, device=device)
    grid = torch.stack([k % side, k // side], dim=-1).float() * spacing
    return grid - grid.mean(dim=0, keepdim=True)


def pairwise_distance(pos: Tensor) -> Tensor:
    """`[B, N, N]` centre distances of `[B, N, 2]` positions."""
    return torch.cdist(pos, pos)


@dataclass
class GoToPositionOptions(Config):
    """Settings of the go-to-position scenario (T1)."""

    agent_radius: float = setting(0.05, "robot radius", gt=0)
    dt: float = setting(0.1, "simulation time step", gt=0)
    drag: float = setting(0.25, "velocity drag per step", ge=0, le=1)
    u_range: float = setting(1.0, "force of a discrete push", gt=0)
    grid_spacing: float = setting(0.15, "spacing of the start grid", gt=0)
    spawn_range: float = setting(1.0, "start-grid centres are uniform in [-spawn_range, spawn_range]^2", ge=0)
    goal: tuple[float, ...] = setting((-0.8, 0.8), "the goal position (x, y)", min_len=2)
    goal_radius: float = setting(0.05, "a robot closer than this is on the goal", gt=0)
    progress_weight: float = setting(10.0, "reward per unit of distance gained towards the goal")
    goal_bonus: float = setting(50.0, "reward per step on the goal")
    shared_reward: bool | None = setting(
        None, "every robot gets the team's summed reward (null: as shared_rew, true if neither is given)"
    )
    shared_rew: bool | None = setting(None, "VMAS's name for shared_reward; give either")
    collision_gap: float = setting(0.005, "robots whose surfaces are this close touch", ge=0)

    def __post_init__(self) -> None:
        settle_alias(self, "shared_reward", "shared_rew", default=True)

    def check(self, path: str) -> None:
        check_alias(self, "shared_reward", "shared_rew", path)
        if len(self.goal) != 2:
            raise ConfigError(f"{path}.goal", f"needs 2 numbers (x, y), got {list(self.goal)}")

    def to_dict(self) -> dict[str, Any]:
        """The settings with the shared-reward setting once, as `shared_reward` (`shared_rew` always equals it)."""
        out = super().to_dict()
        del out["shared_rew"]
        return out


def read_settings(scenario: Any, kwargs: dict[str, object], default_agents: int) -> int:
    """Check `make_world`'s `n_agents` and settings (`options=` a settings object, or keywords) and set
    them on `scenario`: `scenario.n_agents`, `scenario.options`, and each setting as an attribute
    (the scenario's methods read `self.dt`, `self.goal`, ...). Returns the team size."""
    n_agents = kwargs.pop("n_agents", default_agents)
    if not isinstance(n_agents, int) or isinstance(n_agents, bool) or n_agents < 1:
        raise ConfigError("n_agents", f"must be an integer >= 1, got {n_agents!r}")
    scenario.n_agents = n_agents
    options = kwargs.pop("options", None)
    name = type(scenario).__name__
    if options is not None and kwargs:
        raise ConfigError(name, "give settings either as options or as keywords, not both")
    options = parse_config(scenario.options_class, kwargs if options is None else options, name)
    scenario.options = options
    for f in dataclasses.fields(scenario.options_class):
        setattr(scenario, f.name, getattr(options, f.name))
    return n_agents


class GoToPosition(TeamMetrics, BaseScenario):
    """T1: every robot drives to one goal.

    Per robot: `r_i = progress_weight * (d_i_prev - d_i) + goal_bonus * [d_i < goal_radius]`.
    With `shared_reward` (default; VMAS's `shared_rew` too) every robot gets the team sum.

    Settings: `make_world(..., n_agents=N, options=GoToPositionOptions(...))`, or as keyword
    arguments (`vmas.make_env(scenario=GoToPosition(), shared_rew=False, ...)`), read through
    `options_class`.
    """

    options_class: type[GoToPositionOptions] = GoToPositionOptions

    def make_world(self, batch_dim: int, device: torch.device, **kwargs: object) -> World:
        read_settings(self, kwargs, default_agents=5)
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
        # What reward() and info() read: the last step's rewards `[B, N]` and the current metrics `{name: [B]}`.
        self._rewards = torch.zeros(batch_dim, self.n_agents, device=device)
        self._info: dict[str, Tensor] = {}
        return world

    # Hooks for the tasks that extend this one.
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
        # No step taken yet in the environments reset: reward 0 there.
        if env_index is None:
            self._rewards.zero_()
        else:
            self._rewards[env_index] = 0.0
        self._info = self.info_metrics()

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

    def team_reward(self, terms: dict[str, Tensor] | None = None) -> Tensor:
        """`[B, N]` per-robot rewards of moving from the potentials `_prev` to the current state.

        `terms`: the current `shaping_terms()` (computed when not given). Changes nothing;
        `post_step` moves the potentials on.
        """
        terms = self.shaping_terms() if terms is None else terms
        d = terms["goal_distance"]
        reward = self.progress_weight * (self._prev["goal_distance"] - d)
        reward = reward + self.goal_bonus * (d < self.goal_radius).float()
        return reward + self.extra_reward(terms)

    def extra_reward(self, terms: dict[str, Tensor]) -> Tensor:
        return torch.zeros_like(terms["goal_distance"])

    def post_step(self) -> None:
        """Once per step, after the physics step: the team's rewards `[B, N]` of the step, then the new potentials."""
        terms = self.shaping_terms()
        per_robot = self.team_reward(terms)
        if self.shared_reward:
            per_robot = per_robot.sum(dim=-1, keepdim=True).expand(-1, self.n_agents).contiguous()
        self._rewards = per_robot
        self._prev = {k: v.clone() for k, v in terms.items()}
        self._info = self.info_metrics()

    def reward(self, agent: Agent) -> Tensor:
        """`[B]` this agent's reward of the last step (0 where no step was taken since the reset)."""
        return self._rewards[:, agent.team_index]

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

    def done(self) -> Tensor:
        """`[B]` all False: no terminal state (VMAS truncates at `max_steps`)."""
        return torch.zeros(self.world.batch_dim, dtype=torch.bool, device=self.world.device)


@dataclass
class FlockingOptions(GoToPositionOptions):
    """Settings of the flocking scenario (T2): T1's, plus cohesion and collisions."""

    cohesion_weight: float = setting(10.0, "weight of the spacing term D_i")
    desired_distance: float = setting(0.15, "spacing the robots should hold", ge=0)
    collision_penalty: float = setting(-1.0, "reward per robot touched")


class Flocking(GoToPosition):
    """T2: go to position while holding `desired_distance` to the others, without touching.

    Adds `D_prev - D` with `D_i = cohesion_weight * mean_{j != i} (|p_i - p_j| - desired_distance)^2`,
    and `collision_penalty` for every robot touched.
    """

    options_class = FlockingOptions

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


@dataclass
class ObstacleAvoidanceOptions(FlockingOptions):
    """Settings of the obstacle-avoidance scenario (T3): T2's, plus the obstacle and the starts."""

    obstacle_radius: float = setting(0.1, "obstacle radius", gt=0)
    obstacle_pos: tuple[float, ...] = setting((-0.1, 0.1), "obstacle position (x, y) unless randomized", min_len=2)
    obstacle_penalty: float = setting(-10.0, "reward of a robot touching the obstacle")
    start_centre: tuple[float, ...] = setting((0.6, -0.6), "centre of the start grid (x, y)", min_len=2)
    start_jitter: float = setting(0.1, "the start centre moves uniformly up to this far per axis", ge=0)
    randomize_goal: bool = setting(False, "draw the goal in goal_region")
    randomize_obstacle: bool = setting(False, "put the obstacle at a random point of the way to the goal")
    goal_region: tuple[float, ...] = setting((-1.0, -0.2, 0.2, 1.0), "box x0, x1, y0, y1 of random goals", min_len=4)

    def check(self, path: str) -> None:
        super().check(path)
        for name, size in (("obstacle_pos", 2), ("start_centre", 2), ("goal_region", 4)):
            if len(getattr(self, name)) != size:
                raise ConfigError(f"{path}.{name}", f"needs {size} numbers, got {list(getattr(self, name))}")


class ObstacleAvoidance(Flocking):
    """T3: flocking to the goal past an obstacle; `obstacle_penalty` to a robot that touches it.

    Robots start around `start_centre`. `randomize_goal` draws the goal in the
    `goal_region` box; `randomize_obstacle` puts the obstacle at a random point of the
    way from the start to the goal (fraction 0.35-0.65, side offset up to 0.1).
    """

    landmark_dim = 3  # obstacle position and radius
    options_class = ObstacleAvoidanceOptions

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
            pos = torch.tensor(self.obstacle_pos, device=device, dtype=torch.float32).expand(batch, 2)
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
