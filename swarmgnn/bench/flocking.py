"""`swarmgnn bench flocking`: the point-mass flocking task's speed, and the sparse delayed
aggregation against the dense operator products of the original code, in one process.

1. Robot-steps per second of env + policy (the `delayed_filter` actor, K = 3, graph built
   every step, deterministic action) at B x N = 64 x 100 and 1 x 10,000, and of the env
   alone (zero actions) for comparison. Episodes last 1000 steps, as in training and
   evaluation, and restart with a reset inside the timed steps: with zero actions a team keeps
   its start velocities and spreads out, and its radius graph (a cell list over the team's
   extent) gets dearer the longer an episode runs.
2. Robot-steps per second of env + the centralized expert (`flocking_central`, what DAgger
   computes every step) at each (B, N) of `expert_sizes`, and the expert's share of that time
   (its `act` alone, timed on the same states). gym-flock's own figure comes from
   scripts/reference/compare_flocking_speed.sh, which runs both interleaved.
3. One step of K = 3 delayed levels (F = 6) for one environment at N = 100, 1,000, 5,000:
   sparse (`radius_edges` + scatter means over the edges, `swarmgnn.graphs.delayed`) against
   the dense reference (pairwise distances -> N x N row-normalized adjacency -> one dense
   product per level, as the original code did). Time per step and the bytes of what each
   keeps and builds per step: the level state, plus the edge list (sparse) or the N x N
   operator (dense). Both get the same positions and give the same levels (checked).
"""

from __future__ import annotations

import resource
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from swarmgnn.bench import machine, settings
from swarmgnn.bench.results import ResultFiles, heading, write_results
from swarmgnn.envs import make_task
from swarmgnn.experiment.timing import timed_calls
from swarmgnn.experts import EXPERTS
from swarmgnn.graphs import radius_edges
from swarmgnn.graphs.delayed import DelayedAggregation, dense_delayed_step
from swarmgnn.models.actor_critic import build_actor_critic

LEVELS = 3
FEATURES = 6
EPISODE_STEPS = 1000
FULL = settings.FULL["flocking"]


def _flocking_env(num_envs: int, n_agents: int) -> Any:
    return make_task(
        "point_flocking", num_envs=num_envs, n_agents=n_agents, seed=0, max_steps=EPISODE_STEPS, levels=LEVELS
    )


def rollout_speed(num_envs: int, n_agents: int, seconds: float) -> dict[str, Any]:
    """Robot-steps/s of the env with the `delayed_filter` policy, and of the env alone."""
    env = _flocking_env(num_envs, n_agents)
    b = env.graph_builder
    policy = build_actor_critic(env.action_space, b.node_dim, b.edge_dim, {"actor": {"backbone": "delayed_filter"}})
    state = {"obs": env.reset(seed=0)}
    zeros = torch.zeros(num_envs, n_agents, 2)

    @torch.no_grad()
    def with_policy() -> None:
        actions = policy.act(env.graph_builder(state["obs"]), deterministic=True)
        state["obs"] = env.step(actions).obs

    def env_only() -> None:
        env.step(zeros)

    steps_p, t_p = timed_calls(with_policy, seconds)
    steps_e, t_e = timed_calls(env_only, seconds)
    resets, t_r = timed_calls(lambda: env.reset(seed=1), 0.0, min_iters=3)
    robots = num_envs * n_agents
    return {
        "num_envs": num_envs,
        "n_agents": n_agents,
        "policy_robot_steps_per_s": robots * steps_p / t_p,
        "env_only_robot_steps_per_s": robots * steps_e / t_e,
        "reset_s": t_r / resets,
    }


def expert_speed(num_envs: int, n_agents: int, seconds: float) -> dict[str, Any]:
    """Robot-steps/s of the env stepped with `flocking_central`'s actions, and the share of that
    time the expert's `act` takes."""
    env = _flocking_env(num_envs, n_agents)
    expert = EXPERTS.get("flocking_central")(env.action_space, 0)
    env.reset(seed=0)

    @torch.no_grad()
    def with_expert() -> None:
        env.step(expert.act(env.state()))

    def expert_only() -> None:
        expert.act(env.state())

    steps, elapsed = timed_calls(with_expert, seconds)
    calls, expert_elapsed = timed_calls(expert_only, seconds)
    robots = num_envs * n_agents
    step_s, act_s = elapsed / steps, expert_elapsed / calls
    return {
        "num_envs": num_envs,
        "n_agents": n_agents,
        "expert_robot_steps_per_s": robots / step_s,
        "expert_ms": 1000 * act_s,
        "expert_share": act_s / step_s,
    }


