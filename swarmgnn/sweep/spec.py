"""The sweep file, parsed once, and its expansion into trials whose configs are all checked.

    name: dqn_t1_lr_target                        # default: the file's name
    base: ../configs/t1_go_to_position.yaml       # relative to the sweep file, or an inline mapping
    overrides: {train.total_transitions: 40000}   # set in every trial
    grid:                                         # every combination
      learner.options.lr: [1.0e-3, 3.0e-4]
    per_value:                                    # overrides for the trials with one grid value
      learner.options.lr: {1.0e-3: {train.total_transitions: 80000}}
    sample:                                       # `samples` draws, each crossed with the grid
      learner.options.gamma: {uniform: [0.95, 0.999]}
    samples: 4
    seeds: [0, 1, 2]
    metric: validation_return                     # a metrics.csv column (its last logged value ranks),
    mode: max                                     # or eval/normalized_return with an eval: section
    eval: {episodes: 100, agents: [5, 9, 12, 50]} # evaluate each finished trial (sweep/evaluation.py)

`load_sweep` builds and checks every trial's full config (`config_from_dict`) before anything
runs. The sampled values are drawn here from `sample_seed`, not by Ray: a second invocation draws
the same trials, so it finds their run folders.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import random
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarmgnn.algos import BC, DQN, PPO, DAgger
from swarmgnn.core.config import Config, parse_config, setting
from swarmgnn.core.errors import ConfigError
from swarmgnn.experiment.config import ExperimentConfig, config_from_dict, merge, read_yaml
from swarmgnn.experiment.run import metrics_columns
from swarmgnn.sweep.evaluation import SweepEval, check_eval_metric

MODES = ("max", "min")
DISTRIBUTIONS = ("choice", "uniform", "loguniform")
# Columns of metrics.csv that say how fast or how far training went, not how well.
_PROGRESS_COLUMNS = ("transitions", "episodes", "updates", "env_steps_per_s", "wall_time")
_LEARNER_COLUMNS = tuple(dict.fromkeys(k for learner in (DQN, PPO, BC, DAgger) for k in learner.log_keys))
_SWEEP_KEYS = ("seed", "name")  # set by the sweep in every trial (seeds:, the sweep's name)


@dataclass
class SweepSpec(Config):
    """A sweep file: the base config, the values to vary, the seeds, the metric and its direction."""

    name: str | None = setting(None, "the sweep's name (default: the sweep file's name without .yaml)")
    base: str | dict | None = setting(None, "the base config: a YAML path relative to the sweep file, or a mapping")
    overrides: dict = setting({}, "key.path: value, set in every trial")
    grid: dict = setting({}, "key.path: [values]; every combination is a configuration")
    per_value: dict = setting(
        {}, "grid key: {value: {key.path: value}}: overrides for the trials whose grid key has that value"
    )
    sample: dict = setting({}, "key.path: {choice: [values]}, {uniform: [low, high]} or {loguniform: [low, high]}")
    samples: int = setting(1, "draws of the sampled keys, each crossed with the grid", ge=1, le=10_000)
    sample_seed: int = setting(0, "seed of the draws (the same seed draws the same values)", ge=0, le=2**32 - 1)
    seeds: tuple[int, ...] = setting((0,), "the seeds each configuration trains with", ge=0, le=2**32 - 1, min_len=1)
    metric: str = setting(
        "validation_return", "the metrics.csv column to rank by (its last logged value), or eval/KEY (needs eval)"
    )
    mode: str = setting("max", "rank by the largest (max) or the smallest (min) metric", choices=MODES)
    eval: SweepEval | None = setting(None, "evaluate each finished trial: episodes, agents, checkpoint, experts")

    def check(self, path: str) -> None:
        if self.base is None:
            raise ConfigError("base", "is required: a config file (relative to the sweep file) or a mapping")
        if self.name is not None and not _plain_name(self.name):
            raise ConfigError("name", f"{self.name!r} is not a plain name; allowed: letters, digits and _.-")
        if len(set(self.seeds)) != len(self.seeds):
            raise ConfigError("seeds", f"repeats a seed; got {list(self.seeds)}")
        for section in ("overrides", "grid", "sample"):
            for key in getattr(self, section):
                _check_key(f"{section}.{key}", key)
        for key, values in self.grid.items():
            if not isinstance(values, list) or not values:
                raise ConfigError(f"grid.{key}", f"expected a non-empty list of values, got {values!r}")
        for key, dist in self.sample.items():
            _check_distribution(f"sample.{key}", dist)
        for key, by_value in self.per_value.items():
            _check_per_value(key, by_value, self)
        for key in self.grid.keys() & self.sample.keys():
            raise ConfigError(f"sample.{key}", "is in grid too; allowed: each key in one of grid and sample")
        for key in (self.grid.keys() | self.sample.keys()) & self.overrides.keys():
            raise ConfigError(f"overrides.{key}", "is varied too (grid or sample); allowed: a key fixed or varied")
        if not check_eval_metric(self.metric, self.eval):
            _check_metric(self.metric)

    @property
    def ranks_by_eval(self) -> bool:
        return check_eval_metric(self.metric, self.eval)


@dataclass(frozen=True)
class Trial:
    """One run of the sweep: a configuration (`config_id`, its `varied` values) trained with one seed."""

    config_id: str
    varied: dict[str, Any]  # key path -> value, in the sweep file's order
    seed: int
    config: ExperimentConfig
    run_dir: Path

    @property
    def name(self) -> str:
        return f"{self.config_id}-seed{self.seed}"

    def to_dict(self) -> dict[str, Any]:
        """The trial as sweep.json lists it (without its outcome)."""
        return {
            "trial": self.name,
            "config_id": self.config_id,
            "varied": self.varied,
            "seed": self.seed,
            "run_dir": str(self.run_dir),
        }


@dataclass(frozen=True)
class Sweep:
    """A parsed sweep file and its trials, every one's config checked."""

    spec: SweepSpec
    name: str
    folder: Path
    trials: list[Trial]

    @property
    def varied_keys(self) -> list[str]:
        return [*self.spec.grid, *self.spec.sample]

    @property
    def curve_metric(self) -> str:
        """The metrics.csv column the trials report while they train and the curves show: the
        ranking metric, or for an evaluation metric the validation return (the episode return
        where a trial does not validate)."""
        if not self.spec.ranks_by_eval:
            return self.spec.metric
        validating = all(t.config.train.validate_every > 0 for t in self.trials)
        return "validation_return" if validating else "episode_return"


