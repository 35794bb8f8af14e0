"""`swarmgnn bench task_allocation`: env steps/s of the task-allocation scenario with graph vs image observations.

The env: `task_allocation` with its defaults (3 robots, 10 tasks, 10 boxes, continuous forces),
B environments, uniformly random forces (drawn before the timed loop). One timed step is
`env.step(actions)` plus building the `GraphBatch` of the new observation, what a learner does
per step. Graph observations: robot and landmark features only. Image observations
(`image_obs`): the same plus every robot's 64 x 64 RGB crop drawn by `sensors.robot_crops` in
the step. The ratio `image_vs_graph` is the image env's steps/s over the graph env's at the same
B, measured in the same process, one after the other.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from swarmgnn.bench import machine, settings
from swarmgnn.bench.results import ResultFiles, heading, write_results
from swarmgnn.envs import make_task
from swarmgnn.experiment.timing import timed_calls

FULL = settings.FULL["task_allocation"]
PACKAGES = ("vmas",)
OBSERVATIONS = ("graph", "image")
PRESET_ACTIONS = 16  # random action tensors cycled through in the timed loop


def bench_env(num_envs: int, observation: str, seconds: float) -> dict[str, Any]:
    """Steps/s of B = `num_envs` environments with `observation` ("graph" or "image")."""
    env = make_task("task_allocation", num_envs=num_envs, seed=0, image_obs=observation == "image")
    obs = env.reset(seed=0)
    generator = torch.Generator().manual_seed(0)
    actions = [env.action_space.sample((num_envs, env.n_agents), generator=generator) for _ in range(PRESET_ACTIONS)]
    counter = [0]

    def step() -> None:
        result = env.step(actions[counter[0] % PRESET_ACTIONS])
        env.graph_builder(result.obs)
        counter[0] += 1

    calls, elapsed = timed_calls(step, seconds, min_iters=3)
    return {
        "num_envs": num_envs,
        "observation": observation,
        "n_robots": env.n_agents,
        "image_pixels": env.scenario.image_size if observation == "image" else 0,
        "ms_per_step": elapsed / calls * 1e3,
        "steps_per_s": calls * num_envs / elapsed,
        "obs_keys": sorted(obs),
    }


def run_bench(
    sizes: tuple[int, ...] = FULL["sizes"], seconds: float = FULL["seconds"], threads: int = 1
) -> dict[str, Any]:
    """Graph and image env steps/s at each B and their ratio; machine and load recorded."""
    with machine.torch_threads(threads):
        info = machine.machine_info(PACKAGES)
        rows = [bench_env(b, observation, seconds) for b in sizes for observation in OBSERVATIONS]
        machine.finish(info)
    graph = {r["num_envs"]: r["steps_per_s"] for r in rows if r["observation"] == "graph"}
    for row in rows:
        row["image_vs_graph"] = row["steps_per_s"] / graph[row["num_envs"]]
    return {"machine": info, "threads": threads, "seconds": seconds, "rows": rows}


def write(results: dict[str, Any], out: Path, command: str | None = None) -> list[Path]:
    """Write `out` (JSON) and the Markdown table beside it (`command` shown on the page)."""
    return write_results(results, out, markdown, command or f"swarmgnn bench task_allocation --out {out}")


def markdown(results: dict[str, Any], files: ResultFiles, command: str) -> str:
    """The page `files.markdown`: the machine and one row per B and observation."""
    lines = [
        *heading("task_allocation", command, files),
        "The `task_allocation` scenario with its defaults (3 robots, 10 tasks, 10 boxes, continuous forces),",
        "uniformly random forces; one step is `env.step` plus the `GraphBatch` of the new observation. Image",
        "observations add every robot's 64 x 64 RGB crop (`sensors.robot_crops`, one call per step).",
        machine.describe(results["machine"], PACKAGES),
        f"torch threads: {results['threads']}.",
        "",
        "| B | observation | ms per step | env steps/s | vs graph |",
        "|---|---|---|---|---|",
    ]
    for r in results["rows"]:
        lines.append(
            f"| {r['num_envs']} | {r['observation']} | {r['ms_per_step']:.2f} | {r['steps_per_s']:.0f} "
            f"| {r['image_vs_graph']:.2f}x |"
        )
    lines.append("")
    return "\n".join(lines)