def _dense_operator(pos: Tensor, radius: float) -> Tensor:
    """The original code's operator: `[B, N, N]` adjacency from all pairwise differences
    (`diff = x_i - x_j`, `[B, N, N, 2]`, as `radius_edges` compares squared distances), rows normalized."""
    n = pos.shape[1]
    diff = pos.unsqueeze(2) - pos.unsqueeze(1)
    adj = ((diff * diff).sum(-1) <= radius * radius).float()
    adj[:, torch.arange(n), torch.arange(n)] = 0.0
    return adj / adj.sum(-1, keepdim=True).clamp_min(1.0)


def _nbytes(*tensors: Tensor) -> int:
    return sum(t.numel() * t.element_size() for t in tensors)


def aggregation_speed(n_agents: int, seconds: float, radius: float = 1.0) -> dict[str, Any]:
    """One step of delayed aggregation, sparse vs dense, for one environment of `n_agents` robots."""
    g = torch.Generator().manual_seed(n_agents)
    env = make_task("point_flocking", num_envs=1, n_agents=n_agents, seed=0, comm_range=radius, levels=1)
    env.reset(seed=0)
    pos = env.state()["pos"]
    x = torch.randn(1, n_agents, FEATURES, generator=g)
    sparse = DelayedAggregation(LEVELS, 1, n_agents, FEATURES)
    sparse.state = torch.randn(1, n_agents, LEVELS, FEATURES, generator=g)
    dense_state = sparse.state.clone()

    edges = radius_edges(pos, radius)
    operator = _dense_operator(pos, radius)
    check = DelayedAggregation(LEVELS, 1, n_agents, FEATURES)
    check.state = dense_state.clone()
    torch.testing.assert_close(
        check.step(x, edges), dense_delayed_step(dense_state, x, operator).reshape(1, n_agents, -1)
    )

    def sparse_step() -> None:
        sparse.state = dense_state  # same input every call
        sparse.step(x, radius_edges(pos, radius))

    def dense_step() -> None:
        dense_delayed_step(dense_state, x, _dense_operator(pos, radius))

    def sparse_aggregate_only() -> None:
        sparse.state = dense_state
        sparse.step(x, edges)

    def dense_aggregate_only() -> None:
        dense_delayed_step(dense_state, x, operator)

    out: dict[str, Any] = {"n_agents": n_agents, "edges": int(edges.shape[1]), "levels": LEVELS, "features": FEATURES}
    for name, fn in (
        ("sparse", sparse_step),
        ("dense", dense_step),
        ("sparse_given_graph", sparse_aggregate_only),
        ("dense_given_operator", dense_aggregate_only),
    ):
        calls, elapsed = timed_calls(fn, seconds)
        out[f"{name}_ms"] = 1000 * elapsed / calls
    state_bytes = _nbytes(dense_state)
    out["sparse_bytes"] = state_bytes + _nbytes(edges)
    out["dense_bytes"] = state_bytes + _nbytes(operator) * 3  # the [N, N, 2] differences and the operator
    out["speedup"] = out["dense_ms"] / out["sparse_ms"]
    out["memory_ratio"] = out["dense_bytes"] / out["sparse_bytes"]
    return out


