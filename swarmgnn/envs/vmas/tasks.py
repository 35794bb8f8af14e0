"""The registered VMAS tasks: each config class is the scenario's settings plus the graph settings
of `VmasTeamEnv`, and builds the batched env.

Every VMAS task takes its shared-reward setting under either name, `shared_reward` or VMAS's
`shared_rew`; both read the same value and `to_dict` writes it once (`shared_reward` for the swarm
tasks, `shared_rew` for navigation), so a written config reads back equal.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar

from swarmgnn.core.components import TaskConfig
from swarmgnn.core.config import setting
from swarmgnn.envs.vmas.adapter import VmasTeamEnv
from swarmgnn.envs.vmas.allocation import TaskAllocation, TaskAllocationOptions
from swarmgnn.envs.vmas.navigation import Navigation
from swarmgnn.envs.vmas.swarm import (
    Flocking,
    FlockingOptions,
    GoToPosition,
    GoToPositionOptions,
    ObstacleAvoidance,
    ObstacleAvoidanceOptions,
    check_alias,
    settle_alias,
)


@dataclass
class VmasGraphSettings(TaskConfig):
    """Graph settings of every VMAS task (`task.options.knn_k`, `task.options.max_neighbours`)."""

    knn_k: int = setting(4, "k of the knn topology", ge=1)
    max_neighbours: int | None = setting(None, "cap of each robot's robot neighbours (null: none)", ge=1)
    continuous_actions: bool = setting(
        False, "each robot acts with a force in [-u_range, u_range]^2 instead of one of the 9 grid pushes"
    )

    scenario_class: ClassVar[type] = GoToPosition

    @property
    def action_type(self) -> str:  # type: ignore[override]
        """The kind of the env's action space: "continuous" with `continuous_actions`, else "discrete"."""
        return "continuous" if self.continuous_actions else "discrete"

    def scenario_kwargs(self) -> dict[str, Any]:
        """What `make_world` gets besides `n_agents`: these settings as the scenario's options."""
        return {"options": self}

    def build(self, spec: Any, device: str, seed: int) -> VmasTeamEnv:
        return VmasTeamEnv(
            self.scenario_class(),
            **spec.sizes(),
            device=device,
            seed=seed,
            topology=spec.topology,
            comm_range=spec.comm_range,
            landmark_range=spec.landmark_range,
            agent_id_feature=spec.agent_id_feature,
            typed_edges=spec.typed_edges,
            knn_k=self.knn_k,
            max_neighbours=self.max_neighbours,
            scenario_kwargs=self.scenario_kwargs(),
            continuous_actions=self.continuous_actions,
        )


@dataclass
class GoToPositionTask(GoToPositionOptions, VmasGraphSettings):
    name: ClassVar[str] = "go_to_position"
    description: ClassVar[str] = "T1 (VMAS): every robot drives to one goal; progress + on-goal reward"
    scenario_class: ClassVar[type] = GoToPosition


@dataclass
class FlockingTask(FlockingOptions, VmasGraphSettings):
    name: ClassVar[str] = "flocking"
    description: ClassVar[str] = "T2 (VMAS): go to the goal holding 0.15 spacing, collisions penalized"
    scenario_class: ClassVar[type] = Flocking


@dataclass
class ObstacleAvoidanceTask(ObstacleAvoidanceOptions, VmasGraphSettings):
    name: ClassVar[str] = "obstacle_avoidance"
    description: ClassVar[str] = "T3 (VMAS): flocking to the goal past an obstacle (landmark node)"
    scenario_class: ClassVar[type] = ObstacleAvoidance


@dataclass
class NavigationTask(VmasGraphSettings):
    """VMAS's own navigation scenario; its settings keep VMAS's names and defaults.

    The shared-reward setting is VMAS's `shared_rew`; `shared_reward` (the swarm tasks' name) sets
    it too.
    """

    name: ClassVar[str] = "navigation"
    description: ClassVar[str] = "VMAS's own navigation: each robot to its own goal, lidar, collisions penalized"
    scenario_class: ClassVar[type] = Navigation

    collisions: bool = setting(True, "robots collide (and see each other with lidar)")
    world_spawning_x: float = setting(1.0, "entities spawn with |x| below this", gt=0)
    world_spawning_y: float = setting(1.0, "entities spawn with |y| below this", gt=0)
    enforce_bounds: bool = setting(False, "keep the robots inside the spawning box")
    agents_with_same_goal: int = setting(1, "robots sharing each goal", ge=1)
    split_goals: bool = setting(False, "split the robots sharing a goal into two teams")
    observe_all_goals: bool = setting(False, "every robot observes every goal")
    lidar_range: float = setting(0.35, "lidar range", gt=0)
    agent_radius: float = setting(0.1, "robot radius", gt=0)
    comms_range: float = setting(0.0, "VMAS's own communication range (drawn only)", ge=0)
    n_lidar_rays: int = setting(12, "lidar rays", ge=1, le=10_000)
    shared_rew: bool | None = setting(
        None, "every robot gets the team's reward (null: as shared_reward, true if neither is given)"
    )
    shared_reward: bool | None = setting(None, "swarmgnn's name for shared_rew; give either")
    pos_shaping_factor: float = setting(1.0, "reward per unit of distance gained towards the goal")
    final_reward: float = setting(0.01, "reward when all robots are on their goals")
    agent_collision_penalty: float = setting(-1.0, "reward per collision")

    def __post_init__(self) -> None:
        settle_alias(self, "shared_rew", "shared_reward", default=True)

    def check(self, path: str) -> None:
        check_alias(self, "shared_rew", "shared_reward", path)

    def to_dict(self) -> dict[str, Any]:
        """The settings with the shared-reward setting once, as `shared_rew` (`shared_reward` always equals it)."""
        out = super().to_dict()
        del out["shared_reward"]
        return out

    def scenario_kwargs(self) -> dict[str, Any]:
        own = {f.name for f in dataclasses.fields(VmasGraphSettings)}  # the adapter's, not VMAS's
        return {k: v for k, v in self.to_dict().items() if k not in own}


@dataclass
class TaskAllocationTask(TaskAllocationOptions, VmasGraphSettings):
    """Task allocation in clutter; `max_steps` defaults to 50, where the greedy nearest-task
    controller completes at most 80% of the tasks (7.4 of 10) and the assignment expert more (8.3).
    Actions are continuous forces by default (the paper's), grid pushes with
    `continuous_actions: false`."""

    continuous_actions: bool = setting(
        True, "each robot acts with a force in [-u_range, u_range]^2 (false: one of the 9 grid pushes)"
    )
    name: ClassVar[str] = "task_allocation"
    baselines: ClassVar[tuple[str, ...]] = ("random", "idle", "nearest_task", "assignment")
    normalizing_expert: ClassVar[str] = "assignment"
    description: ClassVar[str] = "VMAS: robots visit tasks (each pays once, to the first robot) among box obstacles"
    scenario_class: ClassVar[type] = TaskAllocation
    spec_defaults: ClassVar[dict[str, Any]] = {"max_steps": 50, "n_agents": 3}


VMAS_TASKS = (GoToPositionTask, FlockingTask, ObstacleAvoidanceTask, NavigationTask, TaskAllocationTask)