def load_sweep(path: Path, out: Path | None = None) -> Sweep:
    """Parse the sweep file `path` and build every trial's config (into `out`, default
    runs/sweeps/NAME/); any problem is one `ConfigError` naming the sweep file's key. Writes nothing."""
    if path.is_dir():
        raise ConfigError("sweep", f"{str(path)!r} is a folder; allowed: a sweep YAML file (see sweeps/)")
    raw = read_yaml(path, "sweep")
    if not isinstance(raw, Mapping):
        raise ConfigError("sweep", f"{path} must hold a mapping (base, grid, seeds, metric, ...)")
    spec = parse_config(SweepSpec, raw, "")
    name = spec.name or path.stem
    if not _plain_name(name):
        raise ConfigError("name", f"{name!r} (the file's name) is not a plain name; give name: in the sweep file")
    folder = out if out is not None else Path("runs") / "sweeps" / name
    base = _base(spec, path)
    trials = []
    for varied in expand(spec):
        config_id = _config_id(varied)
        for seed in spec.seeds:
            values = {
                **spec.overrides,
                **_per_value(spec, varied),
                **varied,
                "name": f"{name}-{config_id}",
                "seed": seed,
            }
            config = _trial_config(base, values, spec)
            trials.append(Trial(config_id, varied, seed, config, folder / "trials" / f"{config_id}-seed{seed}"))
    return Sweep(spec, name, folder, trials)


def expand(spec: SweepSpec) -> list[dict[str, Any]]:
    """The configurations' varied values: every grid combination for each of `samples` draws
    (one configuration of the grid when nothing is sampled)."""
    rng = random.Random(spec.sample_seed)
    draws = [{key: _draw(rng, dist) for key, dist in spec.sample.items()} for _ in range(spec.samples)]
    if not spec.sample:
        draws = [{}]
    combos = [dict(zip(spec.grid, values, strict=True)) for values in itertools.product(*spec.grid.values())]
    configs = [{**combo, **draw} for draw in draws for combo in combos]
    unique = {_config_id(c): c for c in configs}  # a draw can repeat a choice
    return list(unique.values())


def _per_value(spec: SweepSpec, varied: Mapping[str, Any]) -> dict[str, Any]:
    """The `per_value` overrides of a configuration: those listed under its value of each grid key.
    They are not part of its id, so a per-value budget can grow and the trials resume."""
    values: dict[str, Any] = {}
    for key, by_value in spec.per_value.items():
        for value, overrides in by_value.items():
            if value == varied[key]:
                values.update(overrides)
    return values


def _draw(rng: random.Random, dist: Mapping[str, Any]) -> Any:
    kind, args = next(iter(dist.items()))
    if kind == "choice":
        return args[rng.randrange(len(args))]
    if kind == "uniform":
        return rng.uniform(args[0], args[1])
    return math.exp(rng.uniform(math.log(args[0]), math.log(args[1])))


def _config_id(varied: Mapping[str, Any]) -> str:
    """8 hex digits naming the varied values (the same values, the same id, in any invocation)."""
    text = json.dumps(varied, sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:8]


def _base(spec: SweepSpec, path: Path) -> dict[str, Any]:
    if isinstance(spec.base, dict):
        return spec.base
    assert isinstance(spec.base, str)
    base_path = path.parent / spec.base
    raw = read_yaml(base_path, "base")
    if raw is None:
        raw = {}
    if not isinstance(raw, Mapping):
        raise ConfigError("base", f"{base_path} must hold a mapping of sections, got a {type(raw).__name__}")
    return dict(raw)


