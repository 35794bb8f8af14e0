"""`swarmgnn bench coverage`: the coverage task's env, its GN policies and its experts, timed.

Three tables, each with ratios against a reference measured in the same process:

- env: `coverage` with its defaults (windows of the real map, 4 robots) at B environments,
  uniformly random slots (drawn before the timed loop); one timed step is `env.step(actions)`
  alone, or that plus `env.graph_builder(obs)` of the new observation (what a learner does per
  step). Ratio: the graph env's steps/s over the bare env's at the same B.
- policy: the actor of `actor_critic` with a `graphnet` backbone (latent 16, 3-layer MLPs,
  `out_dim` 16, head [16]; GN-MLP and GN-Linear cores, K core steps) on the 100-robot full map
  (one environment, 5,659 waypoints), untrained weights. `act_ms`: `net.act(graph,
  deterministic=True)` on a built graph; `ms_per_step`: the graph build plus that, one control
  step of the whole team. Ratios: each expert's ms per step on the same map over the policy's
  ("the policy is X times faster").
- episodes: the same GN policies, untrained, in `episode_envs` windows of 4 robots stepped together
  (the setting of `swarmgnn eval`) for one episode of `max_steps` steps, the robots moved by the
  greedy expert: graph build, act and env step; ms per episode is their time over the B
  environments. The act runs the backbone on the head's receptive field (`GraphNet.forward_at`,
  what `net.act` does) and, as the reference, on the whole graph. Ratios: whole graph over
  receptive field, and the VRP experts' ms per episode (ms per env-step in the windows x
  `max_steps`, at horizon K where measured) over the policy's.
- experts: `coverage_greedy`, `vrp_ortools` and `vrp_pyvrp` acting in `TEAM_ENVS` windows with
  `TEAM_ROBOTS` robots at each planning horizon for `window_expert_steps` steps (the full settings:
  one whole episode, so their ms per env-step times the steps is their time per episode), and on
  the 100-robot map at `FULL_MAP_HORIZON`
  (the VRP experts there only for `full_map_vrp_steps` steps: an OR-Tools solve takes tens of
  seconds). The env steps with the expert's slots between timed `expert.act(env.state())` calls;
  the solver's own time (`solve_seconds`, `solves`) comes from the expert. Ratio: ms per step over
  the greedy expert's in the same setting.
"""

from __future__ import annotations

import importlib.metadata
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch

from swarmgnn.bench import machine, settings
from swarmgnn.bench.results import ResultFiles, heading, ratio_text, write_results
from swarmgnn.core.env import Expert, TeamEnv
from swarmgnn.core.spaces import ActionSpace
from swarmgnn.envs import make_task
from swarmgnn.experiment.timing import timed_calls
from swarmgnn.experts.coverage import greedy
from swarmgnn.experts.routing import vrp_ortools, vrp_pyvrp
from swarmgnn.models import build_model
from swarmgnn.models.actor_critic import ActorCritic, robot_rows

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FULL = settings.FULL["coverage"]
PACKAGES = ("torch_geometric", "ortools", "pyvrp")
PRESET_ACTIONS = 16  # random slot tensors cycled through in the timed env loop
TEAM_ENVS, TEAM_ROBOTS = 16, 4  # the experts' window setting
FULL_MAP = {"n_agents": 100, "window": 1.0, "perimeter": 12, "max_steps": 50}  # 5,659 waypoints
FULL_MAP_HORIZON = 19
CORES = {"GN-MLP": "mlp", "GN-Linear": "linear"}
EXPERT_FACTORIES: dict[str, Callable[[ActionSpace, int], Expert]] = {
    "coverage_greedy": greedy,
    "vrp_ortools": vrp_ortools,
    "vrp_pyvrp": vrp_pyvrp,
}
REFERENCE_EXPERT = "coverage_greedy"
VRP_EXPERTS = ("vrp_ortools", "vrp_pyvrp")


def model_options(core: str, steps: int) -> dict[str, Any]:
    """The `actor_critic` options of a GN policy with `core` ("mlp" or "linear") and K = `steps`."""
    actor = {"backbone": "graphnet", "core": core, "latent": 16, "mlp_layers": 3, "steps": steps, "out_dim": 16}
    return {"actor": actor, "critic": "shared", "head": {"hidden": [16]}}


