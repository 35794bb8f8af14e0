"""`swarmgnn bench data_distribution`: env steps/s of the batched data-distribution env against the
per-robot numpy reference of the original (one environment, as the original runs), in one process.

At each team size N: `data_distribution` with its defaults (stationary robots, one power level at
full power, the two-way protocol with eavesdropping) at B environments, uniformly random slots
(drawn before the timed loop, 16 tensors cycled through); one timed step is `env.step(actions)`.
The reference (`swarmgnn.bench.aoi_reference.ReferenceAoIEnv`) starts from environment 0's state
and steps with environment 0's addressees of the same slots. Robot-steps/s: env steps/s times N
(times B for the batched env); `speedup`: the batched env's robot-steps/s over the reference's.

Before timing, a check at the same N on B = 2: both environments copied into references and stepped
`CHECK_STEPS` times with the same random slots give the same buffers (`agrees`); `receptions_per_step`
counts what the references received there per environment and step (addressed and overheard, both
phases): uniformly random slots make almost every robot transmit, so few messages get through.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch import Tensor

from swarmgnn.bench import machine, settings
from swarmgnn.bench.aoi_reference import ReferenceAoIEnv
from swarmgnn.bench.results import ResultFiles, heading, ratio_text, write_results
from swarmgnn.envs import make_task
from swarmgnn.envs.data_distribution.slots import target_of_slot
from swarmgnn.experiment.timing import timed_calls

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FULL = settings.FULL["data_distribution"]
PRESET_ACTIONS = 16  # random slot tensors cycled through in the timed loops
CHECK_ENVS, CHECK_STEPS = 2, 3
MAX_STEPS = 10**9  # no episode ends inside a timed loop (the reference has no resets)


def _env(num_envs: int, n_agents: int) -> Any:
    """`data_distribution` with its defaults, B = `num_envs`, N = `n_agents`, reset with seed 0."""
    env = make_task("data_distribution", num_envs=num_envs, n_agents=n_agents, seed=0, max_steps=MAX_STEPS)
    env.reset(seed=0)
    return env


def _actions(env: Any, count: int) -> list[Tensor]:
    """`count` uniformly random slot tensors `[B, N]` (seed 0)."""
    generator = torch.Generator().manual_seed(0)
    return [env.action_space.sample((env.num_envs, env.n_agents), generator=generator) for _ in range(count)]


def _addressees(env: Any, actions: Tensor) -> np.ndarray:
    """`[B, N]` the robot each robot addresses under slots `actions [B, N]`, -1 for silence."""
    return target_of_slot(actions.long(), len(env.power_levels)).numpy()


def check(n_agents: int) -> dict[str, Any]:
    """Whether B = `CHECK_ENVS` batched environments and their references keep the same buffers over
    `CHECK_STEPS` random steps, and how many receptions per environment and step the references saw."""
    env = _env(CHECK_ENVS, n_agents)
    refs = [ReferenceAoIEnv.from_env(env, b) for b in range(CHECK_ENVS)]
    agrees, receptions = True, 0
    for actions in _actions(env, CHECK_STEPS):
        env.step(actions)
        for b, (ref, targets) in enumerate(zip(refs, _addressees(env, actions), strict=True)):
            ref.step(targets)
            agrees &= bool(np.array_equal(env.buffer[b].double().numpy(), ref.network_buffer))
            receptions += sum(len(r) for r in ref.successful_transmissions)
            receptions += sum(len(r) for r in ref.successful_responses or [])
            for overheard in (ref.eavesdroppers, ref.eavesdroppers_response):
                receptions += 0 if overheard is None else int(overheard.sum())
    return {"agrees": agrees, "receptions_per_step": receptions / (CHECK_ENVS * CHECK_STEPS)}


def bench_size(n_agents: int, num_envs: int, seconds: float) -> dict[str, Any]:
    """Steps/s of B = `num_envs` batched environments of N = `n_agents` robots and of the reference."""
    env = _env(num_envs, n_agents)
    ref = ReferenceAoIEnv.from_env(env, 0)
    actions = _actions(env, PRESET_ACTIONS)
    targets = [_addressees(env, a)[0] for a in actions]
    counter = [0, 0]

    def batched() -> None:
        env.step(actions[counter[0] % PRESET_ACTIONS])
        counter[0] += 1

    def reference() -> None:
        ref.step(targets[counter[1] % PRESET_ACTIONS])
        counter[1] += 1

    calls, elapsed = timed_calls(batched, seconds, min_iters=3)
    ref_calls, ref_elapsed = timed_calls(reference, seconds, min_iters=3)
    row = {
        "n_robots": n_agents,
        "num_envs": num_envs,
        **check(n_agents),
        "batched_steps": calls,
        "batched_ms_per_step": elapsed / calls * 1e3,
        "batched_env_steps_per_s": calls * num_envs / elapsed,
        "batched_robot_steps_per_s": calls * num_envs * n_agents / elapsed,
        "reference_steps": ref_calls,
        "reference_ms_per_step": ref_elapsed / ref_calls * 1e3,
        "reference_env_steps_per_s": ref_calls / ref_elapsed,
        "reference_robot_steps_per_s": ref_calls * n_agents / ref_elapsed,
    }
    row["speedup"] = row["batched_robot_steps_per_s"] / row["reference_robot_steps_per_s"]
    return row


def run_bench(
    sizes: tuple[int, ...] = FULL["sizes"],
    num_envs: int = FULL["num_envs"],
    seconds: float = FULL["seconds"],
    threads: int = 1,
) -> dict[str, Any]:
    """One row per team size N: batched and reference steps/s and their ratio; machine and load recorded."""
    with machine.torch_threads(threads):
        info = machine.machine_info()
        rows = [bench_size(n, num_envs, seconds) for n in sizes]
        machine.finish(info)
    return {
        "machine": info,
        "threads": threads,
        "seconds": seconds,
        "num_envs": num_envs,
        "setting": {"protocol": "two_way", "eavesdropping": True, "mobility": "stationary", "power": 1.0},
        "rows": rows,
    }


def write(results: dict[str, Any], out: Path, command: str | None = None) -> list[Path]:
    """Write `out` (JSON), the Markdown table and the figure beside it (`command` shown on the page)."""
    return write_results(
        results, out, markdown, command or f"swarmgnn bench data_distribution --out {out}", figure=figure
    )


def markdown(results: dict[str, Any], files: ResultFiles, command: str) -> str:
    """The page `files.markdown`: the setting, the machine and its load, one row per N, the figure."""
    m = results["machine"]
    b = results["num_envs"]
    lines = [
        *heading("data_distribution", command, files),
        "`data_distribution` with its defaults (stationary robots, full power, two-way protocol with eavesdropping),",
        f"uniformly random slots; one step is `env.step` of B = {b} environments. Reference: the per-robot numpy",
        "port of the original's step (`swarmgnn.bench.aoi_reference`), one environment, started from environment",
        "0's state with its addressees. Robot-steps/s: env steps/s x N; speedup: batched over reference. Agrees:",
        f"{CHECK_ENVS} environments and their references keep identical buffers over {CHECK_STEPS} random steps;",
        "receptions: messages received per environment and step there (addressed and overheard, both phases).",
        "",
        machine.describe(m),
        f"torch threads: {results['threads']}; time budget per measurement {results['seconds']:g} s.",
        "",
    ]
    if machine.busy(m):
        lines += ["**The machine was busy** while this ran: absolute times are inflated and noisy.", ""]
    lines += [
        "| N | B | agrees | receptions per step | batched ms per step | batched robot-steps/s "
        "| reference ms per step | reference robot-steps/s | speedup |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results["rows"]:
        lines.append(
            f"| {r['n_robots']} | {r['num_envs']} | {'yes' if r['agrees'] else 'NO'} "
            f"| {r['receptions_per_step']:.1f} | {r['batched_ms_per_step']:,.2f} "
            f"| {r['batched_robot_steps_per_s']:,.0f} | {r['reference_ms_per_step']:,.2f} "
            f"| {r['reference_robot_steps_per_s']:,.0f} | {ratio_text(r['speedup'])} |"
        )
    if files.png is not None:
        lines += ["", f"![robot-steps/s vs N]({files.png.name})"]
    return "\n".join(lines) + "\n"


def figure(results: dict[str, Any]) -> Figure:
    """Robot-steps/s of the batched env and of the reference against N, log-log."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 4), dpi=110)
    ax = fig.subplots()
    rows = sorted(results["rows"], key=lambda r: r["n_robots"])
    sizes = [r["n_robots"] for r in rows]
    ax.plot(
        sizes,
        [r["batched_robot_steps_per_s"] for r in rows],
        marker="o",
        label=f"batched env, B = {results['num_envs']}",
    )
    ax.plot(sizes, [r["reference_robot_steps_per_s"] for r in rows], marker="s", label="numpy reference, one env")
    for r in rows:
        ax.annotate(ratio_text(r["speedup"]), (r["n_robots"], r["batched_robot_steps_per_s"]), fontsize=8)
    ax.set(xscale="log", yscale="log", xlabel="robots N", ylabel="robot-steps/s", xticks=sizes)
    ax.set_xticklabels([str(n) for n in sizes])
    ax.tick_params(axis="x", which="minor", labelbottom=False)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    ax.set_title(f"data_distribution env, two-way; {results['machine']['torch_threads']} thread(s)")
    fig.tight_layout()
    return fig
