"""A sweep's evaluation of its finished trials: the trained policy beside the baselines at each of the
sweep file's team sizes (as `swarmgnn eval` runs it), one JSON file per trial, and the metrics
(`eval/...`) read back from it for the ranking and the team-size table.

    eval:
      episodes: 100
      agents: [5, 9, 12, 50]      # team sizes (default: the trial's own); the trial's own is always run
      checkpoint: best            # the validated best.pt where the run kept one, else last.pt; or last
      experts: [obstacle_avoiding]  # run beside trained and the task's baselines

The file is RUN/eval/sweep.json. It is written once the trial is finished and kept while it holds
the spec it was run with and is newer than the checkpoint it evaluated; otherwise the next
invocation evaluates again.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarmgnn.core.config import Config, setting
from swarmgnn.core.errors import ConfigError
from swarmgnn.experiment.config import ExperimentConfig
from swarmgnn.experiment.layout import RunLayout

CHECKPOINTS = ("best", "last")
EVAL_FILE = "sweep.json"
# `eval/KEY` metrics: the trained policy's value at the trial's own team size.
EVAL_PREFIX = "eval/"
EVAL_KEYS = ("normalized_return", "team_return")


@dataclass
class SweepEval(Config):
    """How the sweep evaluates each finished trial."""

    episodes: int = setting(100, "episodes per team size (run in parallel)", ge=1, le=100_000)
    agents: tuple[int, ...] = setting((), "team sizes to evaluate at, besides the trial's own", ge=1, le=10_000)
    checkpoint: str = setting("best", "best (validated best.pt where kept, else last.pt) or last", choices=CHECKPOINTS)
    experts: tuple[str, ...] = setting((), "registered experts run beside trained and the task's baselines")
    seed: int = setting(10_000, "evaluation seed (the same episodes for every policy and trial)", ge=0, le=2**32 - 1)

    def check(self, path: str) -> None:
        from swarmgnn.experts import EXPERTS

        for name in self.experts:
            if name not in EXPERTS:
                raise ConfigError(f"{path}.experts", f"unknown {name!r}; allowed: {', '.join(EXPERTS.names())}")


def check_eval_metric(metric: str, spec: SweepEval | None) -> bool:
    """Whether `metric` is an evaluation metric (`eval/normalized_return`, `eval/team_return`,
    `eval/metric/NAME`); one `ConfigError` if it is one without an `eval:` section."""
    if not metric.startswith(EVAL_PREFIX):
        return False
    key = metric[len(EVAL_PREFIX) :]
    if key not in EVAL_KEYS and not key.startswith("metric/"):
        allowed = ", ".join(EVAL_PREFIX + k for k in EVAL_KEYS) + f", {EVAL_PREFIX}metric/NAME"
        raise ConfigError("metric", f"unknown evaluation metric {metric!r}; allowed: {allowed}")
    if spec is None:
        raise ConfigError("metric", f"{metric} needs an eval: section (episodes, agents, ...) in the sweep file")
    return True


def eval_file(run_dir: Path) -> Path:
    return RunLayout(run_dir).eval_dir / EVAL_FILE


def team_sizes(spec: SweepEval, config: ExperimentConfig) -> list[int]:
    """The trial's own team size first, then the spec's others in their order."""
    own = config.task.n_agents
    return [own, *(n for n in dict.fromkeys(spec.agents) if n != own)]


def checkpoint_path(spec: SweepEval, run_dir: Path) -> Path:
    layout = RunLayout(run_dir)
    if spec.checkpoint == "best" and layout.best_checkpoint.is_file():
        return layout.best_checkpoint
    return layout.last_checkpoint


def needs_eval(spec: SweepEval | None, config: ExperimentConfig, run_dir: Path) -> bool:
    """Whether the trial's evaluation file is missing, of another spec, or older than its checkpoint."""
    if spec is None:
        return False
    path = eval_file(run_dir)
    if not path.is_file():
        return True
    try:
        done = json.loads(path.read_text())
    except (OSError, ValueError):
        return True
    checkpoint = checkpoint_path(spec, run_dir)
    stale = checkpoint.is_file() and checkpoint.stat().st_mtime > path.stat().st_mtime
    return stale or done.get("sweep_eval") != _spec_record(spec, config)


def evaluate_trial(spec: SweepEval, config: ExperimentConfig, run_dir: Path) -> dict[str, Any]:
    """Evaluate the finished trial in `run_dir`; writes and returns RUN/eval/sweep.json
    (`swarmgnn eval`'s results, with the spec and checkpoint it was run with)."""
    from swarmgnn.experiment.evaluate import TRAINED, baselines, evaluate
    from swarmgnn.experiment.files import write_atomic

    standard = baselines(config)
    policies = [TRAINED, *standard, *(e for e in spec.experts if e not in standard)]
    checkpoint = checkpoint_path(spec, run_dir)
    results = evaluate(
        config, run_dir, policies, team_sizes(spec, config), spec.episodes, seed=spec.seed, checkpoint=checkpoint
    )
    results["sweep_eval"] = _spec_record(spec, config)
    results["checkpoint"] = checkpoint.name
    write_atomic(eval_file(run_dir), json.dumps(results, indent=2))
    return results


def read_eval(run_dir: Path) -> dict[str, Any] | None:
    path = eval_file(run_dir)
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def eval_value(results: dict[str, Any] | None, metric: str, n_agents: int, policy: str = "trained") -> float:
    """`policy`'s value of the evaluation metric (`eval/KEY`) at team size `n_agents`; NaN if not evaluated."""
    if results is None:
        return math.nan
    stats = results.get("sizes", {}).get(str(n_agents), {}).get(policy)
    if stats is None:
        return math.nan
    key = metric[len(EVAL_PREFIX) :]
    value = stats.get(key)
    if isinstance(value, dict):
        value = value.get("mean")
    return math.nan if value is None else float(value)


def _spec_record(spec: SweepEval, config: ExperimentConfig) -> dict[str, Any]:
    return {**spec.to_dict(), "agents": team_sizes(spec, config)}
