"""The Ray Tune glue: the trials to run as one `tune.Tuner` of a function trainable.

Ray only schedules: each Tune trial trains one sweep trial in-process into its run folder
(`trial.run_trial`) and reports every metrics row to Tune as training writes it, so a scheduler
(ASHA) can stop it early. Tune's own files go to the sweep folder's `ray/`, never into a run
folder. A trial whose training raises reports its one-line error and ends normally (a bad value
fails again on every try); Ray retries only trials whose worker died (`retries`), and the retry
resumes the run from its last checkpoint.
"""

from __future__ import annotations

import math
import os
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarmgnn.sweep.evaluation import SweepEval
from swarmgnn.sweep.spec import Trial
from swarmgnn.sweep.trial import one_line, run_trial

ERROR_KEY = "sweep_error"


@dataclass(frozen=True)
class Outcome:
    """What became of one trial Ray ran: `failed` with its error, or the run folder decides."""

    failed: bool
    error: str | None = None


def tune_key(column: str) -> str:
    """A metrics.csv column as a key of Tune's results (Tune reads `/` as nesting)."""
    return column.replace("/", ":")


def start_ray(address: str | None, num_cpus: int | None) -> None:
    """`ray.init` for a sweep: the cluster at `address`, or a local Ray of `num_cpus` CPUs.

    Ray's raylet starts its workers at a niceness 15 above the driver's (19 under `nice -n 5`):
    beside any other job on the machine, a local sweep's trials then ran about five times slower
    than at the driver's priority. Worker niceness 0 keeps them at the sweep's own priority, so
    `nice swarmgnn sweep ...` means what it says.

    The workers start with `SINGLE_ARENA_ENV` (experiment/allocator.py): a trial trains in a thread
    of its own, where glibc would otherwise map every block above 64 MiB afresh.
    """
    os.environ.setdefault("RAY_worker_niceness", "0")
    import ray

    from swarmgnn.experiment.allocator import SINGLE_ARENA_ENV

    ray.init(
        address=address,
        num_cpus=num_cpus,
        include_dashboard=False,
        log_to_driver=False,
        runtime_env={"env_vars": dict(SINGLE_ARENA_ENV)},
    )


def run_on_ray(
    trials: list[Trial],
    ray_dir: Path,
    errors_dir: Path,
    metric: str,
    mode: str,
    workers: int | None,
    address: str | None,
    scheduler: str,
    retries: int,
    evaluation: SweepEval | None = None,
) -> dict[str, Outcome]:
    """Run `trials` on Ray Tune (a local Ray, or the cluster at `address`), at most `workers` at once,
    each evaluated once finished when `evaluation` is given; returns the outcome of each by trial
    name. `metric` is the metrics.csv column reported to Tune. Uses the Ray session already started, if one is."""
    # Tune's newer console output ignores verbose=0; the table at the end is the sweep's report.
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")
    import ray
    from ray import tune

    threads = max(t.config.threads for t in trials)
    started_here = not ray.is_initialized()
    if started_here:
        start_ray(address, workers * threads if address is None and workers is not None else None)
    try:
        payload = {t.name: {"config": t.config.to_dict(), "run_dir": str(t.run_dir.absolute())} for t in trials}
        trainable = tune.with_parameters(
            _trainable,
            trials=payload,
            metric=metric,
            errors_dir=str(errors_dir.absolute()),
            evaluation=None if evaluation is None else evaluation.to_dict(),
        )
        tuner = tune.Tuner(
            tune.with_resources(trainable, {"cpu": threads}),
            param_space={"trial": tune.grid_search([t.name for t in trials])},
            tune_config=tune.TuneConfig(
                max_concurrent_trials=workers,
                reuse_actors=True,  # a trial's worker keeps torch and swarmgnn imported for the next
                scheduler=_scheduler(scheduler, trials, metric, mode),
                trial_dirname_creator=lambda tune_trial: tune_trial.config["trial"],
            ),
            run_config=tune.RunConfig(
                name=time.strftime("%Y%m%d-%H%M%S"),
                storage_path=str(ray_dir.absolute()),
                failure_config=tune.FailureConfig(max_failures=retries),
                verbose=0,
            ),
        )
        results = tuner.fit()
    finally:
        if started_here:
            ray.shutdown()
    outcomes = {}
    for result in results:
        name = result.config["trial"]
        if result.error is not None:
            lines = [line for line in str(result.error).splitlines() if line.strip()]
            outcomes[name] = Outcome(True, lines[-1].strip() if lines else type(result.error).__name__)
        elif result.metrics and result.metrics.get(ERROR_KEY):
            outcomes[name] = Outcome(True, str(result.metrics[ERROR_KEY]))
        else:
            outcomes[name] = Outcome(False)
    return outcomes


