"""`swarmgnn bench NAME`: run one benchmark and write its JSON, Markdown (and PNG) results.

Every benchmark takes `--quick` (the same measurements and JSON keys, fewer sizes and shorter
budgets: under a minute on 2 cores) and `--out FILE.json` (the .md and .png go beside it).
Options left out take the full run's value, or the quick run's with `--quick`. The benchmark
modules import torch, PyG and friends, so each command imports its module only when it runs.
"""

from __future__ import annotations

import importlib
import shlex
from pathlib import Path
from typing import Annotated, Any

import typer

from swarmgnn.bench.settings import FULL, QUICK, settings, text
from swarmgnn.core.errors import ConfigError, SwarmgnnError
from swarmgnn.core.parsing import int_list

bench_app = typer.Typer(
    help="speed benchmarks, as ratios against reference runs in the same process", no_args_is_help=True
)

PLOTTED = ("graphs", "models", "coverage", "data_distribution")  # the benchmarks that write a .png

Quick = Annotated[
    bool, typer.Option("--quick", help="fewer sizes and shorter budgets (under a minute), the same JSON keys")
]


def _out(bench: str) -> Any:
    return typer.Option(
        "--out",
        "-o",
        help=f"JSON results; the .md{' and .png' if bench in PLOTTED else ''} beside it",
    )


def _default(bench: str, name: str, unit: str = "") -> str:
    return f"default {text(FULL[bench][name])}{unit}, with --quick {text(QUICK[bench][name])}{unit}"


def _fail(err: Exception) -> None:
    typer.echo(f"error: {err}", err=True)
    raise typer.Exit(code=2)


def _positive(value: float | None, field: str, unit: str = "seconds") -> float | None:
    if value is not None and not value > 0:
        raise ConfigError(field, f"must be a number of {unit} > 0, got {value:g}")
    return value


def _at_least_one(value: int | None, field: str) -> int | None:
    if value is not None and value < 1:
        raise ConfigError(field, f"must be an integer >= 1, got {value}")
    return value


def _ints(value: str | None, field: str) -> tuple[int, ...] | None:
    return None if value is None else tuple(int_list(value, field))


def _check_out(out: Path) -> None:
    if out.suffix != ".json":
        raise ConfigError("--out", f"must name a .json file (the .md and .png go beside it), got {str(out)!r}")


def _command(bench: str, quick: bool, out: Path, given: dict[str, Any]) -> str:
    """The command line of this run: the options given (None: left out), `--quick` and `--out`."""
    words = ["swarmgnn", "bench", bench, *(["--quick"] if quick else [])]
    for name, value in given.items():
        flag = "--" + name.replace("_", "-")
        if value is True:
            words.append(flag)
        elif value is not None and value is not False:
            words += [flag, text(value)]
    return " ".join([*words, "--out", shlex.quote(str(out))])


def _run(bench: str, quick: bool, out: Path, given: dict[str, Any], **options: Any) -> None:
    """Import the benchmark module, run it with `options`, write the result files and list them;
    `given` holds the options as given on the command line, for the page to show."""
    module = importlib.import_module(f"swarmgnn.bench.{bench}")
    try:
        results = module.run_bench(**options)
        paths = module.write(results, out, _command(bench, quick, out, given))
    except SwarmgnnError as err:
        _fail(err)
    typer.echo(paths[1].read_text())
    for path in paths:
        typer.echo(f"written {path}")


@bench_app.command("dqn")
def dqn(
    quick: Quick = False,
    out: Annotated[Path, _out("dqn")] = Path("docs/results/bench_dqn.json"),
    seconds: Annotated[
        float | None, typer.Option(help=f"time budget per measured loop ({_default('dqn', 'seconds', ' s')})")
    ] = None,
    time_to_target: Annotated[bool, typer.Option(help="also race both to normalized return 0.8 on T1")] = False,
    cap_minutes: Annotated[float, typer.Option(help="cap of the time-to-target race, per side")] = 30.0,
) -> None:
    """swarmgnn's batched DQN vs a thesis-style reference loop: collection, updates, graphs."""
    try:
        _check_out(out)
        opts = settings("dqn", quick, seconds=_positive(seconds, "--seconds"))
        _positive(cap_minutes, "--cap-minutes", "minutes")
    except SwarmgnnError as err:
        _fail(err)
    given = {
        "seconds": seconds,
        "time_to_target": time_to_target,
        "cap_minutes": cap_minutes if time_to_target else None,
    }
    _run("dqn", quick, out, given, seconds=opts["seconds"], time_to_target=time_to_target, cap_minutes=cap_minutes)


