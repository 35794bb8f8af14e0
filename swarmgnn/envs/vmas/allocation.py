"""Multi-robot task allocation in clutter as a VMAS scenario (`task_allocation`).

R holonomic robots visit T points of interest (tasks) among O impassable boxes in a square
arena. Each task pays once, to the first robot whose centre comes within `task_radius` of it;
then it is closed for the rest of the episode.

- Arena: `[-arena_size, arena_size]^2`. VMAS clamps every robot's centre to
  `arena_size - agent_radius` per axis (the world's `x_semidim` / `y_semidim`): there are no
  wall entities, and the robot's body stays inside the arena.
- Placement at every reset: boxes, then tasks, then robots, each drawn uniformly inside the
  arena, batched over the environments being reset (`place_apart`). Every entity is a disk for
  this test: a robot of `agent_radius`, a task of `max(task_radius, agent_radius)` (so a robot
  centred on it clears every box), a box of half its diagonal; any two are at least
  `spawn_gap` apart surface to surface. Rejection sampling in vectorized rounds: per entity at
  most `MAX_ROUNDS` rounds of `CANDIDATES` candidates per environment, else a `ConfigError`
  (the arena is too crowded for the counts and sizes).
- Completion: at the end of each step, a task open at the step's start is completed by the
  robots within `task_radius` of it; where several are (the same step), the lowest robot index
  completes it. A robot passing through a task within one step without ending inside does not
  complete it. The open tasks are `task_open [B, T]` (bool).
- Reward per robot (`post_step`, once per step for the team; `reward(agent)` only reads it):
  `completion_weight * R_comp + distance_weight * R_dist - contact_weight * R_coll`, with
  `R_comp` the tasks this robot completed this step; `R_dist` the distance gained this step to
  the nearest task among those open at the step's start (previous minus current distance; 0
  where none is open), so a task closing does not make the jump to the next one a penalty;
  `R_coll` the boxes this robot touches (surface gap <= `collision_gap`), plus the robots it
  touches with `penalize_robot_contacts`. With `shared_reward` (VMAS's `shared_rew` too) every
  robot gets the team's sum.
- `done()`: every task completed (`VmasTeamEnv` reports that as `terminated`); the step limit is
  the env's `max_steps` (50 by default for the registered task: with the default sizes the greedy
  nearest-task controller completes 7.4 of 10 tasks in 50 steps, the assignment expert 8.3;
  docs/results/task_allocation.md).
- Metrics (`info(agent)`, `[B]` floats, team values; "sum" ones are this step's counts, the
  adapter sums them over the episode): `tasks_completed` (closed tasks), `all_done` (1 where all
  are), `completion_steps` (the step at which the last task was completed; the steps taken so
  far while some are open), `duplicate_approaches` (pairs of robots whose nearest open task is
  the same one and who both got closer to it this step), `obstacle_collisions` (robot-box pairs
  touching), `robot_collisions` (robot pairs touching).
- Graph observations: robots are agent nodes with `[pos, vel]` (`observation(agent)`); tasks and
  boxes are landmark nodes (`landmark_features`) with `[is_task, is_box, active, size_x,
  size_y]`: `active` is 0 for a closed task, 1 for open tasks and boxes; a closed task keeps
  its node and position (the layout and sizes stay fixed) but is hidden from the graph
  (`landmark_visible`: it sends no edges) and from the images; the size is the box's length
  and width, the task's diameter. With `observe_entities` the VMAS observation adds every task
  (position relative to the robot, zero when closed, and the open flag) and every box (relative
  position) for flat-vector policies; the node features then depend on T and O.
- Image observations (`image_obs`): each robot's world-aligned RGB crop `image_fov` wide and
  `image_size` pixels a side, centred on it (`extra_observations`, through `sensors`): white floor,
  grey beyond the arena, red boxes, green open tasks (closed ones vanish), blue robots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import torch
from torch import Tensor
from vmas.simulator.core import Agent, Box, Landmark, Sphere, World
from vmas.simulator.scenario import BaseScenario
from vmas.simulator.utils import Color

from swarmgnn.core.config import Config, setting
from swarmgnn.core.errors import ConfigError
from swarmgnn.envs.vmas.swarm import TeamMetrics, check_alias, read_settings, settle_alias
from swarmgnn.sensors.raster import robot_crops
from swarmgnn.sensors.scene import Boxes, Circles, Scene

CANDIDATES = 16  # candidate positions drawn per environment in one placement round
MAX_ROUNDS = 64  # placement rounds per entity before the arena counts as too crowded
LANDMARK_DIM = 5  # is_task, is_box, active, size_x, size_y
# Image colours (RGB in [0, 1]): what lies outside the arena, boxes, open tasks, robots; the floor is white.
OUTSIDE_COLOUR = (0.5, 0.5, 0.5)
BOX_COLOUR = (0.85, 0.15, 0.15)
TASK_COLOUR = (0.15, 0.7, 0.15)
ROBOT_COLOUR = (0.15, 0.3, 0.85)


@dataclass
class TaskAllocationOptions(Config):
    """Settings of the task-allocation scenario."""

    num_tasks: int = setting(10, "T, tasks (points of interest) per environment", ge=1, le=10_000)
    num_obstacles: int = setting(10, "O, box obstacles per environment", ge=0, le=10_000)
    arena_size: float = setting(1.0, "the arena is [-arena_size, arena_size]^2", gt=0)
    agent_radius: float = setting(0.05, "robot radius", gt=0)
    task_radius: float = setting(0.05, "a robot whose centre is this close to an open task completes it", gt=0)
    box_length: float = setting(0.2, "box extent along x", gt=0)
    box_width: float = setting(0.2, "box extent along y", gt=0)
    spawn_gap: float = setting(0.02, "least surface gap between any two entities at a reset", ge=0)
    dt: float = setting(0.1, "simulation time step", gt=0)
    drag: float = setting(0.25, "velocity drag per step", ge=0, le=1)
    u_range: float = setting(1.0, "largest force per axis (a discrete push is this force)", gt=0)
    completion_weight: float = setting(
        20.0,
        "a1, reward per task completed (to the completing robot): worth several times the distance reward of"
        " reaching a task (about distance_weight x 0.5), so finishing tasks dominates approaching them",
    )
    distance_weight: float = setting(
        10.0,
        "a2, reward per unit of distance gained to the nearest open task (T1's progress weight: about 0.3 a"
        " step at full speed), the dense signal between completions",
    )
    contact_weight: float = setting(
        1.0,
        "a3, penalty per box (and robot, see penalize_robot_contacts) touched per step: about three steps of"
        " full-speed progress, enough to steer round boxes without making the robots shy of approaching tasks",
        ge=0,
    )
    penalize_robot_contacts: bool = setting(False, "robot-robot contacts count in R_coll too")
    collision_gap: float = setting(0.005, "entities whose surfaces are this close touch", ge=0)
    observe_entities: bool = setting(
        False, "the VMAS observation adds every task and box (for flat-vector policies; graphs see them as nodes)"
    )
    image_obs: bool = setting(
        False, "every robot also observes a robot-centred RGB crop (agent_image [B, N, 3, S, S] uint8)"
    )
    image_size: int = setting(64, "S, pixels per side of a robot's crop", ge=8, le=1024)
    image_fov: float = setting(1.0, "world width (and height) a robot's crop covers", gt=0)
    shared_reward: bool | None = setting(
        None, "every robot gets the team's summed reward (null: as shared_rew, false if neither is given)"
    )
    shared_rew: bool | None = setting(None, "VMAS's name for shared_reward; give either")

    def __post_init__(self) -> None:
        settle_alias(self, "shared_reward", "shared_rew", default=False)

    def check(self, path: str) -> None:
        check_alias(self, "shared_reward", "shared_rew", path)
        largest = max(self.agent_radius, self.task_radius, math.hypot(self.box_length, self.box_width) / 2)
        if largest >= self.arena_size:
            raise ConfigError(f"{path}.arena_size", f"must exceed the largest entity's radius {largest}")

    def to_dict(self) -> dict[str, Any]:
        """The settings with the shared-reward setting once, as `shared_reward` (`shared_rew` always equals it)."""
        out = super().to_dict()
        del out["shared_rew"]
        return out


def place_apart(radii: Tensor, batch: int, half: float, gap: float) -> Tensor:
    """Positions `[batch, K, 2]` of K disks of `radii [K]` inside `[-half, half]^2`, any two at
    least `gap` apart surface to surface, drawn in order.

    Per disk: rounds of `CANDIDATES` uniform candidates for every environment still without a
    position, the first candidate clear of the disks already placed kept; at most `MAX_ROUNDS`
    rounds, else a `ConfigError`. Draws from torch's global generator (VMAS seeds it).
    """
    device = radii.device
    pos = torch.zeros(batch, len(radii), 2, device=device)
    rows = torch.arange(batch, device=device)
    for k in range(len(radii)):
        limit = half - float(radii[k])
        todo = torch.ones(batch, dtype=torch.bool, device=device)
        for _ in range(MAX_ROUNDS):
            candidates = (torch.rand(batch, CANDIDATES, 2, device=device) * 2 - 1) * limit
            if k:
                clearance = torch.cdist(candidates, pos[:, :k]) - radii[:k] - radii[k]  # [batch, C, k]
                clear = (clearance >= gap).all(dim=-1)
            else:
                clear = torch.ones(batch, CANDIDATES, dtype=torch.bool, device=device)
            found = clear.any(dim=1)
            first = clear.float().argmax(dim=1)  # the first clear candidate (argmax returns the first maximum)
            take = todo & found
            pos[take, k] = candidates[rows, first][take]
            todo &= ~found
            if not bool(todo.any()):
                break
        else:
            raise ConfigError(
                "task.options.arena_size",
                f"could not place entity {k} of {len(radii)} clear of the others in {MAX_ROUNDS} rounds;"
                " use a larger arena, fewer or smaller entities, or a smaller spawn_gap",
            )
    return pos


def box_gap(pos: Tensor, centres: Tensor, half_extent: Tensor, radius: float) -> Tensor:
    """Surface gaps `[B, N, O]` between disks at `pos [B, N, 2]` of `radius` and axis-aligned boxes
    at `centres [B, O, 2]` with half extents `half_extent [2]` (negative: overlapping)."""
    outside = ((pos.unsqueeze(2) - centres.unsqueeze(1)).abs() - half_extent).clamp_min(0.0)
    return outside.norm(dim=-1) - radius


def nearest_open(distance: Tensor, task_open: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """For `distance [B, N, T]` and `task_open [B, T]`: each robot's nearest open task `[B, N]`
    (index), its distance `[B, N]` (inf where none is open) and whether any is open `[B, 1]`."""
    masked = distance.masked_fill(~task_open.unsqueeze(1), math.inf)
    value, index = masked.min(dim=-1)
    return index, value, task_open.any(dim=-1, keepdim=True)


def completions(distance: Tensor, task_open: Tensor, task_radius: float) -> tuple[Tensor, Tensor]:
    """Which open tasks are completed and by whom: `completed [B, T]` (bool) and
    `per_robot [B, N]` (tasks each robot completed), from `distance [B, N, T]` robot-task centre
    distances. A task is completed by the lowest-index robot within `task_radius` of it."""
    within = (distance <= task_radius) & task_open.unsqueeze(1)  # [B, N, T]
    completed = within.any(dim=1)
    winner = within.float().argmax(dim=1)  # [B, T]: the first robot within radius
    per_robot = torch.zeros(distance.shape[:2], device=distance.device)
    per_robot.scatter_add_(1, winner, completed.float())
    return completed, per_robot


def duplicate_pairs(prev_distance: Tensor, distance: Tensor, task_open: Tensor) -> Tensor:
    """`[B]` pairs of robots whose nearest open task (among `task_open [B, T]`, at the current
    positions) is the same and who both got closer to it since the last step.
    `prev_distance`, `distance`: `[B, N, T]` robot-task distances then and now."""
    index, _, any_open = nearest_open(distance, task_open)
    closer = distance.gather(2, index.unsqueeze(-1)) < prev_distance.gather(2, index.unsqueeze(-1))
    approaching = closer.squeeze(-1) & any_open  # [B, N]
    per_task = torch.zeros(task_open.shape, device=distance.device)
    per_task.scatter_add_(1, index, approaching.float())  # approaching robots per task [B, T]
    return (per_task * (per_task - 1) / 2).sum(dim=-1)


class TaskAllocation(TeamMetrics, BaseScenario):
    """Robots complete tasks (each once, by the first robot there) among box obstacles.

    Settings: `make_world(..., n_agents=R, options=TaskAllocationOptions(...))`, or as keyword
    arguments (`vmas.make_env(scenario=TaskAllocation(), num_tasks=5, ...)`). See the module
    docstring for the rules.
    """

    options_class: type[TaskAllocationOptions] = TaskAllocationOptions
    landmark_dim = LANDMARK_DIM
    done_terminates = True  # VmasTeamEnv: an env whose done() is True ends its episode as terminated

    def make_world(self, batch_dim: int, device: torch.device, **kwargs: object) -> World:
        n_agents = read_settings(self, kwargs, default_agents=3)

        bound = self.arena_size - self.agent_radius
        world = World(batch_dim, device, dt=self.dt, drag=self.drag, x_semidim=bound, y_semidim=bound)
        for i in range(n_agents):
            agent = Agent(
                name=f"agent_{i}",
                shape=Sphere(self.agent_radius),
                u_range=self.u_range,
                discrete_action_nvec=[3, 3],
                color=Color.BLUE,
            )
            agent.team_index = i  # its column in the team's [B, N] tensors
            world.add_agent(agent)
        self.task_landmarks = [
            Landmark(name=f"task_{k}", collide=False, shape=Sphere(self.task_radius), color=Color.GREEN)
            for k in range(self.num_tasks)
        ]
        self.box_landmarks = [
            Landmark(
                name=f"box_{k}",
                collide=True,
                movable=False,
                shape=Box(length=self.box_length, width=self.box_width),
                color=Color.RED,
            )
            for k in range(self.num_obstacles)
        ]
        for landmark in (*self.task_landmarks, *self.box_landmarks):
            world.add_landmark(landmark)

        self.box_half = torch.tensor([self.box_length / 2, self.box_width / 2], device=device)
        box_r = math.hypot(self.box_length, self.box_width) / 2
        task_r = max(self.task_radius, self.agent_radius)
        self.spawn_radii = torch.tensor(
            [box_r] * self.num_obstacles + [task_r] * self.num_tasks + [self.agent_radius] * n_agents, device=device
        )
        # Per-environment state, set at resets and moved on in post_step.
        self.task_open = torch.ones(batch_dim, self.num_tasks, dtype=torch.bool, device=device)
        self.prev_pos = torch.zeros(batch_dim, n_agents, 2, device=device)
        self.step_count = torch.zeros(batch_dim, dtype=torch.long, device=device)
        self.finish_step = torch.zeros(batch_dim, dtype=torch.long, device=device)
        self.duplicates = torch.zeros(batch_dim, device=device)
        # What reward() and info() read: the last step's rewards `[B, N]` and the current metrics `{name: [B]}`.
        self._rewards = torch.zeros(batch_dim, n_agents, device=device)
        self._info: dict[str, Tensor] = {}
        return world

    # --- batched state ---------------------------------------------------------------
    def positions(self) -> Tensor:
        """`[B, N, 2]` robot positions."""
        return torch.stack([a.state.pos for a in self.world.agents], dim=1)

    def velocities(self) -> Tensor:
        """`[B, N, 2]` robot velocities."""
        return torch.stack([a.state.vel for a in self.world.agents], dim=1)

    def task_positions(self) -> Tensor:
        """`[B, T, 2]`."""
        return torch.stack([t.state.pos for t in self.task_landmarks], dim=1)

    def box_positions(self) -> Tensor:
        """`[B, O, 2]` box centres."""
        if not self.box_landmarks:
            return torch.zeros(self.world.batch_dim, 0, 2, device=self.world.device)
        return torch.stack([b.state.pos for b in self.box_landmarks], dim=1)

    def task_distances(self, pos: Tensor | None = None) -> Tensor:
        """`[B, N, T]` distances of robots at `pos [B, N, 2]` (default: where they are) to every task."""
        return torch.cdist(self.positions() if pos is None else pos, self.task_positions())

    def obstacle_contacts(self) -> Tensor:
        """`[B, N]` boxes each robot touches."""
        gap = box_gap(self.positions(), self.box_positions(), self.box_half, self.agent_radius)
        return (gap <= self.collision_gap).float().sum(dim=-1)

    def robot_contacts(self) -> Tensor:
        """`[B, N]` other robots each robot touches."""
        pos = self.positions()
        touching = torch.cdist(pos, pos) - 2 * self.agent_radius <= self.collision_gap
        touching.diagonal(dim1=1, dim2=2).fill_(False)
        return touching.float().sum(dim=-1)

    def team_state(self) -> dict[str, Tensor]:
        """What experts see: `pos`, `vel [B, N, 2]`, `tasks [B, T, 2]`, `task_open [B, T]` (bool),
        `boxes [B, O, 2]` (centres), `box_size [B, O, 2]` (length, width; axis-aligned), and
        `agent_radius`, `task_radius`, `arena_size` `[B]`."""
        boxes = self.box_positions()
        size = torch.tensor([self.box_length, self.box_width], device=boxes.device).expand_as(boxes)
        batch = self.world.batch_dim
        return {
            "agent_radius": torch.full((batch,), self.agent_radius, device=boxes.device),
            "task_radius": torch.full((batch,), self.task_radius, device=boxes.device),
            "arena_size": torch.full((batch,), self.arena_size, device=boxes.device),
            "pos": self.positions(),
            "vel": self.velocities(),
            "tasks": self.task_positions(),
            "task_open": self.task_open.clone(),
            "boxes": boxes,
            "box_size": size,
        }

    def landmark_features(self) -> tuple[Tensor, Tensor]:
        """Landmark nodes, tasks then boxes: features `[B, T + O, 5]` = `[is_task, is_box, active,
        size_x, size_y]` and positions `[B, T + O, 2]`."""
        b, t, o = self.world.batch_dim, self.num_tasks, self.num_obstacles
        device = self.world.device
        tasks = torch.zeros(b, t, LANDMARK_DIM, device=device)
        tasks[..., 0] = 1.0
        tasks[..., 2] = self.task_open.float()
        tasks[..., 3:] = 2 * self.task_radius
        boxes = torch.zeros(b, o, LANDMARK_DIM, device=device)
        boxes[..., 1] = 1.0
        boxes[..., 2] = 1.0
        boxes[..., 3] = self.box_length
        boxes[..., 4] = self.box_width
        return torch.cat([tasks, boxes], dim=1), torch.cat([self.task_positions(), self.box_positions()], dim=1)

    # --- VMAS scenario interface ---------------------------------------------------------
    def reset_world_at(self, env_index: int | None = None) -> None:
        batch = self.world.batch_dim if env_index is None else 1
        pos = place_apart(self.spawn_radii, batch, self.arena_size, self.spawn_gap)
        # VMAS's world.reset has zeroed the velocities; the spawn order is boxes, tasks, robots.
        entities = [*self.box_landmarks, *self.task_landmarks, *self.world.agents]
        for k, entity in enumerate(entities):
            entity.set_pos(pos[:, k] if env_index is None else pos[0, k], batch_index=env_index)
        where = slice(None) if env_index is None else env_index
        self.task_open[where] = True
        self.prev_pos[where] = self.positions()[where]
        self.step_count[where] = 0
        self.finish_step[where] = 0
        self.duplicates[where] = 0.0
        self._rewards[where] = 0.0  # no step taken yet in the environments reset: reward 0 there
        self._show_open_tasks()
        self._info = self.info_metrics()

    def team_reward(self) -> tuple[Tensor, Tensor, Tensor]:
        """The step from `prev_pos` (tasks open as in `task_open`) to the current positions, without
        changing anything: per-robot rewards `[B, N]` (before sharing), `completed [B, T]` and
        duplicate approaches `[B]`."""
        prev_distance, distance = self.task_distances(self.prev_pos), self.task_distances()
        _, prev_nearest, any_open = nearest_open(prev_distance, self.task_open)
        _, nearest, _ = nearest_open(distance, self.task_open)
        r_dist = torch.where(any_open, prev_nearest - nearest, torch.zeros_like(nearest))
        completed, r_comp = completions(distance, self.task_open, self.task_radius)
        r_coll = self.obstacle_contacts()
        if self.penalize_robot_contacts:
            r_coll = r_coll + self.robot_contacts()
        reward = self.completion_weight * r_comp + self.distance_weight * r_dist - self.contact_weight * r_coll
        return reward, completed, duplicate_pairs(prev_distance, distance, self.task_open)

    def post_step(self) -> None:
        """Once per step, after the physics step: the team's rewards `[B, N]`, the tasks completed,
        the counters and the metrics."""
        reward, completed, duplicates = self.team_reward()
        if self.shared_reward:
            reward = reward.sum(dim=-1, keepdim=True).expand(-1, self.n_agents).contiguous()
        self._rewards = reward
        was_done = ~self.task_open.any(dim=-1)
        self.task_open = self.task_open & ~completed
        self.step_count = self.step_count + 1
        just_done = ~self.task_open.any(dim=-1) & ~was_done
        self.finish_step = torch.where(just_done, self.step_count, self.finish_step)
        self.duplicates = duplicates
        self.prev_pos = self.positions().clone()
        self._show_open_tasks()
        self._info = self.info_metrics()

    def _show_open_tasks(self) -> None:
        """VMAS draws only the open tasks."""
        for k, landmark in enumerate(self.task_landmarks):
            landmark.is_rendering[:] = self.task_open[:, k]

    def reward(self, agent: Agent) -> Tensor:
        """`[B]` this agent's reward of the last step (0 where no step was taken since the reset)."""
        return self._rewards[:, agent.team_index]

    def observation(self, agent: Agent) -> Tensor:
        """`[B, 4]` position and velocity; with `observe_entities` plus `[B, 3T + 2O]`: each task's
        position relative to the robot (zero when closed) and open flag, each box's relative position."""
        own = torch.cat([agent.state.pos, agent.state.vel], dim=-1)
        if not self.observe_entities:
            return own
        open_ = self.task_open.float().unsqueeze(-1)
        tasks = (self.task_positions() - agent.state.pos.unsqueeze(1)) * open_
        boxes = self.box_positions() - agent.state.pos.unsqueeze(1)
        return torch.cat([own, torch.cat([tasks, open_], dim=-1).flatten(1), boxes.flatten(1)], dim=-1)

    def scene(self) -> Scene:
        """The current state as a `Scene` for the rasterizer, drawn in this order: four grey boxes
        beyond the arena's edges (the walls), the boxes, the open tasks (closed ones invisible) and
        the robots (each robot's own disk too, at the centre of its crop)."""
        device = self.world.device
        b, a = self.world.batch_dim, self.arena_size
        far = a + self.image_fov  # the walls reach past any crop taken inside the arena
        mid = (a + far) / 2
        walls = torch.tensor([[mid, 0.0], [-mid, 0.0], [0.0, mid], [0.0, -mid]], device=device)
        wall_half = torch.tensor(
            [[(far - a) / 2, far], [(far - a) / 2, far], [far, (far - a) / 2], [far, (far - a) / 2]]
        )
        layers = (
            Boxes.of(walls.expand(b, 4, 2), wall_half.to(device), OUTSIDE_COLOUR),
            Boxes.of(self.box_positions(), (self.box_length / 2, self.box_width / 2), BOX_COLOUR),
            Circles.of(self.task_positions(), self.task_radius, TASK_COLOUR, visible=self.task_open.clone()),
            Circles.of(self.positions(), self.agent_radius, ROBOT_COLOUR),
        )
        return Scene(layers)

    def extra_observations(self) -> dict[str, Tensor]:
        """`{"landmark_visible": [B, T + O] bool}`: open tasks and every box (closed tasks send no
        edges in the graph); with `image_obs` also `{"agent_image": [B, N, 3, S, S] uint8}`, each
        robot's world-aligned crop of `scene()` centred on it, `image_fov` wide
        (`sensors.raster.robot_crops`)."""
        boxes = torch.ones(self.world.batch_dim, self.num_obstacles, dtype=torch.bool, device=self.world.device)
        extra = {"landmark_visible": torch.cat([self.task_open, boxes], dim=1)}
        if self.image_obs:
            crops = robot_crops(self.scene(), self.positions(), self.image_fov, self.image_size, dtype=torch.uint8)
            extra["agent_image"] = crops
        return extra

    def done(self) -> Tensor:
        """`[B]` every task completed."""
        return ~self.task_open.any(dim=-1)

    def step_metrics(self) -> dict[str, tuple[Tensor, str]]:
        """Task metrics of the current state: name -> (`[B]` value, "last" or "sum" over the episode)."""
        all_done = ~self.task_open.any(dim=-1)
        steps = torch.where(all_done, self.finish_step, self.step_count).float()
        return {
            "tasks_completed": ((~self.task_open).float().sum(dim=-1), "last"),
            "all_done": (all_done.float(), "last"),
            "completion_steps": (steps, "last"),
            "duplicate_approaches": (self.duplicates.clone(), "sum"),
            "obstacle_collisions": (self.obstacle_contacts().sum(dim=-1), "sum"),
            "robot_collisions": (self.robot_contacts().sum(dim=-1) / 2, "sum"),
        }
