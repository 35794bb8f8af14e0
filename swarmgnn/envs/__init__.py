"""Tasks: batched `TeamEnv`s, registered by name."""

from swarmgnn.envs.registry import TASKS, make_task, task_spec
from swarmgnn.envs.spec import TaskSpec

__all__ = ["TASKS", "TaskSpec", "make_task", "task_spec"]
