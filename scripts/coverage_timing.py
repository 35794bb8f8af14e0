"""Time per coverage episode against K, one episode at a time (one environment, one thread):
the cloned GN-MLP and GN-Linear policies, the OR-Tools VRP expert (reference settings) and greedy.

    .venv/bin/python scripts/coverage_timing.py [runs/coverage] [EPISODES]   -> RUNS/timing.json

Every policy runs the same EPISODES episodes (seeds 20000, 20001, ...) of the run's task at its K.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import torch

from swarmgnn.experiment.build import build_task
from swarmgnn.experiment.config import load_config
from swarmgnn.experiment.evaluate import expert_policy, load_trained_net, run_episodes, trained_policy

KS = (3, 5, 9, 13, 19)


def seconds_per_episode(config, policy_of, episodes: int) -> tuple[float, float]:
    """Mean wall seconds of one episode alone, and the mean return."""
    seconds, returns = 0.0, 0.0
    for i in range(episodes):
        env = build_task(config.task, seed=20_000 + i, num_envs=1)
        policy = policy_of(env)
        started = time.perf_counter()
        out = run_episodes(env, policy, seed=20_000 + i)
        seconds += time.perf_counter() - started
        returns += out["episode_return"][0]
    return seconds / episodes, returns / episodes


def main() -> None:
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/coverage")
    episodes = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    torch.set_num_threads(1)
    out: dict[str, dict[str, dict[str, float]]] = {}
    for k in KS:
        row: dict[str, dict[str, float]] = {}
        for core in ("mlp", "linear"):
            run = root / f"bc_{core}_K{k}"
            if not (run / "checkpoints" / "best.pt").is_file():
                continue
            config = load_config(run / "config.yaml")

            def trained(env, run=run, config=config):
                return trained_policy(load_trained_net(config, run, env, run / "checkpoints" / "best.pt"))

            s, r = seconds_per_episode(config, trained, episodes)
            row[f"gn_{core}"] = {"seconds": s, "return": r}
            if core == "mlp":
                for name in ("vrp_ortools", "coverage_greedy"):
                    s, r = seconds_per_episode(config, lambda env, name=name: expert_policy(name, 0), episodes)
                    row[name] = {"seconds": s, "return": r}
        if row:
            out[str(k)] = row
            print(k, {name: f"{v['seconds'] * 1000:.0f} ms" for name, v in row.items()}, flush=True)
    (root / "timing.json").write_text(json.dumps({"episodes": episodes, "K": out}, indent=2))


if __name__ == "__main__":
    main()
