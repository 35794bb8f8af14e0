"""Experiment configs: a YAML file plus `key=value` overrides, parsed once into one typed tree.

`config_from_dict` checks the whole mapping — every key known, every type and bound right, every
name registered, the learner, model and task fit together — and returns an `ExperimentConfig`
whose sections are typed: `task` a `TaskSpec` (its `options` the task's config instance),
`model.options` the model's config, `learner.options` the learner's, `train` a `TrainSpec`. Any
problem is one `ConfigError` naming the key path as written (`learner.options.lr`), raised before
anything is built or written.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from swarmgnn.algos import LEARNERS
from swarmgnn.core.components import LearnerConfig, ModelConfig
from swarmgnn.core.config import Config, parse_config, setting
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.registry import Registry
from swarmgnn.envs import TaskSpec, task_spec
from swarmgnn.models import MODELS

DEVICES = ("cpu", "cuda")
# Default model of each kind of network a learner trains.
DEFAULT_MODEL = {"q_network": "gat_q", "actor_critic": "actor_critic"}


@dataclass
class ModelSpec(Config):
    """`model:`: a registered model by name, with its typed options."""

    name: str = setting("gat_q", "the registered model (swarmgnn list models)")
    options: ModelConfig | None = setting(None, "the model's settings (swarmgnn list MODEL)")

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "options": self.options.to_dict() if self.options is not None else {}}


@dataclass
class LearnerSpec(Config):
    """`learner:`: a registered learner by name, with its typed options."""

    name: str = setting("dqn", "the registered learner (swarmgnn list learners)")
    options: LearnerConfig | None = setting(None, "the learner's settings (swarmgnn list LEARNER)")

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "options": self.options.to_dict() if self.options is not None else {}}


@dataclass
class TrainSpec(Config):
    """How long to train and how often to log, checkpoint and validate.

    With `validate_every` > 0 the greedy policy is scored every that many transitions on
    `validate_episodes` episodes with seeds of their own (not the evaluation seeds); the
    best score so far is kept in `checkpoints/best.pt`.
    """

    total_transitions: int = setting(300_000, "environment transitions to train for", ge=1, le=10**13)
    log_every: int = setting(3200, "transitions between rows of metrics.csv", ge=1)
    checkpoint_every: int = setting(50_000, "transitions between checkpoints/last.pt writes", ge=1)
    validate_every: int = setting(0, "transitions between greedy validations (0: none)", ge=0)
    validate_episodes: int = setting(32, "episodes of each validation (run as one batch)", ge=1, le=100_000)
    init_from: str | None = setting(
        None, "run folder or checkpoint whose policy weights start this run (e.g. BC -> PPO)"
    )
    init_log_std: float | None = setting(
        None, "with init_from: the Gaussian head's starting log-std (imitation never trains it; null: the source's)"
    )

    def check(self, path: str) -> None:
        if self.init_log_std is not None and self.init_from is None:
            raise ConfigError(f"{path}.init_log_std", "sets the log-std of the policy init_from loads; set init_from")


@dataclass
class ExperimentConfig(Config):
    """A whole experiment: seeds and device, then the task, model, learner and training settings."""

    name: str = setting("run", "the run's name (default run folder runs/NAME-seedS)")
    seed: int = setting(0, "seed of everything random", ge=0, le=2**32 - 1)
    device: str = setting("cpu", "torch device", choices=DEVICES)
    threads: int = setting(1, "torch threads (1 is fastest for small batches on the CPU)", ge=1, le=256)
    task: TaskSpec = setting(TaskSpec(), "the task: name, sizes, graph, options")
    model: ModelSpec = setting(ModelSpec(), "the model: name, options")
    learner: LearnerSpec = setting(LearnerSpec(), "the learner: name, options")
    train: TrainSpec = setting(TrainSpec(), "how long to train; logging, checkpoints, validation")

    @property
    def model_options(self) -> ModelConfig:
        assert self.model.options is not None
        return self.model.options

    @property
    def learner_options(self) -> LearnerConfig:
        assert self.learner.options is not None
        return self.learner.options


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader, with YAML 1.2's floats: `3e-5` and `1e6` are numbers, as they are in
    Python and JSON (YAML 1.1 reads floats only with a dot, `3.0e-5`, and leaves `3e-5` a string)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def load_yaml(text: str) -> Any:
    """The YAML document in `text` (safe: plain data only; `3e-5` is a float)."""
    return yaml.load(text, Loader=_Loader)  # noqa: S506 - _Loader is a SafeLoader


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
        try:
            node[keys[-1]] = load_yaml(raw)
        except yaml.YAMLError:
            raise ConfigError(path, f"the value {raw!r} is not valid YAML") from None
    return nested


def merge(base: Mapping[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    """`base` with `extra` laid over it, mappings merged key by key."""
    out = dict(base)
    for key, value in extra.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def config_from_dict(raw: Any) -> ExperimentConfig:
    """The checked `ExperimentConfig` of a raw mapping (a YAML file with its overrides merged)."""
    if not isinstance(raw, Mapping):
        raise ConfigError("config", f"must be a mapping of sections, got {type(raw).__name__}")
    raw = dict(raw)
    top = {k: raw.pop(k) for k in ("name", "seed", "device", "threads") if k in raw}
    sections = ("task", "model", "learner", "train")
    for key in raw:
        if key not in sections:
            allowed = ", ".join(("name", "seed", "device", "threads", *sections))
            raise ConfigError(key, f"unknown key; allowed: {allowed}")
    learner = _component(LEARNERS, raw.get("learner"), "learner", default="dqn")
    network = learner.options.network  # type: ignore[union-attr]
    model = _component(MODELS, raw.get("model"), "model", default=DEFAULT_MODEL[network])
    task = task_spec(raw.get("task"), "task")
    train = parse_config(TrainSpec, raw.get("train"), "train")
    config = parse_config(
        ExperimentConfig,
        {**top, "task": task, "model": ModelSpec(model.name, model.options), "learner": learner, "train": train},
        "",
    )
    check_combination(config)
    return config


def _component(registry: Registry[Any], raw: Any, path: str, default: str) -> Any:
    """`{name, options}` of `path` -> a spec whose options are the named entry's config instance."""
    if raw is None:
        raw = {}
    if not isinstance(raw, Mapping):
        raise ConfigError(path, f"expected a mapping with name and options, got {raw!r}")
    for key in raw:
        if key not in ("name", "options"):
            raise ConfigError(f"{path}.{key}", "unknown key; allowed: name, options")
    name = raw.get("name", default)
    config_class = registry.get(name, field=f"{path}.name")
    options = parse_config(config_class, raw.get("options"), f"{path}.options")
    return LearnerSpec(name, options) if registry is LEARNERS else ModelSpec(name, options)