def _scheduler(name: str, trials: list[Trial], metric: str, mode: str) -> Any:
    """Tune's default (FIFO) or ASHA on the metric over transitions: a rung at a quarter of the
    longest trial, then each reduction by half (sweeps here are tens of trials, not thousands)."""
    if name == "fifo":
        return None
    from ray.tune.schedulers import ASHAScheduler

    longest = max(t.config.train.total_transitions for t in trials)
    return ASHAScheduler(
        time_attr="transitions",
        metric=tune_key(metric),
        mode=mode,
        max_t=longest,
        grace_period=max(1, longest // 4),
        reduction_factor=2,
        stop_last_trials=False,  # a trial at max_t ends by itself, after its final checkpoint and summary
    )


def _trainable(
    params: dict[str, Any],
    trials: dict[str, dict[str, Any]],
    metric: str,
    errors_dir: str,
    evaluation: dict[str, Any] | None,
) -> None:
    """One Tune trial: train the sweep trial `params["trial"]` into its run folder, reporting each
    metrics row (with the metric's latest logged value carried over rows that have none), then
    evaluate it when the sweep has an `eval:` section and its evaluation file is not up to date."""
    from ray import tune

    from swarmgnn.core.config import parse_config
    from swarmgnn.experiment.allocator import keep_freed_memory
    from swarmgnn.experiment.config import config_from_dict
    from swarmgnn.sweep.evaluation import evaluate_trial, needs_eval
    from swarmgnn.sweep.trial import FINISHED, trial_state

    keep_freed_memory()  # a Ray worker is a process of its own
    name = params["trial"]
    trial = trials[name]
    latest = {"value": math.nan, "transitions": 0}
    error_file = Path(errors_dir) / f"{name}.txt"
    error_file.unlink(missing_ok=True)

    total = int(trial["config"]["train"]["total_transitions"])
    last_row: list[dict[str, Any]] = []

    def report(row: dict[str, float]) -> None:
        if not math.isnan(row[metric]):
            latest["value"] = row[metric]
        latest["transitions"] = int(row["transitions"])
        values = {tune_key(k): v for k, v in row.items() if k != metric}
        result = {**values, "transitions": int(row["transitions"]), tune_key(metric): latest["value"]}
        if latest["transitions"] >= total:
            # The last row goes to Tune once the run (and its evaluation) is complete: a scheduler
            # that stops the trial on it then cannot cut off the final checkpoint and summary.
            last_row[:] = [result]
            return
        tune.report(result)

    try:
        config, run_dir = config_from_dict(trial["config"]), Path(trial["run_dir"])
        run_trial(config, run_dir, metric, report)
        spec = None if evaluation is None else parse_config(SweepEval, evaluation, "eval")
        finished = trial_state(config, run_dir, "trial") == FINISHED
        if spec is not None and finished and needs_eval(spec, config, run_dir):
            evaluate_trial(spec, config, run_dir)
        if last_row:
            tune.report(last_row[0])
    except Exception as err:  # recorded as the trial's failure; the other trials go on
        error_file.parent.mkdir(parents=True, exist_ok=True)
        error_file.write_text(traceback.format_exc())
        tune.report({"transitions": latest["transitions"], tune_key(metric): math.nan, ERROR_KEY: one_line(err)})
