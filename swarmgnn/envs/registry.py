"""The task registry: name -> function that builds a batched `TeamEnv`."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from swarmgnn.core.env import TeamEnv
from swarmgnn.core.registry import Registry
from swarmgnn.envs.flocking import make_point_flocking
from swarmgnn.envs.vmas import Flocking, GoToPosition, ObstacleAvoidance, VmasTeamEnv
from swarmgnn.envs.vmas.navigation import Navigation

TaskFactory = Callable[..., TeamEnv]
TASKS: Registry[TaskFactory] = Registry("task")


def _vmas_task(scenario_class: type[GoToPosition]) -> TaskFactory:
    def make(num_envs: int, n_agents: int, device: str = "cpu", seed: int = 0, **options: Any) -> TeamEnv:
        return VmasTeamEnv(scenario_class(), num_envs=num_envs, n_agents=n_agents, device=device, seed=seed, **options)

    return make


TASKS.register("go_to_position", "T1 (VMAS): every robot drives to one goal; progress + on-goal reward")(
    _vmas_task(GoToPosition)
)
TASKS.register("flocking", "T2 (VMAS): go to the goal holding 0.15 spacing, collisions penalized")(_vmas_task(Flocking))
TASKS.register("obstacle_avoidance", "T3 (VMAS): flocking to the goal past an obstacle (landmark node)")(
    _vmas_task(ObstacleAvoidance)
)

TASKS.register("point_flocking", "CoRL'19 point-mass flocking (pure torch): align velocities, delayed K-hop levels")(
    make_point_flocking
)

TASKS.register("navigation", "VMAS's own navigation: each robot to its own goal, lidar, collisions penalized")(
    _vmas_task(Navigation)  # type: ignore[arg-type]
)


def make_task(name: str, **kwargs: Any) -> TeamEnv:
    """Build the registered task `name` with B = `num_envs` environments of `n_agents` robots."""
    return TASKS.get(name, field="task.name")(**kwargs)