def check_combination(config: ExperimentConfig) -> None:
    """The learner, the model and the task must fit together; the learner's expert must exist."""
    from swarmgnn.experts import EXPERTS

    learner, model = config.learner_options, config.model_options
    if model.network != learner.network:
        fitting = [n for n in MODELS.names() if MODELS.get(n).network == learner.network]
        raise ConfigError(
            "model.name",
            f"learner {config.learner.name} trains {learner.network} models; allowed: {', '.join(fitting)}",
        )
    action_type = config.task.options.action_type
    if action_type not in model.action_types:
        fitting = [n for n in MODELS.names() if action_type in MODELS.get(n).action_types]
        raise ConfigError(
            "model.name", f"task {config.task.name} has {action_type} actions; allowed: {', '.join(fitting)}"
        )
    for field in learner.expert_fields:
        expert = getattr(learner, field)
        if expert is not None and expert not in EXPERTS:
            raise ConfigError(
                f"learner.options.{field}", f"unknown expert {expert!r}; allowed: {', '.join(EXPERTS.names())}"
            )
    if learner.needs_expert and learner.expert_name() is None:
        raise ConfigError(
            f"learner.options.{learner.expert_fields[0]}",
            f"learner {config.learner.name} needs an expert; allowed: {', '.join(EXPERTS.names())}",
        )


def read_yaml(path: Path, field: str) -> Any:
    """The YAML document in `path`; a missing or unreadable file is a one-line `ConfigError` naming `field`."""
    if not path.is_file():
        raise ConfigError(field, f"no such file {str(path)!r}")
    try:
        return load_yaml(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError, OSError) as err:
        raise ConfigError(field, f"{path} is not readable YAML ({str(err).splitlines()[0]})") from None


def load_config(path: str | Path, overrides: list[str] | None = None) -> ExperimentConfig:
    """The config in YAML file `path` with `key.path=value` overrides."""
    raw = read_yaml(Path(path), "--config")
    if raw is None:
        raw = {}
    if not isinstance(raw, Mapping):
        raise ConfigError("--config", f"{path} must hold a mapping of sections, got a {type(raw).__name__}")
    return config_from_dict(merge(raw, parse_overrides(overrides or [])))