def full_map_env(horizon: int | None = None) -> TeamEnv:
    """One environment of the whole map with 100 robots (experts plan `horizon` hops)."""
    return make_task("coverage", num_envs=1, seed=0, horizon=horizon, **FULL_MAP)


def bench_env(num_envs: int, with_graph: bool, seconds: float) -> dict[str, Any]:
    """Env steps/s of B = `num_envs` windows, random slots, with or without the observation graph."""
    env = make_task("coverage", num_envs=num_envs, seed=0)
    env.reset(seed=0)
    generator = torch.Generator().manual_seed(0)
    shape = (num_envs, env.n_agents)
    actions = [env.action_space.sample(shape, generator=generator) for _ in range(PRESET_ACTIONS)]
    counter = [0]

    def step() -> None:
        result = env.step(actions[counter[0] % PRESET_ACTIONS])
        if with_graph:
            env.graph_builder(result.obs)
        counter[0] += 1

    calls, elapsed = timed_calls(step, seconds, min_iters=3)
    return {
        "num_envs": num_envs,
        "n_robots": env.n_agents,
        "graph": with_graph,
        "ms_per_step": elapsed / calls * 1e3,
        "steps_per_s": calls * num_envs / elapsed,
    }


@torch.no_grad()
def bench_policy(name: str, steps: int, seconds: float) -> dict[str, Any]:
    """Latency of the `name` GN policy with K = `steps` on the 100-robot full map."""
    env = full_map_env()
    obs = env.reset(seed=0)
    builder = env.graph_builder
    net = build_model(
        "actor_critic", builder.node_dim, builder.edge_dim, env.action_space, model_options(CORES[name], steps)
    )
    net.eval()
    graph = builder(obs)
    calls, elapsed = timed_calls(lambda: net.act(graph, deterministic=True), seconds, min_iters=3)
    step_calls, step_elapsed = timed_calls(lambda: net.act(builder(obs), deterministic=True), seconds, min_iters=3)
    return {
        "model": name,
        "K": steps,
        "n_robots": env.n_agents,
        "nodes": int(graph.x.shape[0]),
        "edges": int(graph.edge_index.shape[1]),
        "params": sum(p.numel() for p in net.parameters()),
        "act_ms": elapsed / calls * 1e3,
        "ms_per_step": step_elapsed / step_calls * 1e3,
    }


def whole_graph_act(net: ActorCritic, graph: Any) -> torch.Tensor:
    """`net.act(graph, deterministic=True)` with the backbone run on every node and edge (the reference)."""
    node_h = net.actor_backbone(graph)
    return net.head.mode(net.head(robot_rows(node_h, graph.agent_index), graph, node_h))


@torch.no_grad()
def bench_episodes(name: str, steps: int, num_envs: int) -> dict[str, Any]:
    """ms per episode of the `name` GN policy with K = `steps` in `num_envs` windows stepped together,
    acting on its receptive field and on the whole graph. The robots move as the greedy expert
    moves them (an untrained policy keeps its robots together, which would shrink the receptive
    field below a trained team's); each step times the graph build, the policy's act on it and
    the env step, not the greedy expert's own act."""
    env = make_task("coverage", num_envs=num_envs, seed=0)
    builder = env.graph_builder
    net = build_model(
        "actor_critic", builder.node_dim, builder.edge_dim, env.action_space, model_options(CORES[name], steps)
    )
    net.eval()
    acts = {
        "receptive": lambda graph: net.act(graph, deterministic=True),
        "whole": lambda graph: whole_graph_act(net, graph),
    }
    team = greedy(env.action_space, 0)
    ms, nodes = {}, 0
    for path, act in acts.items():
        obs = env.reset(seed=0)
        nodes = int(builder(obs).num_nodes)
        elapsed = 0.0
        for _ in range(env.max_steps):
            slots = team.act(env.state())
            start = time.perf_counter()
            act(builder(obs))
            obs = env.step(slots).obs
            elapsed += time.perf_counter() - start
        ms[path] = elapsed / num_envs * 1e3
    return {
        "model": name,
        "K": steps,
        "num_envs": num_envs,
        "n_robots": env.n_agents,
        "max_steps": env.max_steps,
        "nodes_per_env": nodes / num_envs,
        "ms_per_episode": ms["receptive"],
        "whole_graph_ms_per_episode": ms["whole"],
        "vs_whole_graph": ms["whole"] / ms["receptive"],
    }


