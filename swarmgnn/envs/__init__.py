"""Tasks: batched `TeamEnv`s, registered by name."""

from swarmgnn.envs.registry import TASKS, make_task

__all__ = ["TASKS", "make_task"]
