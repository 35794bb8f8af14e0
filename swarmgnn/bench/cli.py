"""The `swarmgnn bench` commands: speed benchmarks, each writing JSON and Markdown results."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from swarmgnn.core.errors import ConfigError, SwarmgnnError

console = Console(width=None if sys.stdout.isatty() else 160)


def _fail(err: Exception) -> None:
    typer.echo(f"error: {err}", err=True)
    raise typer.Exit(code=2)


bench_app = typer.Typer(help="speed benchmarks, as ratios against reference runs in the same process")


@bench_app.command("dqn")
def bench_dqn(
    out: Annotated[Path, typer.Option("--out", "-o", help="JSON results")] = Path("docs/results/bench_dqn.json"),
    seconds: Annotated[float, typer.Option(help="time budget per measured loop")] = 5.0,
    time_to_target: Annotated[bool, typer.Option(help="also race both to normalized return 0.8 on T1")] = False,
    cap_minutes: Annotated[float, typer.Option(help="cap of the time-to-target race, per side")] = 30.0,
) -> None:
    """swarmgnn's batched DQN vs a thesis-style reference loop: collection, updates, graphs."""
    from swarmgnn.bench.dqn import run_bench

    results = run_bench(seconds=seconds, time_to_target=time_to_target, cap_minutes=cap_minutes)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2))
    console.print_json(json.dumps(results))
    console.print(f"written {out}")


@bench_app.command("ppo")
def bench_ppo(
    out: Annotated[Path, typer.Option("--out", "-o", help="JSON results (markdown next to it)")] = Path(
        "docs/results/bench_ppo.json"
    ),
    seconds: Annotated[float, typer.Option(help="time budget per measured loop")] = 5.0,
    sizes: Annotated[str, typer.Option(help="numbers of environments B")] = "64,256,1024",
) -> None:
    """PPO on T1: env-steps/s of batched collection and of updates at each B (1 thread)."""
    from swarmgnn.bench.ppo import markdown, run_bench

    try:
        values = tuple(int(v) for v in sizes.split(",") if v.strip())
    except ValueError:
        _fail(ConfigError("--sizes", f"expected comma-separated integers, got {sizes!r}"))
    if not values or min(values) < 1:
        _fail(ConfigError("--sizes", f"expected integers >= 1, got {sizes!r}"))
    if seconds <= 0:
        _fail(ConfigError("--seconds", f"must be > 0, got {seconds}"))
    results = run_bench(values, seconds=seconds)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2))
    out.with_suffix(".md").write_text(markdown(results))
    console.print(markdown(results))
    console.print(f"written {out} and {out.with_suffix('.md')}")


@bench_app.command("graphs")
def bench_graphs(
    out: Annotated[Path, typer.Option("--out", "-o", help="JSON results; .md and .png beside it")] = Path(
        "docs/results/bench_graphs.json"
    ),
    repeats: Annotated[int, typer.Option(help="timed calls per method (median)")] = 7,
    threads: Annotated[int, typer.Option(help="torch threads")] = 1,
) -> None:
    """Radius-graph build time and peak memory vs N: swarmgnn vs dense torch and scipy's cKDTree."""
    from swarmgnn.bench.graphs import run_bench, write_results

    if threads < 1:
        _fail(ConfigError("--threads", f"must be >= 1, got {threads}"))
    if repeats < 1:
        _fail(ConfigError("--repeats", f"must be >= 1, got {repeats}"))
    results = run_bench(repeats=repeats, threads=threads)
    for path in write_results(results, out):
        console.print(f"written {path}")


@bench_app.command("models")
def bench_models(
    out: Annotated[Path, typer.Option("--out", "-o", help="JSON results; .md and .png beside it")] = Path(
        "docs/results/bench_models.json"
    ),
    sizes: Annotated[str, typer.Option(help="team sizes N")] = "10,100,1000,10000",
    depths: Annotated[str, typer.Option(help="layers / core steps K")] = "1,2,3,4",
    overhead_sizes: Annotated[str, typer.Option(help="N of the GAT overhead check")] = "1000,10000",
    seconds: Annotated[float, typer.Option(help="time budget of one latency measurement")] = 0.5,
    threads: Annotated[int, typer.Option(help="torch threads")] = 1,
) -> None:
    """Forward latency of GAT, TransformerConv and GN-MLP vs N and K; gnn GAT vs bare PyG GATConv layers."""
    from swarmgnn.bench.models import run_bench, write_results

    try:
        if threads < 1:
            raise ConfigError("--threads", f"must be >= 1, got {threads}")
        values = {}
        for name, text in (("--sizes", sizes), ("--depths", depths), ("--overhead-sizes", overhead_sizes)):
            try:
                values[name] = [int(v) for v in text.split(",") if v.strip()]
            except ValueError:
                raise ConfigError(name, f"expected comma-separated integers, got {text!r}") from None
            if not values[name] or min(values[name]) < 1:
                raise ConfigError(name, f"expected integers >= 1, got {text!r}")
    except SwarmgnnError as err:
        _fail(err)
    results = run_bench(
        values["--sizes"], values["--depths"], values["--overhead-sizes"], seconds=seconds, threads=threads
    )
    for path in write_results(results, out):
        console.print(f"written {path}")


@bench_app.command("flocking")
def bench_flocking(
    out: Annotated[Path, typer.Option("--out", "-o", help="JSON results (markdown next to it)")] = Path(
        "docs/results/bench_flocking.json"
    ),
    seconds: Annotated[float, typer.Option(help="time budget per measured loop")] = 3.0,
) -> None:
    """Point-mass flocking: env + policy robot-steps/s; sparse delayed aggregation vs dense operators."""
    from swarmgnn.bench.flocking import markdown, run_bench

    results = run_bench(seconds=seconds)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2))
    out.with_suffix(".md").write_text(markdown(results))
    console.print(markdown(results))
    console.print(f"written {out} and {out.with_suffix('.md')}")