@bench_app.command("ppo")
def ppo(
    quick: Quick = False,
    out: Annotated[Path, _out("ppo")] = Path("docs/results/bench_ppo.json"),
    seconds: Annotated[
        float | None, typer.Option(help=f"time budget per measured loop ({_default('ppo', 'seconds', ' s')})")
    ] = None,
    sizes: Annotated[str | None, typer.Option(help=f"numbers of environments B ({_default('ppo', 'sizes')})")] = None,
) -> None:
    """PPO on T1: env-steps/s of batched collection and of updates at each B (1 thread)."""
    try:
        _check_out(out)
        opts = settings("ppo", quick, seconds=_positive(seconds, "--seconds"), sizes=_ints(sizes, "--sizes"))
    except SwarmgnnError as err:
        _fail(err)
    _run("ppo", quick, out, {"seconds": seconds, "sizes": sizes}, sizes=opts["sizes"], seconds=opts["seconds"])


@bench_app.command("graphs")
def graphs(
    quick: Quick = False,
    out: Annotated[Path, _out("graphs")] = Path("docs/results/bench_graphs.json"),
    repeats: Annotated[
        int | None, typer.Option(help=f"timed calls per method, at least (median; {_default('graphs', 'repeats')})")
    ] = None,
    threads: Annotated[int, typer.Option(help="torch threads (the compiled cell list uses as many)")] = 1,
) -> None:
    """Radius-graph build time and peak memory vs N: swarmgnn vs dense torch and scipy's cKDTree.

    --quick times N = 100 to 10,000 (not 100,000), one batched layout and a shorter crossover sweep."""
    try:
        _check_out(out)
        opts = settings("graphs", quick, repeats=_at_least_one(repeats, "--repeats"))
        _at_least_one(threads, "--threads")
    except SwarmgnnError as err:
        _fail(err)
    _run("graphs", quick, out, {"repeats": repeats, "threads": threads}, threads=threads, **opts)


@bench_app.command("models")
def models(
    quick: Quick = False,
    out: Annotated[Path, _out("models")] = Path("docs/results/bench_models.json"),
    sizes: Annotated[str | None, typer.Option(help=f"team sizes N ({_default('models', 'sizes')})")] = None,
    depths: Annotated[str | None, typer.Option(help=f"layers / core steps K ({_default('models', 'depths')})")] = None,
    overhead_sizes: Annotated[
        str | None, typer.Option(help=f"N of the GAT overhead check ({_default('models', 'overhead_sizes')})")
    ] = None,
    seconds: Annotated[
        float | None,
        typer.Option(help=f"time budget of one latency measurement ({_default('models', 'seconds', ' s')})"),
    ] = None,
    threads: Annotated[int, typer.Option(help="torch threads")] = 1,
) -> None:
    """Forward latency of GAT, TransformerConv and GN-MLP vs N and K; gnn GAT vs bare PyG GATConv layers."""
    try:
        _check_out(out)
        opts = settings(
            "models",
            quick,
            sizes=_ints(sizes, "--sizes"),
            depths=_ints(depths, "--depths"),
            overhead_sizes=_ints(overhead_sizes, "--overhead-sizes"),
            seconds=_positive(seconds, "--seconds"),
        )
        _at_least_one(threads, "--threads")
    except SwarmgnnError as err:
        _fail(err)
    given = {"sizes": sizes, "depths": depths, "overhead_sizes": overhead_sizes, "seconds": seconds, "threads": threads}
    _run("models", quick, out, given, threads=threads, **opts)


@bench_app.command("flocking")
def flocking(
    quick: Quick = False,
    out: Annotated[Path, _out("flocking")] = Path("docs/results/bench_flocking.json"),
    seconds: Annotated[
        float | None,
        typer.Option(help=f"time budget per measured loop ({_default('flocking', 'seconds', ' s')})"),
    ] = None,
) -> None:
    """Point-mass flocking: env + policy robot-steps/s; sparse delayed aggregation vs dense operators.

    --quick runs 1 x 2,000 robots instead of 1 x 10,000 and aggregation at N = 100 and 1,000."""
    try:
        _check_out(out)
        opts = settings("flocking", quick, seconds=_positive(seconds, "--seconds"))
    except SwarmgnnError as err:
        _fail(err)
    _run("flocking", quick, out, {"seconds": seconds}, **opts)


@bench_app.command("render")
def render(
    quick: Quick = False,
    out: Annotated[Path, _out("render")] = Path("docs/results/bench_render.json"),
    seconds: Annotated[
        float | None,
        typer.Option(help=f"time budget per measured loop ({_default('render', 'seconds', ' s')})"),
    ] = None,
    sizes: Annotated[
        str | None, typer.Option(help=f"numbers of environments B ({_default('render', 'sizes')})")
    ] = None,
    threads: Annotated[int, typer.Option(help="torch threads")] = 1,
) -> None:
    """Robot-centred 64 x 64 images/s of sensors.robot_crops at each B (3 robots) vs VMAS's env.render."""
    _run_by_sizes("render", quick, out, seconds, sizes, threads)


