"""The `swarmgnn` command: train, eval, plot, render, bench, list."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from swarmgnn.bench.cli import bench_app
from swarmgnn.core.errors import ConfigError, SwarmgnnError
from swarmgnn.core.parsing import int_list

app = typer.Typer(add_completion=False, pretty_exceptions_enable=False, no_args_is_help=True)
console = Console(width=None if sys.stdout.isatty() else 160)


def _fail(err: Exception) -> None:
    typer.echo(f"error: {err}", err=True)
    raise typer.Exit(code=2)


@app.command()
def train(
    config: Annotated[Path | None, typer.Option("--config", "-c", help="experiment YAML (see configs/)")] = None,
    overrides: Annotated[list[str] | None, typer.Argument(help="key.path=value overrides")] = None,
    resume: Annotated[
        Path | None, typer.Option(help="continue the run in this folder from its last checkpoint")
    ] = None,
    out: Annotated[Path | None, typer.Option("--out", "-o", help="run folder (default runs/NAME-seedS)")] = None,
    device: Annotated[str | None, typer.Option(help="cpu or cuda")] = None,
    progress: Annotated[bool, typer.Option(help="show a progress bar")] = True,
) -> None:
    """Train a policy; writes a run folder (config, metrics CSV + TensorBoard, checkpoints)."""
    from swarmgnn.experiment.config import config_from_dict, load_config, merge, parse_overrides
    from swarmgnn.experiment.layout import RunLayout
    from swarmgnn.experiment.train import load_run_config
    from swarmgnn.experiment.train import train as run_training

    try:
        extra = list(overrides or [])
        if device is not None:
            extra.append(f"device={device}")
        if resume is not None:
            if config is not None:
                raise ConfigError("--resume", "takes the run's own config; do not pass --config with it")
            run_dir = resume
            cfg = load_run_config(run_dir)
            if extra:
                cfg = config_from_dict(merge(cfg.to_dict(), parse_overrides(extra)))
        else:
            if config is None:
                raise ConfigError("--config", "a config file is required (or --resume RUN)")
            cfg = load_config(config, extra)
            run_dir = out or Path("runs") / f"{cfg.name}-seed{cfg.seed}"
            if RunLayout(run_dir).last_checkpoint.exists():
                raise ConfigError(
                    "--out", f"{str(run_dir)!r} already holds a trained run; use --resume or another --out"
                )
        summary = run_training(cfg, run_dir, resume=resume is not None, show_progress=progress)
    except SwarmgnnError as err:
        _fail(err)
    console.print(f"run folder: {run_dir}  ({summary['transitions']} transitions, {summary['wall_time']:.0f} s)")


@app.command("eval")
def eval_cmd(
    run: Annotated[Path, typer.Argument(help="run folder")],
    episodes: Annotated[int, typer.Option(help="episodes per team size (run in parallel)")] = 100,
    agents: Annotated[str | None, typer.Option(help="team sizes, e.g. 5,9,12,50 (default: the run's)")] = None,
    policy: Annotated[str, typer.Option(help="trained, or a registered expert (swarmgnn list)")] = "trained",
    baselines: Annotated[bool, typer.Option(help="also run random, idle and goal_seeking for comparison")] = True,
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
    from swarmgnn.experiment.evaluate import BASELINES, TRAINED, evaluate
    from swarmgnn.experiment.layout import RunLayout
    from swarmgnn.experiment.train import load_run_config
    from swarmgnn.experts import EXPERTS

    try:
        if episodes < 1:
            raise ConfigError("--episodes", f"must be >= 1, got {episodes}")
        cfg = load_run_config(run)
        for item in task_set or []:
            if not item.startswith("task."):
                raise ConfigError("--set", f"changes task settings only (task.KEY=VALUE), got {item!r}")
        if task_set:
            cfg = config_from_dict(merge(cfg.to_dict(), parse_overrides(task_set)))
        sizes = int_list(agents, "--agents") if agents else [cfg.task.n_agents]
        if policy != TRAINED and policy not in EXPERTS:
            raise ConfigError("--policy", f"unknown {policy!r}; allowed: {TRAINED}, {', '.join(EXPERTS.names())}")
        policies = [policy]
        if baselines:
            policies += [p for p in BASELINES if p != policy]
        results = evaluate(cfg, run, policies, sizes, episodes, seed=seed, checkpoint=checkpoint)
    except SwarmgnnError as err:
        _fail(err)
    out_dir = RunLayout(run).eval_dir
    out_dir.mkdir(exist_ok=True)
    label = name or (policy if not agents else f"{policy}_n{agents.replace(',', '-')}")
    out_path = out_dir / f"{label}.json"
    out_path.write_text(json.dumps(results, indent=2))
    _print_eval(results)
    console.print(f"written {out_path}")


def _print_eval(results: dict) -> None:
    table = Table(title=f"{results['task']}: {results['episodes']} episodes per team size (mean ± 95% CI)")
    first = next(iter(results["sizes"].values()))
    metric_names = [k for k in next(iter(first.values())) if k.startswith("metric/")]
    for col in ["robots", "policy", "team return", "normalized", *[m[7:] for m in metric_names]]:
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
            )
    console.print(table)


@app.command()
def plot(
    runs: Annotated[
        list[Path], typer.Argument(help="run folders; runs with the same config name are seeds of one curve")
    ],
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="PNG path (default FIRST_RUN/plots/curves.png)")
    ] = None,
    metric: Annotated[list[str] | None, typer.Option(help="columns of metrics.csv to plot")] = None,
) -> None:
    """Training curves: mean and spread over seeds, PNG."""
    from swarmgnn.experiment.plots import plot_runs

    try:
        path = plot_runs(runs, out, metric or ["episode_return"])
    except SwarmgnnError as err:
        _fail(err)
    console.print(f"written {path}")


@app.command()
def render(
    run: Annotated[Path, typer.Argument(help="run folder")],
    out: Annotated[Path, typer.Option("--out", "-o", help="GIF or MP4 path")] = Path("episode.gif"),
    policy: Annotated[str, typer.Option(help="trained, or a registered expert")] = "trained",
    agents: Annotated[int | None, typer.Option(help="team size (default: the run's)")] = None,
    seed: Annotated[int, typer.Option()] = 0,
    fps: Annotated[int, typer.Option()] = 10,
) -> None:
    """Render one episode headless: robots, goal, obstacle, communication edges."""
    from swarmgnn.experiment.render import render_episode
    from swarmgnn.experiment.train import load_run_config

    try:
        cfg = load_run_config(run)
        if agents is not None and agents < 1:
            raise ConfigError("--agents", f"must be >= 1, got {agents}")
        path = render_episode(cfg, run, out, policy, agents or cfg.task.n_agents, seed, fps)
    except SwarmgnnError as err:
        _fail(err)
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
    from swarmgnn.algos.dataset import record_expert
    from swarmgnn.experiment.build import build_expert, build_task
    from swarmgnn.experiment.config import config_from_dict, load_config, merge, parse_overrides
    from swarmgnn.experts import EXPERTS

    try:
        for item in overrides or []:
            if not item.startswith("task."):
                raise ConfigError("overrides", f"change task settings only (task.KEY=VALUE), got {item!r}")
        if (config is None) == (task is None):
            raise ConfigError("--config", "give exactly one of --config FILE and --task NAME")
        if config is not None:
            cfg = load_config(config, list(overrides or []))
        else:
            cfg = config_from_dict(merge({"task": {"name": task}}, parse_overrides(list(overrides or []))))
        if expert not in EXPERTS:
            raise ConfigError("--expert", f"unknown {expert!r}; allowed: {', '.join(EXPERTS.names())}")
        env = build_task(cfg.task, seed=seed)
        dataset = record_expert(env, build_expert(expert, env, seed=seed), transitions, seed)
        dataset.save(out)
    except SwarmgnnError as err:
        _fail(err)
    returns = dataset.returns
    mean = f"{float(returns.mean()):.1f}" if returns.numel() else "-"
    console.print(f"written {out}: {len(dataset)} states, {returns.numel()} finished episodes, mean return {mean}")


app.add_typer(bench_app, name="bench")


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
                console.print(f"  {entry:<20} {description}")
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
