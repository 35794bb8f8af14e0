"""The `swarmgnn` command: train, eval, plot, render, report, bench, sweep, list."""

from __future__ import annotations

import json
import math
import re
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from swarmgnn.bench.cli import bench_app
from swarmgnn.core.errors import ConfigError, RunError, SwarmgnnError
from swarmgnn.core.parsing import int_list
from swarmgnn.experiment.allocator import keep_freed_memory
from swarmgnn.report.command import report
from swarmgnn.sweep.command import sweep

app = typer.Typer(add_completion=False, pretty_exceptions_enable=False, no_args_is_help=True)
console = Console(width=None if sys.stdout.isatty() else 160)


MAX_SEED = 2**32 - 1  # the seeds the tasks take (numpy's and VMAS's)
_ALLOCATION_FAILURES = ("can't allocate memory", "out of memory", "not enough memory", "DefaultCPUAllocator")


def _fail(err: Exception) -> None:
    typer.echo(f"error: {err}", err=True)
    raise typer.Exit(code=2)


def _is_allocation_failure(err: BaseException) -> bool:
    """A `MemoryError`, or the `RuntimeError` torch raises when an allocation fails (CPU or CUDA)."""
    return isinstance(err, MemoryError) or (
        isinstance(err, RuntimeError) and any(text in str(err) for text in _ALLOCATION_FAILURES)
    )


@contextmanager
def _one_line_errors(memory_field: str, sizes: dict[str, int], io_field: str) -> Iterator[None]:
    """swarmgnn's errors, a failed allocation and an OS error (a full disk, say), each as one `error:`
    line and exit 2. `sizes` (filled in by the command as it learns them) names what did not fit in
    memory; `io_field` is the option an OS error is blamed on."""
    try:
        yield
    except SwarmgnnError as err:
        _fail(err)
    except OSError as err:
        where = f" ({str(err.filename)!r})" if err.filename else ""
        _fail(RunError(f"{io_field}: {err.strerror or type(err).__name__}{where}"))
    except (MemoryError, RuntimeError) as err:
        if not _is_allocation_failure(err):
            raise
        shown = " x ".join(f"{name} {value:,}" for name, value in sizes.items()) or "this command"
        _fail(ConfigError(memory_field, f"not enough memory for {shown}; allowed: smaller sizes"))


def _check_range(field: str, value: int, low: int, high: int) -> None:
    if not low <= value <= high:
        raise ConfigError(field, f"must be in [{low:,}, {high:,}], got {value}")


def _check_batch(sizes: dict[str, int]) -> None:
    """Each of `sizes` (option name -> count) at most `MAX_SIZE`, their product at most `MAX_ROBOTS`."""
    from swarmgnn.envs.spec import MAX_ROBOTS, MAX_SIZE

    for field, value in sizes.items():
        _check_range(field, value, 1, MAX_SIZE)
    robots = math.prod(sizes.values())
    if robots > MAX_ROBOTS:
        names = " x ".join(sizes)
        raise ConfigError(
            next(iter(sizes)), f"{names} = {robots:,} robots in one batch; allowed: at most {MAX_ROBOTS:,}"
        )


def _check_config_file(path: Path) -> None:
    if path.is_dir():
        raise ConfigError("--config", f"{str(path)!r} is a folder; allowed: a YAML file (see configs/)")


