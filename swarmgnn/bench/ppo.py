"""`swarmgnn bench ppo`: environment-steps per second of PPO's batched collection and updates.

On T1 (go to position, 5 robots, one torch thread) with the GAT actor-critic of
`configs/ppo_t1_ippo.yaml`, at several B. Collection is one `collect` of `rollout_steps`
batched steps (env step + graph build + policy + critic); its in-process reference is the
same env stepped with random actions and no network (so the ratio is the share of time the
env itself takes). Updates are one epoch over such a rollout in minibatches of
`minibatch_size` env-steps (graph rebuild + forward + backward + Adam).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch

from swarmgnn.algos.ppo import PPO, PPOConfig
from swarmgnn.algos.rollout import collect
from swarmgnn.bench import machine, settings
from swarmgnn.bench.results import ResultFiles, heading, write_results
from swarmgnn.envs import make_task
from swarmgnn.experiment.timing import timed_calls
from swarmgnn.models.actor_critic import build_actor_critic

N_AGENTS = 5
MODEL = {
    "actor": {"backbone": "gnn", "conv": "gat", "hidden": [32, 32]},
    "critic": None,
    "critic_mode": "ippo",
    "head": {"hidden": [32]},
    "value_hidden": [32],
}
FULL = settings.FULL["ppo"]


def bench_size(num_envs: int, rollout_steps: int, minibatch_size: int, seconds: float) -> dict[str, float]:
    """Collection, env-only and update env-steps/s at B = `num_envs`."""
    torch.manual_seed(0)
    env = make_task("go_to_position", num_envs=num_envs, n_agents=N_AGENTS, seed=0, shared_reward=False)
    b = env.graph_builder
    policy = build_actor_critic(env.action_space, b.node_dim, b.edge_dim, MODEL)
    config = PPOConfig(rollout_steps=rollout_steps, epochs=1, minibatch_size=minibatch_size, lr_schedule="constant")
    ppo = PPO(env, policy, config)
    ppo.start(0)
    steps = rollout_steps * num_envs
    state: dict[str, Any] = {}

    def collect_once() -> None:
        state["rollout"], ppo.obs, _ = collect(env, policy, ppo.obs, rollout_steps)

    def env_only() -> None:
        for _ in range(rollout_steps):
            env.step(env.action_space.sample((num_envs, N_AGENTS)))

    calls, elapsed = timed_calls(collect_once, seconds, min_iters=2)
    collect_rate = calls * steps / elapsed
    calls, elapsed = timed_calls(env_only, seconds, min_iters=2)
    env_rate = calls * steps / elapsed
    calls, elapsed = timed_calls(lambda: ppo.update(state["rollout"]), seconds, min_iters=2)
    update_rate = calls * steps / elapsed
    return {
        "num_envs": num_envs,
        "rollout_steps": rollout_steps,
        "minibatch_size": minibatch_size,
        "collect_env_steps_per_s": collect_rate,
        "env_only_env_steps_per_s": env_rate,
        "collect_vs_env_only": collect_rate / env_rate,
        "update_env_steps_per_s": update_rate,
        "update_robot_samples_per_s": update_rate * N_AGENTS,
        "iteration_env_steps_per_s": 1.0 / (1.0 / collect_rate + 1.0 / update_rate),
    }


def run_bench(
    sizes: tuple[int, ...] = FULL["sizes"],
    rollout_steps: int = 16,
    minibatch_size: int = 800,
    seconds: float = FULL["seconds"],
) -> dict[str, Any]:
    """Collection and update speed at each B; machine and load average recorded before and after."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        info = machine.machine_info()
        rows = [bench_size(b, rollout_steps, minibatch_size, seconds) for b in sizes]
        machine.finish(info)
    finally:
        torch.set_num_threads(threads)
    return {
        "machine": info,
        "task": "go_to_position",
        "n_agents": N_AGENTS,
        "model": MODEL,
        "rows": rows,
    }


def write(results: dict[str, Any], out: Path, command: str | None = None) -> list[Path]:
    """Write `out` (JSON) and the Markdown tables beside it.

    The page shows `command`, by default `swarmgnn bench ppo --out OUT`.
    """
    return write_results(results, out, markdown, command or f"swarmgnn bench ppo --out {out}")


def markdown(results: dict[str, Any], files: ResultFiles, command: str) -> str:
    """The page `files.markdown`: the machine and one table row per B."""
    lines = [
        *heading("ppo", command, files),
        f"T1 (go to position), {results['n_agents']} robots, GAT actor + GAT critic (2 x 32), 1 torch thread.",
        machine.describe(results["machine"]),
        "",
        "Env-steps per second (one env-step = one step of one environment = N robot samples). Collection:",
        "`collect` over `rollout_steps` batched steps (env + graph + actor + critic). Env only: the same",
        "env stepped with random actions, no network (in-process reference). Update: one epoch over the",
        "rollout in minibatches of `minibatch_size` env-steps. Iteration: collection and one epoch together.",
        "",
        "| B | collect env-steps/s | env only env-steps/s | collect / env only | update env-steps/s "
        "| update robot-samples/s | iteration env-steps/s (1 epoch) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in results["rows"]:
        lines.append(
            f"| {r['num_envs']} | {r['collect_env_steps_per_s']:.0f} | {r['env_only_env_steps_per_s']:.0f} "
            f"| {r['collect_vs_env_only']:.2f} | {r['update_env_steps_per_s']:.0f} "
            f"| {r['update_robot_samples_per_s']:.0f} | {r['iteration_env_steps_per_s']:.0f} |"
        )
    lines += [
        "",
        "Against BenchMARL's MAPPO on VMAS navigation, both sides measured in turns in one run: "
        "[ppo_vs_benchmarl.md](ppo_vs_benchmarl.md) (`bash scripts/benchmarl_compare.sh`).",
        *benchmarl_lines(files.json.parent / BENCHMARL_RESULTS),
        "",
    ]
    return "\n".join(lines)


BENCHMARL_RESULTS = "ppo_vs_benchmarl.json"  # what scripts/benchmarl_compare.py writes beside this page


def benchmarl_lines(path: Path) -> list[str]:
    """The iteration frames/s of both sides from the BenchMARL comparison's JSON at `path`, when
    there is one (its `speed` part), with when it was measured; nothing otherwise."""
    try:
        speed = json.loads(path.read_text()).get("speed")
    except (OSError, ValueError):
        return []
    if not speed:
        return []
    lines = [
        "",
        f"Its iteration figures (frames/s, one thread each), measured {speed['uptime_before'].split(' up ')[0]} "
        f"UTC; load before: {speed['uptime_before'].split('load average: ')[-1]}"
        + (f". {speed['note']}" if speed.get("note") else "."),
        "",
        "| model | B | swarmgnn | BenchMARL | swarmgnn / BenchMARL |",
        "|---|---|---|---|---|",
    ]
    for row in speed["rows"]:
        lines.append(
            f"| {row.get('label', row['model'])} | {row['num_envs']} "
            f"| {row['swarmgnn']['iteration_frames_per_s']:.0f} | {row['benchmarl']['iteration_frames_per_s']:.0f} "
            f"| **{row['iteration_ratio']:.2f}** |"
        )
    return lines
