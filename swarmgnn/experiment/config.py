"""Experiment configs: YAML files with `key=value` overrides, validated into dataclasses."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from swarmgnn.algos import LEARNER_CONFIGS, LEARNERS, uses_q_network
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.options import build_options, options_dict
from swarmgnn.envs import TASKS
from swarmgnn.models import MODELS, model_config
from swarmgnn.models.actor_critic import ACTOR_CRITIC, actor_critic_config


@dataclass
class TaskSpec:
    """Which task, how many robots and environments, the graph, and the scenario's own options."""

    name: str = "go_to_position"
    n_agents: int = 5
    num_envs: int = 32
    max_steps: int = 100
    topology: str = "full"
    comm_range: float = 0.5
    landmark_range: float | None = None
    agent_id_feature: bool = False
    options: dict = field(default_factory=dict)

    def make_kwargs(self, **overrides: Any) -> dict[str, Any]:
        """Keyword arguments for `make_task`, with `overrides` (e.g. another team size)."""
        kwargs = {
            "n_agents": self.n_agents,
            "num_envs": self.num_envs,
            "max_steps": self.max_steps,
            "topology": self.topology,
            "comm_range": self.comm_range,
            "landmark_range": self.landmark_range,
            "agent_id_feature": self.agent_id_feature,
            **self.options,
        }
        kwargs.update(overrides)
        return kwargs


@dataclass
class ComponentSpec:
    """A registered component by name, with its options."""

    name: str
    options: dict = field(default_factory=dict)


@dataclass
class TrainSpec:
    """How long to train and how often to log, checkpoint and validate.

    With `validate_every` > 0 the greedy policy is scored every that many transitions on
    `validate_episodes` episodes with seeds of their own (not the evaluation seeds); the
    best score so far is kept in `checkpoints/best.pt`.
    """

    total_transitions: int = 300_000
    log_every: int = 3200
    checkpoint_every: int = 50_000
    validate_every: int = 0
    validate_episodes: int = 32
    init_from: str | None = None  # a run folder or checkpoint whose policy weights start this run (e.g. BC -> PPO)


@dataclass
class ExperimentConfig:
    name: str = "run"
    seed: int = 0
    device: str = "cpu"
    threads: int = 1
    task: TaskSpec = field(default_factory=TaskSpec)
    model: ComponentSpec = field(default_factory=lambda: ComponentSpec("gat_q"))
    learner: ComponentSpec = field(default_factory=lambda: ComponentSpec("dqn"))
    train: TrainSpec = field(default_factory=TrainSpec)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "seed": self.seed,
            "device": self.device,
            "threads": self.threads,
            "task": options_dict(self.task),
            "model": options_dict(self.model),
            "learner": options_dict(self.learner),
            "train": options_dict(self.train),
        }


TOP_LEVEL = ("name", "seed", "device", "threads", "task", "model", "learner", "train")
DEVICES = ("cpu", "cuda")


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """`["learner.options.lr=5e-4", ...]` -> nested dict; values are parsed as YAML."""
    nested: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise ConfigError(item, "overrides look like key.path=value")
        path, raw = item.split("=", 1)
        keys = path.split(".")
        node = nested
        for key in keys[:-1]:
            node = node.setdefault(key, {})
            if not isinstance(node, dict):
                raise ConfigError(path, "sets a key inside a value that is not a mapping")
        node[keys[-1]] = yaml.safe_load(raw)
    return nested


def merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def config_from_dict(raw: dict[str, Any]) -> ExperimentConfig:
    """Validate a raw config mapping: every key known, every type right, every name registered."""
    if not isinstance(raw, dict):
        raise ConfigError("config", "must be a mapping")
    for key in raw:
        if key not in TOP_LEVEL:
            raise ConfigError(key, f"unknown key; allowed: {', '.join(TOP_LEVEL)}")
    top = build_options(
        ExperimentConfig,
        {k: raw[k] for k in ("name", "seed", "device", "threads") if k in raw},
        prefix="config",
    )
    top.task = build_options(TaskSpec, raw.get("task", {}), prefix="task")
    top.learner = build_options(ComponentSpec, raw.get("learner", {"name": "dqn"}), prefix="learner")
    LEARNERS.get(top.learner.name, field="learner.name")
    default_model = "gat_q" if uses_q_network(top.learner.name) else ACTOR_CRITIC
    top.model = build_options(ComponentSpec, raw.get("model", {"name": default_model}), prefix="model")
    top.train = build_options(TrainSpec, raw.get("train", {}), prefix="train")

    TASKS.get(top.task.name, field="task.name")
    network_config(top)
    learner_options(top).validate()
    if top.device not in DEVICES:
        raise ConfigError("device", f"unknown {top.device!r}; allowed: {', '.join(DEVICES)}")
    checks = [
        ("task.n_agents", top.task.n_agents, 1),
        ("task.num_envs", top.task.num_envs, 1),
        ("task.max_steps", top.task.max_steps, 1),
        ("threads", top.threads, 1),
        ("train.total_transitions", top.train.total_transitions, 1),
        ("train.log_every", top.train.log_every, 1),
        ("train.checkpoint_every", top.train.checkpoint_every, 1),
        ("train.validate_every", top.train.validate_every, 0),
        ("train.validate_episodes", top.train.validate_episodes, 1),
    ]
    for name, value, low in checks:
        if value < low:
            raise ConfigError(name, f"must be >= {low}, got {value}")
    return top


def network_config(config: ExperimentConfig) -> Any:
    """The validated options of the learner's network: a Q-model's config for Q-learners (DQN),
    an `ActorCriticConfig` (model name `actor_critic`) for every other learner."""
    if uses_q_network(config.learner.name):
        if config.model.name == ACTOR_CRITIC:
            raise ConfigError(
                "model.name", f"learner {config.learner.name} needs a Q-network; allowed: {', '.join(MODELS.names())}"
            )
        MODELS.get(config.model.name, field="model.name")
        return model_config(config.model.name, config.model.options)
    if config.model.name != ACTOR_CRITIC:
        raise ConfigError("model.name", f"learner {config.learner.name} trains a policy; allowed: {ACTOR_CRITIC}")
    return actor_critic_config(config.model.options)


def learner_options(config: ExperimentConfig) -> Any:
    return build_options(LEARNER_CONFIGS[config.learner.name], config.learner.options, prefix="learner.options")


def load_config(path: str | Path, overrides: list[str] | None = None) -> ExperimentConfig:
    path = Path(path)
    if not path.is_file():
        raise ConfigError("--config", f"no such file {str(path)!r}")
    try:
        raw = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as err:
        raise ConfigError("--config", f"{path} is not valid YAML ({str(err).splitlines()[0]})") from None
    return config_from_dict(merge(raw, parse_overrides(overrides or [])))