@app.command()
def train(
    config: Annotated[Path | None, typer.Option("--config", "-c", help="experiment YAML (see configs/)")] = None,
    overrides: Annotated[list[str] | None, typer.Argument(help="key.path=value overrides")] = None,
    resume: Annotated[
        Path | None, typer.Option(help="continue the run in this folder from its last checkpoint")
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="run folder: new or empty (default runs/NAME-seedS)")
    ] = None,
    force: Annotated[
        bool, typer.Option(help="replace the run already in --out (its config, metrics, checkpoints, eval)")
    ] = False,
    device: Annotated[str | None, typer.Option(help="cpu or cuda")] = None,
    progress: Annotated[bool, typer.Option(help="show a progress bar")] = True,
) -> None:
    """Train a policy; writes a run folder (config, metrics CSV + TensorBoard, checkpoints)."""
    from swarmgnn.experiment.config import config_from_dict, load_config, merge, parse_overrides
    from swarmgnn.experiment.train import (
        check_new_run_folder,
        check_resume,
        describe_entries,
        load_run_config,
        replace_run,
    )
    from swarmgnn.experiment.train import train as run_training

    sizes: dict[str, int] = {}
    with _one_line_errors("task.num_envs", sizes, "--out"):
        extra = list(overrides or [])
        if device is not None:
            extra.append(f"device={device}")
        if resume is not None:
            if config is not None:
                raise ConfigError("--resume", "takes the run's own config; do not pass --config with it")
            if out is not None and out.absolute() != resume.absolute():
                raise ConfigError("--out", "--resume continues the run in its own folder; do not pass --out with it")
            if force:
                raise ConfigError("--force", "replaces a run; it does not go with --resume")
            run_dir = resume
            cfg = load_run_config(run_dir)
            if extra:
                cfg = config_from_dict(merge(cfg.to_dict(), parse_overrides(extra)))
            check_resume(run_dir, cfg)
        else:
            if config is None:
                raise ConfigError("--config", "a config file is required (or --resume RUN)")
            _check_config_file(config)
            cfg = load_config(config, extra)
            run_dir = out or Path("runs") / f"{cfg.name}-seed{cfg.seed}"
            replaced = check_new_run_folder(run_dir, force)
            if replaced:
                typer.echo(f"replacing the run in {run_dir}: removing {describe_entries(run_dir, replaced)}")
                replace_run(run_dir, replaced)
        sizes.update({"task.num_envs": cfg.task.num_envs, "task.n_agents": cfg.task.n_agents})
        summary = run_training(cfg, run_dir, resume=resume is not None, show_progress=progress)
    console.print(f"run folder: {run_dir}  ({summary['transitions']} transitions, {summary['wall_time']:.0f} s)")


_EVAL_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.,=+-]*")


@app.command("eval")
def eval_cmd(
    run: Annotated[Path, typer.Argument(help="run folder")],
    episodes: Annotated[int, typer.Option(help="episodes per team size (run in parallel)")] = 100,
    agents: Annotated[str | None, typer.Option(help="team sizes, e.g. 5,9,12,50 (default: the run's)")] = None,
    policy: Annotated[str, typer.Option(help="trained, or a registered expert (swarmgnn list)")] = "trained",
    baselines: Annotated[
        bool, typer.Option(help="also run the task's baselines (random, idle, goal_seeking for the swarm tasks)")
    ] = True,
    checkpoint: Annotated[Path | None, typer.Option(help="checkpoint file (default RUN/checkpoints/last.pt)")] = None,
    seed: Annotated[int, typer.Option(help="evaluation seed")] = 10_000,
    name: Annotated[str | None, typer.Option(help="file name under RUN/eval/ (default from the policy)")] = None,
    task_set: Annotated[
        list[str] | None,
        typer.Option("--set", help="evaluate on a changed task, e.g. --set task.options.start_jitter=0.1"),
    ] = None,
) -> None:
    """Mean and 95% CI of team return and task metrics per team size; JSON + table."""
    from swarmgnn.experiment.config import config_from_dict, merge, parse_overrides
    from swarmgnn.experiment.evaluate import TRAINED, evaluate
    from swarmgnn.experiment.evaluate import baselines as task_baselines
    from swarmgnn.experiment.layout import RunLayout, check_output, write_output
    from swarmgnn.experiment.train import load_run_config
    from swarmgnn.experts import EXPERTS

    sizes: dict[str, int] = {}
    with _one_line_errors("--episodes", sizes, "run"):
        _check_range("--seed", seed, 0, MAX_SEED)
        if name is not None and not _EVAL_NAME.fullmatch(name):
            raise ConfigError("--name", f"{name!r} is not a plain file name; allowed: letters, digits and _.,=+-")
        team_sizes = int_list(agents, "--agents") if agents else None
        if policy != TRAINED and policy not in EXPERTS:
            raise ConfigError("--policy", f"unknown {policy!r}; allowed: {TRAINED}, {', '.join(EXPERTS.names())}")
        cfg = load_run_config(run)
        for item in task_set or []:
            if not item.startswith("task."):
                raise ConfigError("--set", f"changes task settings only (task.KEY=VALUE), got {item!r}")
        if task_set:
            cfg = config_from_dict(merge(cfg.to_dict(), parse_overrides(task_set)))
        team_sizes = team_sizes or [cfg.task.n_agents]
        sizes.update({"--episodes": episodes, "--agents": max(team_sizes)})
        _check_batch(sizes)
        label = name or (policy if not agents else f"{policy}_n{agents.replace(',', '-')}")
        out_path = RunLayout(run).eval_dir / f"{label}.json"
        check_output(out_path, "run")
        policies = [policy]
        if baselines:
            policies += [p for p in task_baselines(cfg) if p != policy]
        results = evaluate(cfg, run, policies, team_sizes, episodes, seed=seed, checkpoint=checkpoint)
        write_output(out_path, "run", lambda f: f.write(json.dumps(results, indent=2).encode()))
    _print_eval(results)
    console.print(f"written {out_path}")