def bench_expert(name: str, env: TeamEnv, setting: str, seconds: float, max_steps: int | None = None) -> dict[str, Any]:
    """ms per `expert.act(env.state())` of expert `name` in `env` over at least two steps and
    `seconds` (at most `max_steps` steps where given); the env steps with its slots in between."""
    expert = EXPERT_FACTORIES[name](env.action_space, 0)
    env.reset(seed=0)
    acting, steps, limit = 0.0, 0, max_steps or env.max_steps
    while steps < min(2, limit) or (acting < seconds and steps < limit):
        state = env.state()
        start = time.perf_counter()
        actions = expert.act(state)
        acting += time.perf_counter() - start
        env.step(actions)
        steps += 1
    solves = getattr(expert, "solves", None)
    solve_seconds = getattr(expert, "solve_seconds", None)
    return {
        "expert": name,
        "setting": setting,
        "num_envs": env.num_envs,
        "n_robots": env.n_agents,
        "horizon": int(env.state()["horizon"][0]),
        "steps": steps,
        "ms_per_step": acting / steps * 1e3,
        "ms_per_env_step": acting / steps / env.num_envs * 1e3,
        "solves": solves,
        "failures": getattr(expert, "failures", None),
        "solve_ms_per_solve": solve_seconds / solves * 1e3 if solves else None,
        "solve_share": solve_seconds / acting if solve_seconds is not None and acting > 0 else None,
    }


def _experts(
    horizons: tuple[int, ...], seconds: float, full_map_vrp_steps: int, window_steps: int
) -> list[dict[str, Any]]:
    """The expert rows: every expert at each horizon in the windows (`window_steps` steps), then on the full map."""
    rows = []
    for horizon in horizons:
        env = make_task("coverage", num_envs=TEAM_ENVS, n_agents=TEAM_ROBOTS, seed=0, horizon=horizon)
        rows += [bench_expert(name, env, "windows", math.inf, max_steps=window_steps) for name in EXPERT_FACTORIES]
    env = full_map_env(FULL_MAP_HORIZON)
    rows.append(bench_expert(REFERENCE_EXPERT, env, "full map", seconds))
    if full_map_vrp_steps > 0:
        rows += [
            bench_expert(name, env, "full map", 0.0, max_steps=full_map_vrp_steps)
            for name in EXPERT_FACTORIES
            if name != REFERENCE_EXPERT
        ]
    reference = {(r["setting"], r["horizon"]): r["ms_per_step"] for r in rows if r["expert"] == REFERENCE_EXPERT}
    for row in rows:
        row["vs_greedy"] = row["ms_per_step"] / reference[(row["setting"], row["horizon"])]
    return rows


