"""A training run, step by step: build, resume, iterate, validate, log a row, checkpoint.

`Run.train()` is the whole loop and reads top to bottom; every step it calls is one method. The
run writes its folder as `swarmgnn.experiment.layout` lays it out.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
import yaml
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from torch import nn

from swarmgnn.core.env import TeamEnv
from swarmgnn.core.errors import ConfigError, RunError
from swarmgnn.core.learner import IterationStats, Learner
from swarmgnn.core.seeding import rng_state, seed_everything, set_rng_state
from swarmgnn.experiment.build import build_learner, build_policy_net, build_task, model_meta, resolve_device
from swarmgnn.experiment.checkpoint import check_compatible, load_checkpoint, save_checkpoint, versions
from swarmgnn.experiment.config import ExperimentConfig, config_from_dict, load_yaml
from swarmgnn.experiment.evaluate import policy_weights, run_episodes, trained_policy
from swarmgnn.experiment.files import write_atomic
from swarmgnn.experiment.layout import CHECKPOINT, RunLayout
from swarmgnn.experiment.metrics import MetricsLogger

VALIDATION_SEED_OFFSET = 1_000_000  # validation episodes never share seeds with `swarmgnn eval`'s
NAN = float("nan")


def load_run_config(run_dir: Path) -> ExperimentConfig:
    """The config a run folder was trained with (its `config.yaml`), checked as any config is; a
    missing folder or file, or a config.yaml that is not a readable YAML mapping, is one `RunError`."""
    path = RunLayout(run_dir).config
    if not run_dir.is_dir():
        raise RunError(f"run: no such run folder {str(run_dir)!r}")
    if not path.is_file():
        raise RunError(f"run: {str(run_dir)!r} has no config.yaml (not a swarmgnn run folder)")
    try:
        raw = load_yaml(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError, OSError) as err:
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise RunError(f"run: {str(path)!r} is not readable YAML ({reason})") from None
    if not isinstance(raw, dict):
        raise RunError(f"run: {str(path)!r} must hold a mapping of sections, got {type(raw).__name__}")
    return config_from_dict(raw)


CRITIC_PREFIXES = ("critic_backbone.", "value_head.")  # the critic's weights in an `ActorCritic`


def init_policy_from(net: nn.Module, source: Path) -> None:
    """Load the acting network's weights from a run folder (its checkpoints/last.pt) or a checkpoint
    file into `net`, so a policy from one learner (BC, DAgger) starts another (PPO). Every actor
    weight must be there with its shape. The critic (`critic_backbone.*`, `value_head.*`) loads as a
    whole when the source holds all of it with the same shapes, and otherwise starts fresh: a PPO
    model with a critic of its own, or another critic mode, starts from a policy whose critic differs."""
    path = source / CHECKPOINT if source.is_dir() else source
    if not path.is_file():
        raise RunError(f"train.init_from: no checkpoint {str(path)!r}")
    weights = policy_weights(load_checkpoint(path)["payload"]["learner"], path)
    target = net.state_dict()

    def is_critic(key: str) -> bool:
        return key.startswith(CRITIC_PREFIXES)

    def matches(key: str) -> bool:
        return key in weights and tuple(weights[key].shape) == tuple(target[key].shape)

    critic = [key for key in target if is_critic(key)]
    keep_critic = all(matches(key) for key in critic) and {k for k in weights if is_critic(k)} == set(critic)
    differ = [key for key in target if not is_critic(key) and not matches(key)]
    differ += [key for key in weights if not is_critic(key) and key not in target]
    if differ:
        raise RunError(
            f"train.init_from: {str(path)!r} holds another network (weights that differ: {', '.join(differ[:3])})"
        )
    chosen = {key: value for key, value in weights.items() if keep_critic or not is_critic(key)}
    net.load_state_dict(chosen, strict=False)


def set_log_std(net: nn.Module, value: float) -> None:
    """Set the state-independent log-std of the policy's Gaussian head(s) to `value`: the exploration
    a PPO run starts with from an imitated policy, whose log-std the imitation loss never moved."""
    params = [param for name, param in net.named_parameters() if name.split(".")[-1] == "log_std"]
    if not params:
        raise ConfigError("train.init_log_std", "the policy has no state-independent Gaussian log-std; allowed: null")
    with torch.no_grad():
        for param in params:
            param.fill_(value)


def metrics_columns(metric_names: tuple[str, ...], log_keys: tuple[str, ...]) -> list[str]:
    """The columns of a run's metrics.csv, for a task with `metric_names` and a learner with `log_keys`."""
    columns = ["transitions", "episodes", "updates", "episode_return", "loss", "epsilon", "env_steps_per_s"]
    columns += ["wall_time", "validation_return"] + [f"metric/{m}" for m in metric_names] + list(log_keys)
    return columns + [f"validation/{m}" for m in metric_names]  # the task's metrics on the greedy episodes