def _print_eval(results: dict) -> None:
    table = Table(title=f"{results['task']}: {results['episodes']} episodes per team size (mean ± 95% CI)")
    first = next(iter(results["sizes"].values()))
    metric_names = [k for k in next(iter(first.values())) if k.startswith("metric/")]
    for col in ["robots", "policy", "team return", "normalized", *[m[7:] for m in metric_names], "s / episode"]:
        table.add_column(col, justify="right")
    for n, per_policy in results["sizes"].items():
        for name, stats in per_policy.items():
            r = stats["team_return"]
            norm = stats.get("normalized_return")
            table.add_row(
                n,
                name,
                f"{r['mean']:.1f} ± {r['ci95']:.1f}",
                "-" if norm is None else f"{norm:.3f}",
                *[f"{stats[m]['mean']:.2f} ± {stats[m]['ci95']:.2f}" for m in metric_names],
                f"{stats['seconds_per_episode']:.3g}" if "seconds_per_episode" in stats else "-",
            )
    console.print(table)


@app.command()
def plot(
    runs: Annotated[
        list[Path], typer.Argument(help="run folders; runs with the same config name are seeds of one curve")
    ],
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="image path, format by suffix (default FIRST_RUN/plots/curves.png)"),
    ] = None,
    metric: Annotated[list[str] | None, typer.Option(help="columns of metrics.csv to plot")] = None,
) -> None:
    """Training curves: mean and spread over seeds, PNG."""
    from swarmgnn.experiment.plots import plot_runs

    with _one_line_errors("--metric", {}, "--out"):
        path = plot_runs(runs, out, metric or ["episode_return"])
    console.print(f"written {path}")


@app.command()
def render(
    run: Annotated[Path, typer.Argument(help="run folder")],
    out: Annotated[Path, typer.Option("--out", "-o", help="GIF or MP4 path")] = Path("episode.gif"),
    policy: Annotated[str, typer.Option(help="trained, or a registered expert")] = "trained",
    agents: Annotated[int | None, typer.Option(help="team size (default: the run's)")] = None,
    seed: Annotated[int, typer.Option(help="episode seed")] = 0,
    fps: Annotated[int, typer.Option(help="frames per second")] = 10,
) -> None:
    """Render one episode headless: robots, velocities, goals, obstacle, communication edges."""
    from swarmgnn.experiment.evaluate import TRAINED
    from swarmgnn.experiment.render import check_video_output, render_episode
    from swarmgnn.experiment.train import load_run_config
    from swarmgnn.experts import EXPERTS

    sizes: dict[str, int] = {}
    with _one_line_errors("--agents", sizes, "--out"):
        check_video_output(out, fps)
        _check_range("--seed", seed, 0, MAX_SEED)
        if policy != TRAINED and policy not in EXPERTS:
            raise ConfigError("--policy", f"unknown {policy!r}; allowed: {TRAINED}, {', '.join(EXPERTS.names())}")
        if agents is not None:
            _check_batch({"--agents": agents})
        cfg = load_run_config(run)
        sizes["--agents"] = agents or cfg.task.n_agents
        path = render_episode(cfg, run, out, policy, sizes["--agents"], seed, fps)
    console.print(f"written {path}")