def run_bench(
    sizes: tuple[int, ...] = FULL["sizes"],
    seconds: float = FULL["seconds"],
    depths: tuple[int, ...] = FULL["depths"],
    horizons: tuple[int, ...] = FULL["horizons"],
    full_map_vrp_steps: int = FULL["full_map_vrp_steps"],
    episode_envs: int = FULL["episode_envs"],
    window_expert_steps: int = FULL["window_expert_steps"],
    threads: int = 1,
) -> dict[str, Any]:
    """The env, policy and expert tables with their ratios; machine and load recorded."""
    with machine.torch_threads(threads):
        info = machine.machine_info(PACKAGES)
        info["pyvrp"] = info["pyvrp"] or importlib.metadata.version("pyvrp")  # the module has no __version__
        env_rows = [bench_env(b, with_graph, seconds) for b in sizes for with_graph in (False, True)]
        policy_rows = [bench_policy(name, k, seconds) for name in CORES for k in depths]
        episode_rows = [bench_episodes(name, k, episode_envs) for name in CORES for k in depths]
        expert_rows = _experts(horizons, seconds, full_map_vrp_steps, window_expert_steps)
        machine.finish(info)
    bare = {r["num_envs"]: r["steps_per_s"] for r in env_rows if not r["graph"]}
    for row in env_rows:
        row["vs_bare_env"] = row["steps_per_s"] / bare[row["num_envs"]]
    on_map = {r["expert"]: r["ms_per_step"] for r in expert_rows if r["setting"] == "full map"}
    for row in policy_rows:
        for name in EXPERT_FACTORIES:
            row[f"faster_than_{name}"] = on_map[name] / row["ms_per_step"] if name in on_map else None
    per_env_step = {(r["expert"], r["horizon"]): r["ms_per_env_step"] for r in expert_rows if r["setting"] == "windows"}
    for row in episode_rows:
        for name in VRP_EXPERTS:
            expert_ms = per_env_step.get((name, row["K"]))
            row[f"faster_than_{name}"] = (
                None if expert_ms is None else expert_ms * row["max_steps"] / row["ms_per_episode"]
            )
    return {
        "machine": info,
        "threads": threads,
        "seconds": seconds,
        "full_map": {**FULL_MAP, "horizon": FULL_MAP_HORIZON, "vrp_steps": full_map_vrp_steps},
        "env": env_rows,
        "policy": policy_rows,
        "episodes": episode_rows,
        "experts": expert_rows,
    }


def write(results: dict[str, Any], out: Path, command: str | None = None) -> list[Path]:
    """Write `out` (JSON), the Markdown tables and the figure beside it (`command` shown on the page)."""
    return write_results(results, out, markdown, command or f"swarmgnn bench coverage --out {out}", figure=figure)


def _number(value: float | None, digits: int = 2, suffix: str = "") -> str:
    return "-" if value is None else f"{value:,.{digits}f}{suffix}"


