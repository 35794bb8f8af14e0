"""The task registry: name -> the task's config class (its `task.options`), which builds the batched `TeamEnv`."""

from __future__ import annotations

from typing import Any

from swarmgnn.core.components import TaskConfig
from swarmgnn.core.env import TeamEnv
from swarmgnn.core.registry import Registry
from swarmgnn.envs.coverage import CoverageTask
from swarmgnn.envs.data_distribution import DataDistributionTask
from swarmgnn.envs.flocking import PointFlockingTask
from swarmgnn.envs.spec import TaskSpec, parse_task, split_task_kwargs
from swarmgnn.envs.vmas.tasks import VMAS_TASKS

TASKS: Registry[type[TaskConfig]] = Registry("task")
for _task in (*VMAS_TASKS, PointFlockingTask, CoverageTask, DataDistributionTask):
    TASKS.add(_task)


def task_spec(raw: Any, path: str = "task") -> TaskSpec:
    """The checked `TaskSpec` of a raw `task:` mapping (`{name, n_agents, ..., options: {...}}`)."""
    return parse_task(TASKS, raw, path)


def make_task(name: str, device: str = "cpu", seed: int = 0, **kwargs: Any) -> TeamEnv:
    """Build the registered task `name` with B = `num_envs` environments of `n_agents` robots.

    `kwargs` are the common settings (`n_agents`, `num_envs`, `max_steps`, `topology`, ...) and
    the task's own options side by side (`make_task("flocking", num_envs=4, shared_reward=False)`).
    """
    common, options = split_task_kwargs(kwargs)
    return task_spec({"name": name, **common, "options": options}).build(device=device, seed=seed)