@bench_app.command("task_allocation")
def task_allocation(
    quick: Quick = False,
    out: Annotated[Path, _out("task_allocation")] = Path("docs/results/bench_task_allocation.json"),
    seconds: Annotated[
        float | None,
        typer.Option(help=f"time budget per measured loop ({_default('task_allocation', 'seconds', ' s')})"),
    ] = None,
    sizes: Annotated[
        str | None, typer.Option(help=f"numbers of environments B ({_default('task_allocation', 'sizes')})")
    ] = None,
    threads: Annotated[int, typer.Option(help="torch threads")] = 1,
) -> None:
    """task_allocation env steps/s (step + graph) with graph vs image observations at each B."""
    _run_by_sizes("task_allocation", quick, out, seconds, sizes, threads)


@bench_app.command("coverage")
def coverage(
    quick: Quick = False,
    out: Annotated[Path, _out("coverage")] = Path("docs/results/bench_coverage.json"),
    seconds: Annotated[
        float | None,
        typer.Option(help=f"time budget per measurement ({_default('coverage', 'seconds', ' s')})"),
    ] = None,
    sizes: Annotated[
        str | None, typer.Option(help=f"numbers of environments B of the env ({_default('coverage', 'sizes')})")
    ] = None,
    depths: Annotated[
        str | None, typer.Option(help=f"core steps K of the GN policies ({_default('coverage', 'depths')})")
    ] = None,
    horizons: Annotated[
        str | None, typer.Option(help=f"the experts' planning horizons ({_default('coverage', 'horizons')})")
    ] = None,
    full_map_vrp_steps: Annotated[
        int | None,
        typer.Option(
            help=f"steps of the VRP experts on the full map, 0: none ({_default('coverage', 'full_map_vrp_steps')})"
        ),
    ] = None,
    episode_envs: Annotated[
        int | None,
        typer.Option(
            help=f"windows stepped together in the per-episode table ({_default('coverage', 'episode_envs')})"
        ),
    ] = None,
    threads: Annotated[int, typer.Option(help="torch threads")] = 1,
) -> None:
    """coverage: env steps/s (with and without graphs), GN policy latency on the 100-robot map, expert time per step."""
    try:
        _check_out(out)
        if full_map_vrp_steps is not None and full_map_vrp_steps < 0:
            raise ConfigError("--full-map-vrp-steps", f"must be an integer >= 0, got {full_map_vrp_steps}")
        opts = settings(
            "coverage",
            quick,
            seconds=_positive(seconds, "--seconds"),
            sizes=_ints(sizes, "--sizes"),
            depths=_ints(depths, "--depths"),
            horizons=_ints(horizons, "--horizons"),
            full_map_vrp_steps=full_map_vrp_steps,
            episode_envs=_at_least_one(episode_envs, "--episode-envs"),
        )
        _at_least_one(threads, "--threads")
    except SwarmgnnError as err:
        _fail(err)
    given = {
        "seconds": seconds,
        "sizes": sizes,
        "depths": depths,
        "horizons": horizons,
        "full_map_vrp_steps": full_map_vrp_steps,
        "episode_envs": episode_envs,
        "threads": threads,
    }
    _run("coverage", quick, out, given, threads=threads, **opts)


@bench_app.command("data_distribution")
def data_distribution(
    quick: Quick = False,
    out: Annotated[Path, _out("data_distribution")] = Path("docs/results/bench_data_distribution.json"),
    seconds: Annotated[
        float | None,
        typer.Option(help=f"time budget per measurement ({_default('data_distribution', 'seconds', ' s')})"),
    ] = None,
    sizes: Annotated[str | None, typer.Option(help=f"team sizes N ({_default('data_distribution', 'sizes')})")] = None,
    num_envs: Annotated[
        int | None,
        typer.Option(help=f"environments B of the batched env ({_default('data_distribution', 'num_envs')})"),
    ] = None,
    threads: Annotated[int, typer.Option(help="torch threads")] = 1,
) -> None:
    """data_distribution env robot-steps/s at each N (B environments) vs the per-robot numpy reference."""
    try:
        _check_out(out)
        opts = settings(
            "data_distribution",
            quick,
            seconds=_positive(seconds, "--seconds"),
            sizes=_ints(sizes, "--sizes"),
            num_envs=_at_least_one(num_envs, "--num-envs"),
        )
        _at_least_one(threads, "--threads")
    except SwarmgnnError as err:
        _fail(err)
    given = {"seconds": seconds, "sizes": sizes, "num_envs": num_envs, "threads": threads}
    _run("data_distribution", quick, out, given, threads=threads, **opts)


def _run_by_sizes(bench: str, quick: bool, out: Path, seconds: float | None, sizes: str | None, threads: int) -> None:
    """Check and run a benchmark whose options are `--seconds`, `--sizes` (numbers of environments) and
    `--threads`."""
    try:
        _check_out(out)
        opts = settings(bench, quick, seconds=_positive(seconds, "--seconds"), sizes=_ints(sizes, "--sizes"))
        _at_least_one(threads, "--threads")
    except SwarmgnnError as err:
        _fail(err)
    given = {"seconds": seconds, "sizes": sizes, "threads": threads}
    _run(bench, quick, out, given, sizes=opts["sizes"], seconds=opts["seconds"], threads=threads)