def markdown(results: dict[str, Any], files: ResultFiles, command: str) -> str:
    """The page `files.markdown`: the machine, then the env, policy and expert tables and the figure."""
    m = results["machine"]
    team = results["full_map"]
    lines = [
        *heading("coverage", command, files),
        machine.describe(m, PACKAGES),
        f"torch threads: {results['threads']}; time budget per measurement {results['seconds']:g} s.",
        "",
    ]
    if machine.busy(m):
        lines += ["**The machine was busy** while this ran: absolute times are inflated and noisy.", ""]
    lines += [
        "## Env steps/s",
        "",
        "`coverage` with its defaults (windows of the real map, 4 robots), uniformly random slots; one step is",
        "`env.step`, or that plus `env.graph_builder` of the new observation.",
        "",
        "| B | graph | ms per step | env steps/s | vs bare env |",
        "|---|---|---|---|---|",
    ]
    for r in results["env"]:
        lines.append(
            f"| {r['num_envs']} | {'yes' if r['graph'] else 'no'} | {r['ms_per_step']:.2f} "
            f"| {r['steps_per_s']:,.0f} | {ratio_text(r['vs_bare_env'])} |"
        )
    lines += [
        "",
        f"## Policy latency on the full map ({team['n_agents']} robots, one environment)",
        "",
        "`actor_critic` with a `graphnet` actor (latent 16, 3-layer MLPs, out_dim 16, head [16]), untrained;",
        "act: `net.act(graph, deterministic=True)` on a built graph; per step: the graph build plus that.",
        f"Faster than: the expert's ms per step on the same map (horizon {team['horizon']}) over the policy's.",
        "",
        "| model | K | nodes | edges | params | act (ms) | per step (ms) | faster than greedy "
        "| faster than vrp_ortools | faster than vrp_pyvrp |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results["policy"]:
        ratios = [ratio_text(r[f"faster_than_{name}"]) for name in EXPERT_FACTORIES]
        lines.append(
            f"| {r['model']} | {r['K']} | {r['nodes']:,} | {r['edges']:,} | {r['params']:,} | {r['act_ms']:.2f} "
            f"| {r['ms_per_step']:.2f} | " + " | ".join(ratios) + " |"
        )
    lines += episode_table(results.get("episodes", []))
    vrp_steps = f"for {team['vrp_steps']} steps" if team["vrp_steps"] else "not run"
    lines += [
        "",
        "## Experts",
        "",
        f"windows: {TEAM_ENVS} environments of {TEAM_ROBOTS} robots; full map: one of {team['n_agents']} robots",
        f"(the VRP experts there {vrp_steps}). Per step: one `expert.act(env.state())` for all environments;",
        "per env-step: that over B. Solver: the expert's own `solve_seconds` over its `solves`; share: of the",
        "acting time.",
        "",
        "| expert | setting | B | N | horizon | steps | ms per step | ms per env-step | solves | failures "
        "| solver ms per solve | solver share | vs greedy |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results["experts"]:
        lines.append(
            f"| {r['expert']} | {r['setting']} | {r['num_envs']} | {r['n_robots']} | {r['horizon']} | {r['steps']} "
            f"| {r['ms_per_step']:,.2f} | {r['ms_per_env_step']:,.2f} | {_number(r['solves'], 0)} "
            f"| {_number(r['failures'], 0)} | {_number(r['solve_ms_per_solve'])} "
            f"| {_number(None if r['solve_share'] is None else 100 * r['solve_share'], 0, '%')} "
            f"| {ratio_text(r['vs_greedy'])} |"
        )
    if files.png is not None:
        lines += ["", f"![policy latency vs K]({files.png.name})"]
    return "\n".join(lines) + "\n"


def _ratio_or_dash(value: float | None) -> str:
    return "-" if value is None else ratio_text(value)


def episode_table(rows: list[dict[str, Any]]) -> list[str]:
    """The per-episode table of the policies in windows (empty where the results have none)."""
    if not rows:
        return []
    first = rows[0]
    lines = [
        "",
        f"## Policy time per episode in windows ({first['num_envs']} environments of {first['n_robots']} robots)",
        "",
        f"The same policies, untrained, for one episode of {first['max_steps']} steps in {first['num_envs']} windows",
        "stepped together, the robots moved by the greedy expert (untrained, they would stay together);",
        "ms per episode: the graph builds, the policy's acts and the env steps over the environments.",
        "Receptive field: the backbone computes only what the head reads (`net.act`); whole graph: every",
        "node and edge (the reference). Faster than: the VRP expert's ms per env-step in the windows at",
        "horizon K, times the steps, over the policy's ms per episode (- where that horizon was not measured).",
        "",
        "| model | K | waypoints + robots per env | ms per episode | whole graph (ms) | vs whole graph "
        "| faster than vrp_ortools | faster than vrp_pyvrp |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ratios = [_ratio_or_dash(r[f"faster_than_{name}"]) for name in VRP_EXPERTS]
        lines.append(
            f"| {r['model']} | {r['K']} | {r['nodes_per_env']:.0f} | {r['ms_per_episode']:.1f} "
            f"| {r['whole_graph_ms_per_episode']:.1f} | {ratio_text(r['vs_whole_graph'])} | "
            + " | ".join(ratios)
            + " |"
        )
    return lines


def figure(results: dict[str, Any]) -> Figure:
    """The policies' ms per step against K on the full map, with the experts' ms per step there."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 4), dpi=110)
    ax = fig.subplots()
    for name in CORES:
        rows = sorted((r for r in results["policy"] if r["model"] == name), key=lambda r: r["K"])
        ax.plot([r["K"] for r in rows], [r["ms_per_step"] for r in rows], marker="o", label=name)
    for r in results["experts"]:
        if r["setting"] == "full map":
            ax.axhline(r["ms_per_step"], linestyle="--", color="0.4" if r["expert"] == REFERENCE_EXPERT else "0.7")
            ax.annotate(r["expert"], (0.01, r["ms_per_step"]), xycoords=("axes fraction", "data"), fontsize=8)
    depths = sorted({r["K"] for r in results["policy"]})
    ax.set(yscale="log", xlabel="core steps K", ylabel="ms per step (graph + act)", xticks=depths)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    team = results["full_map"]
    ax.set_title(f"coverage, full map, {team['n_agents']} robots; {results['machine']['torch_threads']} thread(s)")
    fig.tight_layout()
    return fig