@app.command("record-expert")
def record_expert_cmd(
    out: Annotated[Path, typer.Option("--out", "-o", help="dataset file to write (torch tensors)")],
    expert: Annotated[str, typer.Option(help="a registered expert (swarmgnn list)")],
    transitions: Annotated[int, typer.Option(help="expert-labelled states to record (one env step = 1)")] = 10_000,
    config: Annotated[Path | None, typer.Option("--config", "-c", help="take the task from this YAML")] = None,
    task: Annotated[str | None, typer.Option(help="task name (instead of --config)")] = None,
    overrides: Annotated[list[str] | None, typer.Argument(help="task.KEY=VALUE overrides")] = None,
    seed: Annotated[int, typer.Option(help="seed of the recorded episodes")] = 0,
) -> None:
    """Roll out an expert on a task and save its states and actions as a dataset for `bc`."""
    import torch

    from swarmgnn.algos.dataset import record_expert
    from swarmgnn.envs.registry import task_spec
    from swarmgnn.envs.spec import MAX_ROBOTS
    from swarmgnn.experiment.build import build_expert, build_task
    from swarmgnn.experiment.config import load_config, merge, parse_overrides
    from swarmgnn.experiment.layout import check_output, write_output
    from swarmgnn.experts import EXPERTS

    sizes: dict[str, int] = {}
    with _one_line_errors("--transitions", sizes, "--out"):
        check_output(out, "--out")
        if out.exists() and not _is_dataset(out):
            raise ConfigError(
                "--out",
                f"{str(out)!r} exists and is not an expert dataset; allowed: a new file, or a dataset to replace",
            )
        _check_range("--seed", seed, 0, MAX_SEED)
        for item in overrides or []:
            if not item.startswith("task."):
                raise ConfigError("overrides", f"change task settings only (task.KEY=VALUE), got {item!r}")
        if (config is None) == (task is None):
            raise ConfigError("--config", "give exactly one of --config FILE and --task NAME")
        if config is not None:
            _check_config_file(config)
            task_settings = load_config(config, list(overrides or [])).task
        else:
            raw = merge({"task": {"name": task}}, parse_overrides(list(overrides or [])))
            task_settings = task_spec(raw["task"])  # only the task: no model or learner to combine it with
        if expert not in EXPERTS:
            raise ConfigError("--expert", f"unknown {expert!r}; allowed: {', '.join(EXPERTS.names())}")
        _check_range("--transitions", transitions, 1, MAX_ROBOTS)
        rows = transitions * task_settings.n_agents
        if rows > MAX_ROBOTS:
            raise ConfigError(
                "--transitions",
                f"--transitions x task.n_agents = {rows:,} robot states; allowed: at most {MAX_ROBOTS:,}",
            )
        sizes.update({"--transitions": transitions, "task.n_agents": task_settings.n_agents})
        env = build_task(task_settings, seed=seed)
        try:
            chosen = build_expert(expert, env, seed=seed)
        except ConfigError as err:
            raise ConfigError("--expert", f"{expert}: {str(err)[len(err.field) + 2 :]}") from None
        dataset = record_expert(env, chosen, transitions, seed)
        write_output(out, "--out", lambda f: torch.save(dataset.to_dict(), f))
    returns = dataset.returns
    mean = f"{float(returns.mean()):.1f}" if returns.numel() else "-"
    console.print(f"written {out}: {len(dataset)} states, {returns.numel()} finished episodes, mean return {mean}")