def run_bench(
    seconds: float = FULL["seconds"],
    rollout_sizes: tuple[tuple[int, int], ...] = FULL["rollout_sizes"],
    aggregation_sizes: tuple[int, ...] = FULL["aggregation_sizes"],
    expert_sizes: tuple[tuple[int, int], ...] = FULL["expert_sizes"],
) -> dict[str, Any]:
    """Env + policy speed at each (B, N) of `rollout_sizes`, env + centralized expert at each of
    `expert_sizes`, and sparse vs dense aggregation at each N of `aggregation_sizes`, on one torch
    thread; `seconds` is the budget of one measured loop."""
    torch.set_num_threads(1)
    torch.manual_seed(0)
    results: dict[str, Any] = {
        "machine": machine.machine_info(),
        "levels": LEVELS,
        "rollout": [],
        "expert": [],
        "aggregation": [],
    }
    for b, n in rollout_sizes:
        results["rollout"].append(rollout_speed(b, n, seconds))
    for b, n in expert_sizes:
        results["expert"].append(expert_speed(b, n, seconds))
    for n in aggregation_sizes:
        results["aggregation"].append(aggregation_speed(n, seconds))
    machine.finish(results["machine"])
    results["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return results


def write(results: dict[str, Any], out: Path, command: str | None = None) -> list[Path]:
    """Write `out` (JSON) and the Markdown tables beside it.

    The page shows `command`, by default `swarmgnn bench flocking --out OUT`.
    """
    return write_results(results, out, markdown, command or f"swarmgnn bench flocking --out {out}")


def markdown(results: dict[str, Any], files: ResultFiles, command: str) -> str:
    """The page `files.markdown`: the env + policy table and the aggregation table."""
    lines = [
        *heading("flocking", command, files),
        machine.describe(results["machine"]),
        "",
        "## Env + policy (K = 3 `delayed_filter` actor, graph built every step)",
        "",
        "| B x N | robot-steps/s, env + policy | robot-steps/s, env alone | reset (s) |",
        "|---|---|---|---|",
    ]
    for r in results["rollout"]:
        lines.append(
            f"| {r['num_envs']} x {r['n_agents']:,} | {r['policy_robot_steps_per_s']:,.0f} | "
            f"{r['env_only_robot_steps_per_s']:,.0f} | {r['reset_s']:.3f} |"
        )
    lines += [
        "",
        "Episodes of 1000 steps, reset inside the timing. The env alone steps zero actions: its team keeps",
        "its start velocities and spreads out over an episode, so its radius graph (a cell list over the",
        "team's extent) costs more than a flock's; the expert's rows below keep the team together.",
    ]
    lines += [
        "",
        "## Env + centralized expert (`flocking_central`, as DAgger runs it every step)",
        "",
        "| B x N | robot-steps/s, env + expert | expert ms per call | expert's share of the step |",
        "|---|---|---|---|",
    ]
    for r in results["expert"]:
        lines.append(
            f"| {r['num_envs']} x {r['n_agents']:,} | {r['expert_robot_steps_per_s']:,.0f} | "
            f"{r['expert_ms']:.3f} | {100 * r['expert_share']:.0f}% |"
        )
    lines += [
        "",
        "The expert reads the sums over the communication edges that the env computes with its",
        "observation, in the same pass over the edges (`comm_dv_sum`, `comm_grad_sum` in `state()`),",
        "so they count in the step, not in the expert's share. gym-flock's speed on the same machine:",
        "scripts/reference/compare_flocking_speed.sh (both interleaved).",
        "",
        "## Delayed aggregation: sparse vs the dense operator (one env, K = 3, F = 6, r = 1)",
        "",
        "| N | edges | sparse (ms) | dense (ms) | speed-up | sparse given graph (ms) | dense given operator (ms) "
        "| sparse bytes | dense bytes | memory ratio |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results["aggregation"]:
        lines.append(
            f"| {r['n_agents']:,} | {r['edges']:,} | {r['sparse_ms']:.3f} | {r['dense_ms']:.3f} | "
            f"{r['speedup']:.1f}x | {r['sparse_given_graph_ms']:.3f} | {r['dense_given_operator_ms']:.3f} | "
            f"{r['sparse_bytes']:,} | {r['dense_bytes']:,} | {r['memory_ratio']:.0f}x |"
        )
    lines += [
        "",
        "A step includes building the graph from positions (sparse: the cell-list radius graph;",
        "dense: all pairwise distances and the normalized N x N adjacency) and the K - 1",
        "aggregations; the `given` columns time the aggregation alone. Bytes: the level state",
        "`[N, K, F]` plus the edge list `[2, E]` (sparse) or the `[N, N, 2]` pairwise differences and",
        "the N x N operator (dense), float32.",
        f"Peak RSS of the process: {results['peak_rss_mb']:.0f} MB.",
        "",
    ]
    return "\n".join(lines)
