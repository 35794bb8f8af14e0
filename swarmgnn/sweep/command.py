"""`swarmgnn sweep FILE.yaml`: parse and check every trial, run those not finished on Ray Tune,
then write the sweep folder's sweep.json, sweep.md and sweep.png from the trials' run folders.

SWEEP/trials/CONFIG-seedS/   one run folder per trial (as `swarmgnn train` writes it)
SWEEP/sweep.json             every trial: config id, varied values, seed, run folder, status, error, metric
SWEEP/trials/.../eval/sweep.json   with an eval: section, the trial's evaluation (sweep/evaluation.py)
SWEEP/sweep.md, sweep.png    the ranked table; each configuration's curve
SWEEP/ray/                   Ray Tune's own files; SWEEP/errors/TRIAL.txt: a failed trial's traceback
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console
from rich.table import Table

from swarmgnn.core.errors import ConfigError, SwarmgnnError

if TYPE_CHECKING:
    from swarmgnn.sweep.spec import Sweep

SCHEDULERS = ("fifo", "asha")

console = Console(width=None if sys.stdout.isatty() else 160)
_SWEEP_ENTRIES = ("trials", "ray", "errors", "sweep.json", "sweep.md", "sweep.png")


def sweep(
    file: Annotated[Path, typer.Argument(help="sweep YAML: base config, grid/sample, seeds, metric (see sweeps/)")],
    out: Annotated[Path | None, typer.Option("--out", "-o", help="sweep folder (default runs/sweeps/NAME)")] = None,
    workers: Annotated[int | None, typer.Option(help="trials at once (default: as many as Ray's CPUs allow)")] = None,
    address: Annotated[
        str | None, typer.Option(help="an existing Ray cluster: auto or HOST:PORT (default: a local Ray)")
    ] = None,
    scheduler: Annotated[str, typer.Option(help="fifo, or asha: stop poor trials early on the metric")] = "fifo",
    retries: Annotated[int, typer.Option(help="times Ray restarts a trial whose worker died")] = 2,
    dry_run: Annotated[bool, typer.Option("--dry-run", help="list the trials and their state; run nothing")] = False,
    allow_failures: Annotated[bool, typer.Option(help="exit 0 even if some trials failed")] = False,
) -> None:
    """Train every configuration x seed of a sweep file on Ray Tune; rank them by the metric."""
    # Imported here so that the other commands start without torch and Ray.
    from swarmgnn.experiment.files import write_atomic
    from swarmgnn.sweep.evaluation import needs_eval
    from swarmgnn.sweep.spec import load_sweep
    from swarmgnn.sweep.table import FAILED, STOPPED, markdown, plot_curves, rank, record, rich_table
    from swarmgnn.sweep.trial import FINISHED, trial_state

    try:
        if workers is not None and workers < 1:
            raise ConfigError("--workers", f"must be >= 1, got {workers}")
        if retries < 0:
            raise ConfigError("--retries", f"must be >= 0, got {retries}")
        if scheduler not in SCHEDULERS:
            raise ConfigError("--scheduler", f"unknown {scheduler!r}; allowed: {', '.join(SCHEDULERS)}")
        plan = load_sweep(file, out)
        _check_sweep_folder(plan.folder)
        states = {t.name: trial_state(t.config, t.run_dir, f"trials.{t.name}") for t in plan.trials}
    except SwarmgnnError as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(code=2) from None
    evaluation = plan.spec.eval
    to_evaluate = [t for t in plan.trials if states[t.name] == FINISHED and needs_eval(evaluation, t.config, t.run_dir)]
    if dry_run:
        shown = {**states, **{t.name: "finished, to evaluate" for t in to_evaluate}}
        console.print(_trials_table(plan, shown))
        return
    to_run = [t for t in plan.trials if states[t.name] != FINISHED] + to_evaluate
    outcomes = {}
    if to_run:
        from swarmgnn.sweep.tune import run_on_ray

        resumed = sum(states[t.name] == "resumable" for t in to_run)
        console.print(
            f"sweep {plan.name}: {len(to_run) - len(to_evaluate)} of {len(plan.trials)} trials to run "
            f"({resumed} resumed), {len(to_evaluate)} finished to evaluate, into {plan.folder}/trials"
        )
        outcomes = run_on_ray(
            to_run,
            plan.folder / "ray",
            plan.folder / "errors",
            plan.curve_metric,
            plan.spec.mode,
            workers,
            address,
            scheduler,
            retries,
            evaluation,
        )
    records = []
    for trial in plan.trials:
        outcome = outcomes.get(trial.name)
        if outcome is not None and outcome.failed:
            status, error = FAILED, outcome.error
        else:
            done = trial_state(trial.config, trial.run_dir, f"trials.{trial.name}") == FINISHED
            status, error = (FINISHED, None) if done else (STOPPED, None)
        records.append(record(trial, plan.spec.metric, status, error, by_eval=plan.spec.ranks_by_eval))
    rows = rank(records, plan.spec.mode)
    summary = {
        "name": plan.name,
        "sweep_file": str(file),
        "spec": plan.spec.to_dict(),
        "trials": [r.to_dict() for r in records],
        "ranking": [row.config_id for row in rows],
    }
    write_atomic(plan.folder / "sweep.json", json.dumps(summary, indent=2))
    write_atomic(plan.folder / "sweep.md", markdown(plan, rows, records))
    plotted = plot_curves(plan, rows, records, plan.folder / "sweep.png")
    console.print(rich_table(plan, rows))
    for rec in records:
        if rec.status == FAILED:
            console.print(f"failed {rec.trial.name}: {rec.error}", markup=False)
    written = ", ".join(["sweep.json", "sweep.md", *(["sweep.png"] if plotted else [])])
    console.print(f"written {plan.folder}/ ({written})")
    if any(r.status == FAILED for r in records) and not allow_failures:
        raise typer.Exit(code=1)


def _check_sweep_folder(folder: Path) -> None:
    """The sweep folder must be new, or hold only what a sweep writes."""
    if folder.exists() and not folder.is_dir():
        raise ConfigError("--out", f"{str(folder)!r} is a file; allowed: a new folder or a sweep folder")
    if folder.is_dir():
        foreign = sorted(
            p.name for p in folder.iterdir() if p.name not in _SWEEP_ENTRIES and not p.name.startswith(".")
        )
        if foreign:
            raise ConfigError(
                "--out",
                f"{str(folder)!r} holds files a sweep does not write ({', '.join(foreign[:3])}); "
                "allowed: a new folder or a sweep folder",
            )


def _trials_table(plan: Sweep, states: dict[str, str]) -> Table:
    from swarmgnn.sweep.table import shown_value

    table = Table(title=f"sweep {plan.name}: {len(plan.trials)} trials into {plan.folder}")
    for column in ("config", *plan.varied_keys, "seed", "run folder", "state"):
        table.add_column(column, overflow="fold")
    for trial in plan.trials:
        varied = [shown_value(trial.varied[k]) for k in plan.varied_keys]
        table.add_row(trial.config_id, *varied, str(trial.seed), str(trial.run_dir), states[trial.name])
    return table