def _is_dataset(path: Path) -> bool:
    """Whether `path` is an expert dataset file (which `record-expert` may replace)."""
    import torch

    from swarmgnn.algos.dataset import DATASET_FORMAT

    try:
        data = torch.load(path, map_location="cpu", weights_only=True, mmap=True)
    except Exception:  # any file torch cannot read is not one
        return False
    return isinstance(data, dict) and data.get("format") == DATASET_FORMAT


app.add_typer(bench_app, name="bench")
app.command()(sweep)
app.command("report")(report)


@app.command("list")
def list_cmd(
    name: Annotated[str | None, typer.Argument(help="a task, model, backbone or learner: print its settings")] = None,
) -> None:
    """Registered tasks, models, backbones, learners and experts; with NAME, that component's settings."""
    from rich.markup import escape

    from swarmgnn.algos import LEARNERS
    from swarmgnn.core.config import describe_fields
    from swarmgnn.envs import TASKS, TaskSpec
    from swarmgnn.experts import EXPERTS
    from swarmgnn.models import BACKBONES, MODELS

    sections = (
        ("tasks (task.name; settings under task.options)", TASKS),
        ("models (model.name; settings under model.options)", MODELS),
        ("backbones (a backbone spec's backbone: gnn_q's options, actor_critic's actor and critic)", BACKBONES),
        ("learners (learner.name; settings under learner.options)", LEARNERS),
        ("experts (learner.options.expert, eval --policy)", EXPERTS),
    )
    if name is None:
        for title, registry in sections:
            console.print(f"[bold]{title}[/bold]")
            for entry, description in registry.describe():
                console.print(f"  {entry:<26} {description}")
        return
    configured = [(title, registry) for title, registry in sections if registry is not EXPERTS and name in registry]
    if not configured:
        if name in EXPERTS:
            console.print(f"{name} (expert): {dict(EXPERTS.describe())[name]}; it has no settings")
            return
        known = sorted({n for _, registry in sections for n in registry.names()})
        _fail(ConfigError("list", f"unknown component {name!r}; allowed: {', '.join(known)}"))
    for title, registry in configured:
        config_class = registry.get(name)
        kind = title.split(" ")[0].rstrip("s")
        table = Table(title=f"{name} ({kind}): {config_class.description}", title_justify="left")
        for column in ("setting", "type", "default", "what it is [allowed]"):
            table.add_column(column, overflow="fold")
        for row in describe_fields(config_class):
            table.add_row(*(escape(cell) for cell in row))
        if config_class.presets:
            table.caption = "presets (preset: NAME): " + ", ".join(sorted(config_class.presets))
        console.print(table)
        if registry is TASKS:
            common = Table(title="settings every task shares (task.KEY)", title_justify="left")
            for column in ("setting", "type", "default", "what it is [allowed]"):
                common.add_column(column, overflow="fold")
            defaults = config_class.spec_defaults
            for setting_name, kind_text, default, help_text in describe_fields(TaskSpec):
                if setting_name not in ("name", "options"):
                    row = (setting_name, kind_text, str(defaults.get(setting_name, default)), help_text)
                    common.add_row(*(escape(cell) for cell in row))
            console.print(common)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `swarmgnn` script: usage errors too become one line and exit 2."""
    keep_freed_memory()
    try:
        result = app(args=argv, prog_name="swarmgnn", standalone_mode=False)
    except typer.Abort:
        typer.echo("error: aborted", err=True)
        return 130
    except Exception as err:
        # Click's usage errors (bad option values, unknown commands); typer bundles its own
        # click, so they are recognized by their interface rather than their class.
        if getattr(err, "exit_code", None) != 2 or not hasattr(err, "format_message"):
            raise
        ctx = getattr(err, "ctx", None)
        hint = f"{ctx.command_path}: " if ctx is not None else ""
        message = err.format_message()
        if message:  # empty when the help was shown for a bare command
            typer.echo(f"error: {hint}{message}", err=True)
        return 2
    return result if isinstance(result, int) else 0


if __name__ == "__main__":
    sys.exit(main())