def _trial_config(base: dict[str, Any], values: dict[str, Any], spec: SweepSpec) -> ExperimentConfig:
    """The checked config of one trial; an error names the sweep file's key it comes from."""
    nested: dict[str, Any] = {}
    for key, value in values.items():
        nested = merge(nested, _nest(key, value))
    try:
        config = config_from_dict(merge(base, nested))
    except ConfigError as err:
        message = str(err)[len(err.field) + 2 :]
        varied = {k: v for k, v in values.items() if k not in _SWEEP_KEYS}
        raise ConfigError(_source(err.field, spec), f"{message} (in the trial {_shown(varied)})") from None
    if spec.metric.startswith("validation") and config.train.validate_every == 0:
        raise ConfigError(
            "metric", f"{spec.metric} needs validation; allowed: train.validate_every > 0 (in base or overrides)"
        )
    return config


def _source(field: str, spec: SweepSpec) -> str:
    """The sweep file's key that a config error at `field` comes from."""
    for section in ("grid", "sample", "overrides"):
        for key in getattr(spec, section):
            if field == key or field.startswith(f"{key}.") or key.startswith(f"{field}."):
                return f"{section}.{key}"
    for grid_key, by_value in spec.per_value.items():
        for value, overrides in by_value.items():
            for key in overrides:
                if field == key or field.startswith(f"{key}.") or key.startswith(f"{field}."):
                    return f"per_value.{grid_key}.{value}.{key}"
    return f"base.{field}"


def _nest(key: str, value: Any) -> dict[str, Any]:
    *parents, last = key.split(".")
    nested: dict[str, Any] = {last: value}
    for parent in reversed(parents):
        nested = {parent: nested}
    return nested


def _shown(values: Mapping[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in values.items()) or "of the base config"


def _plain_name(name: str) -> bool:
    return bool(name) and name[0].isalnum() and all(c.isalnum() or c in "_.-" for c in name)


def _check_key(field: str, key: Any) -> None:
    if not isinstance(key, str) or not key or any(not part for part in key.split(".")):
        raise ConfigError(field, "expected a dotted key path such as learner.options.lr")
    if key in _SWEEP_KEYS:
        raise ConfigError(field, "is set by the sweep; allowed: seeds: [...] for the seeds, name: for the name")


def _check_per_value(key: str, by_value: Any, spec: SweepSpec) -> None:
    field = f"per_value.{key}"
    if key not in spec.grid:
        allowed = ", ".join(spec.grid) or "none (the grid is empty)"
        raise ConfigError(field, f"is not a grid key; allowed: {allowed}")
    if not isinstance(by_value, Mapping):
        raise ConfigError(field, f"expected a mapping of grid values to overrides, got {by_value!r}")
    varied = spec.grid.keys() | spec.sample.keys()
    for value, overrides in by_value.items():
        if value not in spec.grid[key]:
            raise ConfigError(f"{field}.{value}", f"is not one of the grid's values {spec.grid[key]}")
        if not isinstance(overrides, Mapping):
            raise ConfigError(f"{field}.{value}", f"expected a mapping of key.path: value, got {overrides!r}")
        for inner in overrides:
            _check_key(f"{field}.{value}.{inner}", inner)
            if inner in varied:
                raise ConfigError(f"{field}.{value}.{inner}", "is varied (grid or sample); allowed: a key not varied")


def _check_distribution(field: str, dist: Any) -> None:
    if not isinstance(dist, Mapping) or len(dist) != 1 or next(iter(dist)) not in DISTRIBUTIONS:
        raise ConfigError(
            field,
            f"expected {{choice: [values]}}, {{uniform: [low, high]}} or {{loguniform: [low, high]}}; got {dist!r}",
        )
    kind, args = next(iter(dist.items()))
    if kind == "choice":
        if not isinstance(args, list) or not args:
            raise ConfigError(f"{field}.choice", f"expected a non-empty list of values, got {args!r}")
        return
    numbers = isinstance(args, list) and len(args) == 2
    numbers = numbers and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in args)
    if not numbers or not all(math.isfinite(v) for v in args) or not args[0] < args[1]:
        raise ConfigError(f"{field}.{kind}", f"expected [low, high] with low < high, got {args!r}")
    if kind == "loguniform" and args[0] <= 0:
        raise ConfigError(f"{field}.{kind}", f"needs low > 0, got {args!r}")


def _check_metric(metric: str) -> None:
    """A column of every run's metrics.csv, a learner's column, or a task metric (`metric/NAME`,
    `validation/NAME`: the trial checks the name once its task is built)."""
    columns = [c for c in metrics_columns((), ()) if c not in _PROGRESS_COLUMNS]
    known = (*columns, *_LEARNER_COLUMNS)
    if metric in known or metric.startswith(("metric/", "validation/")):
        return
    allowed = ", ".join(known) + ", metric/NAME, validation/NAME (the task's metrics)"
    raise ConfigError("metric", f"unknown column {metric!r}; allowed: {allowed}")
