"""A training run, step by step: build, resume, iterate, validate, log a row, checkpoint.

`Run.train()` is the whole loop and reads top to bottom; every step it calls is one method. The
run writes its folder as `swarmgnn.experiment.layout` lays it out.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
import yaml
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from torch import nn

from swarmgnn.core.env import TeamEnv
from swarmgnn.core.errors import RunError
from swarmgnn.core.learner import IterationStats, Learner
from swarmgnn.core.seeding import rng_state, seed_everything, set_rng_state
from swarmgnn.experiment.build import build_learner, build_policy_net, build_task, model_meta, resolve_device
from swarmgnn.experiment.checkpoint import check_compatible, load_checkpoint, save_checkpoint, versions
from swarmgnn.experiment.config import ExperimentConfig, config_from_dict
from swarmgnn.experiment.evaluate import greedy_policy, policy_weights, run_episodes
from swarmgnn.experiment.layout import CHECKPOINT, RunLayout
from swarmgnn.experiment.metrics import MetricsLogger

VALIDATION_SEED_OFFSET = 1_000_000  # validation episodes never share seeds with `swarmgnn eval`'s
NAN = float("nan")


def load_run_config(run_dir: Path) -> ExperimentConfig:
    """The config a run folder was trained with (its `config.yaml`)."""
    path = RunLayout(run_dir).config
    if not run_dir.is_dir():
        raise RunError(f"run: no such run folder {str(run_dir)!r}")
    if not path.is_file():
        raise RunError(f"run: {str(run_dir)!r} has no config.yaml (not a swarmgnn run folder)")
    return config_from_dict(yaml.safe_load(path.read_text()))


def init_policy_from(net: nn.Module, source: Path) -> None:
    """Load the acting network's weights from a run folder (its checkpoints/last.pt) or a checkpoint
    file into `net`, so a policy from one learner (BC, DAgger) starts another (PPO); shapes must match."""
    path = source / CHECKPOINT if source.is_dir() else source
    if not path.is_file():
        raise RunError(f"train.init_from: no checkpoint {str(path)!r}")
    try:
        net.load_state_dict(policy_weights(load_checkpoint(path)["payload"]["learner"], path))
    except RuntimeError as err:
        raise RunError(f"train.init_from: {str(path)!r} holds another network ({str(err).splitlines()[0]})") from None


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


def validate_policy(net: nn.Module, env: TeamEnv, seed: int) -> Validation:
    """One greedy episode of `net` in each of `env`'s B environments: the mean team return and the
    mean of every task metric."""
    net.eval()
    values = run_episodes(env, greedy_policy(net), seed=seed)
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

    def means(self) -> dict[str, float]:
        """The row's `episode_return`, `loss`, `epsilon` (the latest), `metric/NAME` and log-key
        columns: each the mean since the last `clear`, NaN where nothing came."""
        row = {"episode_return": _mean(self.returns), "loss": _mean(self.losses), "epsilon": self.epsilon}
        row.update({f"metric/{name}": _mean(values) for name, values in self.metrics.items()})
        row.update({key: _mean(values) for key, values in self.values.items()})
        return row


class Run:
    """One training run of `config` into the folder `run_dir`.

    `train()` builds the task, network and learner, restores the last checkpoint when resuming
    (else loads `train.init_from`), starts the learner, then iterates it until
    `train.total_transitions`, validating, logging a metrics row and checkpointing every so many
    transitions, and writes a final checkpoint and the train summary.
    """

    # set by build()
    device: str
    env: TeamEnv
    net: nn.Module
    learner: Learner
    meta: dict[str, Any]  # what every checkpoint records to rebuild (and to check) the model
    # set by start()
    row: RowStats
    logger: MetricsLogger
    validation_env: TeamEnv | None
    started: float  # perf_counter() when this session's loop started
    last_validation: int  # the learner's transitions at the latest validation, row and checkpoint
    last_row: int
    last_checkpoint: int
    row_clock: float  # perf_counter() and transitions when the current row started
    row_transitions: int

    def __init__(self, config: ExperimentConfig, run_dir: Path, show_progress: bool = True) -> None:
        self.config = config
        self.layout = RunLayout(run_dir)
        self.show_progress = show_progress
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
        if resume:
            self.resume()
        elif self.config.train.init_from:
            init_policy_from(self.learner.policy_net, Path(self.config.train.init_from))
        self.start()
        total = self.config.train.total_transitions
        with self._progress_bar() as bar:
            task = bar.add_task(self.config.name, total=total, completed=self.learner.transitions, ret="-")
            while self.learner.transitions < total:
                self.iterate()
                if self.validation_due():
                    self.validate()
                if self.row_due():
                    row = self.log_row()
                    if not math.isnan(row["episode_return"]):
                        bar.update(task, ret=f"{row['episode_return']:.1f}")
                if self.checkpoint_due():
                    self.checkpoint()
                bar.update(task, completed=self.learner.transitions)
        self.checkpoint()
        return self.finish()

    # --- the steps --------------------------------------------------------------------------

    def build(self) -> None:
        """Write the config into the run folder, seed everything, and build the task, the
        network, the learner and the checkpoint metadata."""
        config = self.config
        self.device = resolve_device(config.device)
        torch.set_num_threads(config.threads)
        self.layout.root.mkdir(parents=True, exist_ok=True)
        self.layout.config.write_text(yaml.safe_dump(config.to_dict(), sort_keys=False))
        seed_everything(config.seed)
        self.env = build_task(config.task, seed=config.seed, device=self.device)
        self.net = build_policy_net(config, self.env)
        self.learner = build_learner(config, self.env, self.net)
        if not isinstance(self.learner, Learner):
            raise RunError(f"learner: {type(self.learner).__name__} does not satisfy the Learner protocol")
        self.meta = {**model_meta(config, self.env), "config": config.to_dict(), "versions": versions()}

    def resume(self) -> None:
        """Restore the last checkpoint: the learner's state (weights, optimizer, buffers, its
        counters), the random streams, and the run's episode count, clock and best validation."""
        path = self.layout.last_checkpoint
        data = load_checkpoint(path)
        check_compatible(data["meta"], self.meta, path)
        self.learner.load_state_dict(data["payload"]["learner"])
        set_rng_state(data["payload"]["rng"])
        progress = data["meta"]["progress"]
        self.episodes = int(progress["episodes"])
        self.wall_before = float(progress["wall_time"])
        self.best_validation = float(progress.get("best_validation", float("-inf")))
        self.resumed = True

    def start(self) -> None:
        """Start the learner's episodes, open the metrics, build the validation environments
        and start the clocks and the periodic steps' marks at the learner's transitions."""
        config, learner = self.config, self.learner
        # A resumed run starts fresh episodes, seeded by how far it got.
        learner.start(config.seed + learner.transitions)
        self.row = RowStats(tuple(self.env.metric_names), tuple(learner.log_keys))
        columns = metrics_columns(self.row.metric_names, self.row.log_keys)
        self.logger = MetricsLogger(self.layout.root, columns, keep_until=learner.transitions if self.resumed else None)
        self.validation_env = None
        if config.train.validate_every:
            self.validation_env = build_task(
                config.task, seed=config.seed, device=self.device, num_envs=config.train.validate_episodes
            )
        self.started = time.perf_counter()
        self.last_validation = self.last_row = self.last_checkpoint = learner.transitions
        self.row_clock, self.row_transitions = time.perf_counter(), learner.transitions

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
        self.row.clear()
        self.validation = None
        self.last_row, self.row_clock, self.row_transitions = transitions, now, transitions
        return row

    def checkpoint(self, best: bool = False) -> None:
        """Save the learner's state, the random streams and the run's progress to last.pt (or,
        with `best`, to best.pt)."""
        progress = {
            "transitions": self.learner.transitions,
            "episodes": self.episodes,
            "wall_time": self.wall_time(),
            "best_validation": self.best_validation,
        }
        payload = {"learner": self.learner.state_dict(), "rng": rng_state()}
        path = self.layout.best_checkpoint if best else self.layout.last_checkpoint
        save_checkpoint(path, {**self.meta, "progress": progress}, payload)
        if not best:
            self.last_checkpoint = self.learner.transitions

    def finish(self) -> dict[str, Any]:
        """Close the metrics and write the train summary; returns it."""
        self.logger.close()
        summary = {"transitions": self.learner.transitions, "episodes": self.episodes, "wall_time": self.wall_time()}
        self.layout.train_summary.write_text(json.dumps(summary, indent=2))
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

    def _progress_bar(self) -> Progress:
        return Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("return {task.fields[ret]}"),
            TimeRemainingColumn(),
            disable=not self.show_progress,
        )


def _mean(values: list[float]) -> float:
    return sum(values) / len(values) if values else NAN
