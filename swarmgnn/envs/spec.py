"""`TaskSpec`: the `task:` section of a config, parsed whole: the settings every task shares and
the task's own `options` (an instance of the task's registered config class)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from swarmgnn.core.components import TaskConfig
from swarmgnn.core.config import Config, parse_config, setting
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.registry import Registry
from swarmgnn.graphs.build import TOPOLOGIES

# A batch of more robots (B x N) than this cannot be simulated in this machine's memory.
MAX_ROBOTS = 50_000_000
MAX_SIZE = 1_000_000  # cap of num_envs and of n_agents alone


# The robot-graph settings and their defaults: tasks that build a graph of their own (coverage's
# waypoints, data distribution's buffers) refuse any other value (`refuse_entity_graph_settings`).
ENTITY_GRAPH_DEFAULTS = (
    ("topology", "full"),
    ("landmark_range", None),
    ("agent_id_feature", False),
    ("typed_edges", False),
)


@dataclass
class TaskSpec(Config):
    """Which task, how many robots and environments, the communication graph, and the task's own options."""

    name: str = setting("go_to_position", "the registered task (swarmgnn list tasks)")
    n_agents: int = setting(5, "N, robots per environment", ge=1, le=MAX_SIZE)
    num_envs: int = setting(32, "B, environments stepped together", ge=1, le=MAX_SIZE)
    max_steps: int = setting(100, "episode length in steps", ge=1, le=1_000_000_000)
    topology: str = setting("full", "robot-robot edges: all pairs, within comm_range, or k nearest", choices=TOPOLOGIES)
    comm_range: float = setting(0.5, "communication radius of the radius topology", gt=0)
    landmark_range: float | None = setting(None, "robots sense landmarks within this range (null: all)", gt=0)
    agent_id_feature: bool = setting(False, "append each robot's index to its features")
    typed_edges: bool = setting(
        False,
        "edge features also hold their product with the source node's features, so messages tell kinds of"
        " neighbour (robots, tasks, boxes) apart without attention",
    )
    options: TaskConfig | None = setting(None, "the task's own settings (swarmgnn list TASK)")

    def check(self, path: str) -> None:
        robots = self.num_envs * self.n_agents
        if robots > MAX_ROBOTS:
            raise ConfigError(
                f"{path}.num_envs",
                f"num_envs x n_agents = {robots:,} robots in one batch; allowed: at most {MAX_ROBOTS:,}",
            )
        if self.options is not None:
            self.options.check_task(self, path)

    def to_dict(self) -> dict[str, Any]:
        out = super().to_dict()
        out["options"] = self.options.to_dict() if self.options is not None else {}
        return out

    def sizes(self) -> dict[str, int]:
        """`num_envs`, `n_agents` and `max_steps`, as the envs' keyword arguments."""
        return {"num_envs": self.num_envs, "n_agents": self.n_agents, "max_steps": self.max_steps}

    def with_sizes(self, **sizes: Any) -> TaskSpec:
        """The same task with other common settings (e.g. `n_agents=50, num_envs=100`), checked."""
        return parse_config(TaskSpec, dataclasses.replace(self, **sizes), "task")

    def build(self, device: str = "cpu", seed: int = 0) -> Any:
        """The batched `TeamEnv` of this spec."""
        assert self.options is not None, "parse the spec with parse_task"
        return self.options.build(self, device, seed)


def parse_task(tasks: Registry[type[TaskConfig]], raw: Any, path: str = "task") -> TaskSpec:
    """The `TaskSpec` of a raw `task:` mapping; the task named by `name` parses `options`.

    A task's config class may give other defaults of the common settings (`spec_defaults`, e.g.
    point_flocking's radius topology); keys the user wrote win.
    """
    if raw is None:
        raw = {}
    if not isinstance(raw, Mapping):
        raise ConfigError(path, f"expected a mapping of task settings, got {raw!r}")
    raw = dict(raw)
    name = raw.get("name", TaskSpec.name)
    task_class = tasks.get(name, field=f"{path}.name")
    options = parse_config(task_class, raw.pop("options", None), f"{path}.options")
    defaults = {k: v for k, v in task_class.spec_defaults.items() if k not in raw}
    return parse_config(TaskSpec, {**defaults, **raw, "options": options}, path)


def split_task_kwargs(kwargs: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Flat keyword arguments -> (the common `TaskSpec` settings, the task's options)."""
    common = {f.name for f in dataclasses.fields(TaskSpec)} - {"name", "options"}
    return {k: v for k, v in kwargs.items() if k in common}, {k: v for k, v in kwargs.items() if k not in common}


def refuse_entity_graph_settings(spec: TaskSpec, path: str, task: str) -> None:
    """A one-line `ConfigError` naming the first robot-graph setting of `spec` that is not at its
    default; `task` says which task and why (e.g. "coverage (its graph is the waypoint graph)")."""
    for key, unset in ENTITY_GRAPH_DEFAULTS:
        if getattr(spec, key) != unset:
            raise ConfigError(f"{path}.{key}", f"does not apply to {task}; leave it unset")