@dataclass
class Validation:
    """Means over one greedy episode in each validation environment."""

    episode_return: float
    metrics: dict[str, float]  # by task metric name (without the `metric/` prefix)

    def state_dict(self) -> dict[str, Any]:
        """`episode_return []` and `metrics {name: []}` as float64 tensors (exact)."""
        return {
            "episode_return": _exact(self.episode_return),
            "metrics": {k: _exact(v) for k, v in self.metrics.items()},
        }

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> Validation:
        return cls(float(state["episode_return"]), {k: float(v) for k, v in state["metrics"].items()})


def validate_policy(net: nn.Module, env: TeamEnv, seed: int) -> Validation:
    """One greedy episode of `net` in each of `env`'s B environments: the mean team return and the
    mean of every task metric."""
    net.eval()
    values = run_episodes(env, trained_policy(net), seed=seed)
    net.train()
    metrics = {key.removeprefix("metric/"): _mean(v) for key, v in values.items() if key.startswith("metric/")}
    return Validation(episode_return=_mean(values["episode_return"]), metrics=metrics)


class RowStats:
    """The learner's `IterationStats` since the last metrics row, to be averaged into the next.

    Holds, as plain floats: the returns and task metrics of the episodes that ended, the
    iterations' losses, the values of the learner's `log_keys`, and the latest epsilon.
    """

    def __init__(self, metric_names: tuple[str, ...], log_keys: tuple[str, ...]) -> None:
        self.metric_names = metric_names
        self.log_keys = log_keys
        self.epsilon = NAN  # the latest iteration's (NaN for learners that do not explore by epsilon)
        self.clear()

    def clear(self) -> None:
        self.returns: list[float] = []
        self.metrics: dict[str, list[float]] = {name: [] for name in self.metric_names}
        self.losses: list[float] = []
        self.values: dict[str, list[float]] = {key: [] for key in self.log_keys}

    def add(self, stats: IterationStats) -> int:
        """Take in one iteration's stats; returns how many episodes ended in it."""
        self.epsilon = NAN if stats.epsilon is None else float(stats.epsilon)
        if stats.loss is not None:
            self.losses.append(float(stats.loss))
        for key in self.log_keys:
            if key in stats.values:
                self.values[key].append(float(stats.values[key]))
        if stats.episodes is None:
            return 0
        returns = stats.episodes["episode_return"]  # [n_finished]
        self.returns.extend(returns.float().tolist())
        for name in self.metric_names:
            if f"metric/{name}" in stats.episodes:
                self.metrics[name].extend(stats.episodes[f"metric/{name}"].float().tolist())
        return int(returns.numel())

    def state_dict(self) -> dict[str, Any]:
        """What the next row will average, as float64 tensors (exact): `returns [n]`, `metrics
        {name: [n]}`, `losses [m]`, `values {key: [k]}`, `epsilon []`."""
        return {
            "returns": _exact(self.returns),
            "metrics": {name: _exact(v) for name, v in self.metrics.items()},
            "losses": _exact(self.losses),
            "values": {key: _exact(v) for key, v in self.values.items()},
            "epsilon": _exact(self.epsilon),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.clear()
        self.returns = state["returns"].tolist()
        self.losses = state["losses"].tolist()
        self.epsilon = float(state["epsilon"])
        for name in self.metric_names:
            if name in state["metrics"]:
                self.metrics[name] = state["metrics"][name].tolist()
        for key in self.log_keys:
            if key in state["values"]:
                self.values[key] = state["values"][key].tolist()

    def means(self) -> dict[str, float]:
        """The row's `episode_return`, `loss`, `epsilon` (the latest), `metric/NAME` and log-key
        columns: each the mean since the last `clear`, NaN where nothing came."""
        row = {"episode_return": _mean(self.returns), "loss": _mean(self.losses), "epsilon": self.epsilon}
        row.update({f"metric/{name}": _mean(values) for name, values in self.metrics.items()})
        row.update({key: _mean(values) for key, values in self.values.items()})
        return row


class Run:
    """One training run of `config` into the folder `run_dir`.

    `train()` builds the task, network and learner; a fresh run loads `train.init_from`, starts
    the learner and writes a checkpoint at once (so a run killed at any point after that can
    resume), a resumed run restores the last checkpoint instead. It then iterates the learner
    until `train.total_transitions`, validating, logging a metrics row and checkpointing every so
    many transitions, and writes a final checkpoint and the train summary.

    A checkpoint holds all that decides what comes next: the learner's complete state, the
    training env's state, every global random stream, the run's pending row (`RowStats`), the
    latest validation not yet logged, the marks of the periodic steps, the episode count and
    the best validation. A resumed run continues exactly: its metrics rows (but the timing
    columns) and weights are those of the run that was never interrupted.
    """

    # set by build()
    device: str
    env: TeamEnv
    net: nn.Module
    learner: Learner
    meta: dict[str, Any]  # what every checkpoint records to rebuild (and to check) the model
    # set by start() or resume()
    row: RowStats
    logger: MetricsLogger
    validation_env: TeamEnv | None
    started: float  # perf_counter() when this session's loop started
    started_transitions: int  # the learner's transitions then
    last_validation: int  # the learner's transitions at the latest validation, row and checkpoint
    last_row: int
    last_checkpoint: int
    row_clock: float  # perf_counter() and transitions when the current row started
    row_transitions: int

    def __init__(
        self,
        config: ExperimentConfig,
        run_dir: Path,
        show_progress: bool = True,
        on_row: Callable[[dict[str, float]], None] | None = None,
    ) -> None:
        self.config = config
        self.layout = RunLayout(run_dir)
        self.show_progress = show_progress
        self.on_row = on_row  # called with each metrics row once it is written (a sweep reports it to Ray Tune)
        self.resumed = False
        self.episodes = 0  # finished training episodes, over all sessions of the run
        self.best_validation = float("-inf")  # the best validation return so far (kept in best.pt)
        self.wall_before = 0.0  # wall time of the sessions before this one (a resumed run continues the clock)
        self.validation: Validation | None = None  # the latest validation, logged once with the next row

    # --- the loop ---------------------------------------------------------------------------

    def train(self, resume: bool = False) -> dict[str, Any]:
        """Train to `train.total_transitions`; with `resume`, continue from the last checkpoint.
        Returns the train summary (transitions, episodes, wall time)."""
        self.build()
        self.remove_stale_temporaries()
        if resume:
            self.resume()
            self.write_config()
        else:
            if self.config.train.init_from:
                init_policy_from(self.learner.policy_net, Path(self.config.train.init_from))
                if self.config.train.init_log_std is not None:
                    set_log_std(self.learner.policy_net, self.config.train.init_log_std)
            self.start()
            self.write_config()
            self.checkpoint()
        total = self.config.train.total_transitions
        plain = self.show_progress and not sys.stdout.isatty()  # a log file gets one line per row, not a bar
        with self._progress_bar(enabled=self.show_progress and not plain) as bar:
            task = bar.add_task(self.config.name, total=total, completed=self.learner.transitions, ret="-")
            while self.learner.transitions < total:
                self.iterate()
                if self.validation_due():
                    self.validate()
                if self.row_due():
                    row = self.log_row()
                    if not math.isnan(row["episode_return"]):
                        bar.update(task, ret=f"{row['episode_return']:.1f}")
                    if plain:
                        print(self.progress_line(row), flush=True)
                if self.checkpoint_due():
                    self.checkpoint()
                bar.update(task, completed=self.learner.transitions)
        self.checkpoint()
        return self.finish()

    # --- the steps --------------------------------------------------------------------------

    def build(self) -> None:
        """Seed everything, and build the task, the network, the learner and the checkpoint
        metadata. Writes nothing (`write_config` does, once the run is known to go ahead)."""
        config = self.config
        self.device = resolve_device(config.device)
        torch.set_num_threads(config.threads)
        seed_everything(config.seed)
        self.env = build_task(config.task, seed=config.seed, device=self.device)
        self.net = build_policy_net(config, self.env)
        self.learner = build_learner(config, self.env, self.net)
        if not isinstance(self.learner, Learner):
            raise RunError(f"learner: {type(self.learner).__name__} does not satisfy the Learner protocol")
        self.meta = {**model_meta(config, self.env), "config": config.to_dict(), "versions": versions()}

    def remove_stale_temporaries(self) -> None:
        """Delete the temporary files an atomic write of a killed session left in the run folder
        (`.NAME.PID.tmp` beside config.yaml, metrics.csv, the checkpoints and the summary)."""
        layout = self.layout
        for target in (
            layout.config,
            layout.metrics,
            layout.train_summary,
            layout.last_checkpoint,
            layout.best_checkpoint,
        ):
            for path in target.parent.glob(f".{target.name}.*.tmp") if target.parent.is_dir() else ():
                path.unlink(missing_ok=True)

    def write_config(self) -> None:
        """Write the run's config into its folder (atomically)."""
        self.layout.root.mkdir(parents=True, exist_ok=True)
        write_atomic(self.layout.config, yaml.safe_dump(self.config.to_dict(), sort_keys=False))

    def start(self) -> None:
        """A fresh run: start the learner's episodes, open the metrics, build the validation
        environments and start the clocks and the periodic steps' marks at the learner's transitions."""
        self.learner.start(self.config.seed)
        self._open(keep_until=None)
        self.last_validation = self.last_row = self.last_checkpoint = self.learner.transitions

    def resume(self) -> None:
        """Continue from the last checkpoint: once it is found to fit this run, open the metrics
        (dropping rows logged after it), build the validation environments, then restore the
        learner's state, the env's, every random stream, the pending row and validation, the
        periodic steps' marks, and the run's episode count, clock and best validation."""
        path = self.layout.last_checkpoint
        data = load_checkpoint(path)
        check_compatible(data["meta"], self.meta, path)
        payload, progress = data["payload"], data["meta"]["progress"]
        transitions = int(progress["transitions"])
        # Built before the random streams are restored, so that whatever building draws is overwritten.
        self._open(keep_until=transitions)
        self.learner.load_state_dict(payload["learner"])
        self.episodes = int(progress["episodes"])
        self.wall_before = float(progress["wall_time"])
        self.best_validation = float(progress.get("best_validation", float("-inf")))
        self.resumed = True
        if "env" in payload and "run" in payload:
            self.env.set_state(payload["env"])
            set_rng_state(payload["rng"])
            state = payload["run"]
            self.row.load_state_dict(state["row"])
            self.validation = Validation.from_state(state["validation"]) if "validation" in state else None
            self.last_row, self.last_validation = int(state["last_row"]), int(state["last_validation"])
            self.last_checkpoint = int(state["last_checkpoint"])
        else:  # a checkpoint of a version that saved no env state: fresh episodes, seeded by progress
            set_rng_state(payload["rng"])
            self.learner.start(self.config.seed + transitions)
            self.last_validation = self.last_row = self.last_checkpoint = transitions
        self.started_transitions = self.row_transitions = self.learner.transitions

    def _open(self, keep_until: int | None) -> None:
        """The row accumulator, the metrics (keeping the rows up to `keep_until` transitions when
        resuming), the validation environments and this session's clocks."""
        config, learner = self.config, self.learner
        self.row = RowStats(tuple(self.env.metric_names), tuple(learner.log_keys))
        columns = metrics_columns(self.row.metric_names, self.row.log_keys)
        self.logger = MetricsLogger(self.layout.root, columns, keep_until=keep_until)
        self.validation_env = None
        if config.train.validate_every:
            # Each validation resets it with its own seed, so its state between validations never matters.
            self.validation_env = build_task(
                config.task, seed=config.seed, device=self.device, num_envs=config.train.validate_episodes
            )
        self.started = self.row_clock = time.perf_counter()
        self.started_transitions = self.row_transitions = learner.transitions

    def iterate(self) -> IterationStats:
        """One learner iteration; its stats go into the next metrics row."""
        stats = self.learner.iterate()
        self.episodes += self.row.add(stats)
        return stats

    def validate(self) -> Validation:
        """Greedy episodes of the policy on the validation environments; a new best return is
        checkpointed to best.pt."""
        assert self.validation_env is not None, "validation is off (train.validate_every: 0)"
        net, seed = self.learner.policy_net, self.config.seed + VALIDATION_SEED_OFFSET
        self.validation = validate_policy(net, self.validation_env, seed)
        self.last_validation = self.learner.transitions
        if self.validation.episode_return > self.best_validation:
            self.best_validation = self.validation.episode_return
            self.checkpoint(best=True)
        return self.validation

    def log_row(self) -> dict[str, float]:
        """Write one metrics row (the means since the last row, the latest validation) and
        start the next."""
        now, transitions = time.perf_counter(), self.learner.transitions
        validation = self.validation or Validation(NAN, {})
        row = {
            "transitions": transitions,
            "episodes": self.episodes,
            "updates": self.learner.updates,
            **self.row.means(),
            "env_steps_per_s": (transitions - self.row_transitions) / max(now - self.row_clock, 1e-9),
            "wall_time": self.wall_time(),
            "validation_return": validation.episode_return,
            **{f"validation/{m}": validation.metrics.get(m, NAN) for m in self.row.metric_names},
        }
        self.logger.log(row)
        if self.on_row is not None:
            self.on_row(row)
        self.row.clear()
        self.validation = None
        self.last_row, self.row_clock, self.row_transitions = transitions, now, transitions
        return row

    def checkpoint(self, best: bool = False) -> None:
        """Save the learner's state, the env's, the random streams and the run's progress and
        pending row to last.pt (or, with `best`, to best.pt). Draws no random numbers."""
        transitions = self.learner.transitions
        progress = {
            "transitions": transitions,
            "episodes": self.episodes,
            "wall_time": self.wall_time(),
            "best_validation": self.best_validation,
        }
        run_state: dict[str, Any] = {
            "row": self.row.state_dict(),
            "last_row": self.last_row,
            "last_validation": self.last_validation,
            "last_checkpoint": self.last_checkpoint if best else transitions,
        }
        if self.validation is not None:
            run_state["validation"] = self.validation.state_dict()
        payload = {
            "learner": self.learner.state_dict(),
            "env": self.env.get_state(),
            "rng": rng_state(),
            "run": run_state,
        }
        path = self.layout.best_checkpoint if best else self.layout.last_checkpoint
        save_checkpoint(path, {**self.meta, "progress": progress}, payload)
        if not best:
            self.last_checkpoint = transitions

    def finish(self) -> dict[str, Any]:
        """Close the metrics and write the train summary; returns it."""
        self.logger.close()
        summary = {"transitions": self.learner.transitions, "episodes": self.episodes, "wall_time": self.wall_time()}
        write_atomic(self.layout.train_summary, json.dumps(summary, indent=2))
        return summary

    # --- when the periodic steps are due ----------------------------------------------------

    def validation_due(self) -> bool:
        every = self.config.train.validate_every
        return self.validation_env is not None and self.learner.transitions - self.last_validation >= every

    def row_due(self) -> bool:
        transitions, train = self.learner.transitions, self.config.train
        return transitions - self.last_row >= train.log_every or transitions >= train.total_transitions

    def checkpoint_due(self) -> bool:
        return self.learner.transitions - self.last_checkpoint >= self.config.train.checkpoint_every

    def wall_time(self) -> float:
        """Seconds the run has trained, over all its sessions."""
        return self.wall_before + time.perf_counter() - self.started

    # --- progress ---------------------------------------------------------------------------

    def progress_line(self, row: dict[str, float]) -> str:
        """One plain line for a metrics row: transitions of the total, the row's episode return,
        its env-steps/s and the time left at this session's mean rate."""
        total, transitions = self.config.train.total_transitions, int(row["transitions"])
        elapsed = time.perf_counter() - self.started
        rate = (transitions - self.started_transitions) / elapsed if elapsed > 0 else 0.0
        eta = (total - transitions) / rate if rate > 0 else math.inf
        ret = row["episode_return"]
        return (
            f"{self.config.name} {transitions}/{total} ({100 * transitions / total:.0f}%)"
            f"  return {'-' if math.isnan(ret) else f'{ret:.1f}'}"
            f"  {row['env_steps_per_s']:.0f} env-steps/s  ETA {_duration(eta)}"
        )

    def _progress_bar(self, enabled: bool) -> Progress:
        return Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("return {task.fields[ret]}"),
            TimeRemainingColumn(),
            disable=not enabled,
        )


def _mean(values: list[float]) -> float:
    return sum(values) / len(values) if values else NAN


def _exact(values: float | list[float]) -> torch.Tensor:
    """Python floats as a float64 tensor (every value as it is)."""
    return torch.tensor(values, dtype=torch.float64)


def _duration(seconds: float) -> str:
    """`1h 02m`, `3m 05s` or `12s`."""
    if not math.isfinite(seconds):
        return "?"
    seconds = max(0, round(seconds))
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    if hours:
        return f"{hours}h {minutes:02d}m"
    return f"{minutes}m {secs:02d}s" if minutes else f"{secs}s"
