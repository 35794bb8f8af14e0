"""Tune and evaluate the communication baselines of docs/results/data_distribution.md.

    .venv/bin/python scripts/data_distribution_baselines.py [OUT.json] [--quick] [--settings=NAME,NAME]

For every setting (40 stationary robots; transmit power; team size; random-walk robots; flocking):
MST and random flooding pick their probability p from the original's grid on held-out episodes
(seed 1000), then every baseline runs on the test episodes (seed 10000, the seed `swarmgnn eval`
uses). Round robin, MST and the centralized schedulers (`aoi_scheduler`, and `velocity_scheduler`
on moving robots only; not the original's: they see every buffer) run on the two-way protocol,
random flooding on push (the original's).
Writes {setting: {baseline: {p, aoi, aoi_ci, variance, variance_ci, tuning: {p: aoi}}}}; a baseline
already in OUT.json is kept, the others are added.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import torch

from swarmgnn.envs.registry import make_task
from swarmgnn.experts import EXPERTS, MSTExpert, RandomFloodingExpert

BASELINES = ("round_robin", "mst", "random_flooding", "aoi_scheduler", "velocity_scheduler")
MOVING_ONLY = ("velocity_scheduler",)  # its score is 0 for robots at rest: silence
TUNED = ("mst", "random_flooding")  # the baselines with a probability p
P_GRID = (0.04, 0.06, 0.08, 0.1, 0.12, 0.15)  # the original's tune_baselines.py grid
TUNE_SEED, TEST_SEED = 1000, 10000

SETTINGS: dict[str, dict] = {
    "stationary_40": {"n_agents": 40},
    "power_0.2": {"n_agents": 40, "power": 0.2},
    "power_0.5": {"n_agents": 40, "power": 0.5},
    "power_0.75": {"n_agents": 40, "power": 0.75},
    "power_4": {"n_agents": 40, "power": 4.0},
    # The original's variants are ranges: 200, 500, 750, 1000 m = power 0.64, 4, 9, 16 (250 m is 1).
    "power_0.64": {"n_agents": 40, "power": 0.64},
    # The original redraws starts until its power level's range (200 m here) connects the team.
    "power_0.64_connect_200": {"n_agents": 40, "power": 0.64, "connect_range": 200.0},
    "power_9": {"n_agents": 40, "power": 9.0},
    "power_16": {"n_agents": 40, "power": 16.0},
    "n_20": {"n_agents": 20},
    "n_80": {"n_agents": 80},
    "n_160": {"n_agents": 160},
    "random_walk_40": {"n_agents": 40, "mobility": "random_walk", "max_speed": 3.0},
    "flocking_40": {"n_agents": 40, "mobility": "flocking", "max_speed": 5.0},
    # Perfect communication for the flock: each robot aligns with its true neighbours' velocities.
    "flocking_40_true_neighbours": {
        "n_agents": 40,
        "mobility": "flocking",
        "max_speed": 5.0,
        "flocking_source": "neighbours",
    },
}


def run(setting: dict, expert_name: str, p: float, episodes: int, seed: int) -> tuple[list[float], list[float]]:
    """(mean AoI, mean velocity variance) of each of `episodes` episodes (run side by side)."""
    push = expert_name == "random_flooding"
    steps = 1000 if push else 500
    env = make_task(
        "data_distribution",
        num_envs=episodes,
        max_steps=steps,
        seed=seed,
        protocol="push" if push else "two_way",
        **setting,
    )
    if expert_name == "mst":
        expert = MSTExpert(env.action_space, p=p, seed=seed)
    elif expert_name == "random_flooding":
        expert = RandomFloodingExpert(env.action_space, p=p, seed=seed)
    else:  # round robin and the schedulers: no p, as registered
        expert = EXPERTS.get(expert_name)(env.action_space, seed)
    env.reset()
    for _ in range(steps):
        result = env.step(expert.act(env.state()))
    return result.info["metric/aoi"].tolist(), result.info["metric/velocity_variance"].tolist()


def mean_ci(values: list[float]) -> tuple[float, float]:
    n = len(values)
    mean = sum(values) / n
    var = sum((v - mean) ** 2 for v in values) / max(n - 1, 1)
    return mean, 1.96 * math.sqrt(var / n)


def main() -> None:
    torch.set_num_threads(1)
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    quick = "--quick" in sys.argv
    listed = next((a.split("=", 1)[1] for a in sys.argv[1:] if a.startswith("--settings=")), None)
    chosen = set(listed.split(",")) if listed else set(SETTINGS)
    unknown = chosen - set(SETTINGS)
    if unknown:
        sys.exit(f"error: --settings: unknown {sorted(unknown)}; allowed: {', '.join(SETTINGS)}")
    out = Path(args[0]) if args else Path("docs/results/data_distribution/baselines.json")
    tune_episodes, test_episodes = (4, 4) if quick else (16, 32)
    results = json.loads(out.read_text()) if out.is_file() else {}
    for name, setting in SETTINGS.items():
        if name not in chosen:
            continue
        entry: dict[str, dict] = results.get(name, {})
        moving = setting.get("mobility", "stationary") != "stationary"
        missing = [b for b in BASELINES if b not in entry and (moving or b not in MOVING_ONLY)]
        if not missing:
            continue
        start = time.time()
        for baseline in missing:
            tuning: dict[str, float] = {}
            best = 0.0
            if baseline in TUNED:
                for p in P_GRID:
                    tuning[str(p)] = mean_ci(run(setting, baseline, p, tune_episodes, TUNE_SEED)[0])[0]
                best = min(P_GRID, key=lambda q: tuning[str(q)])
            aoi, variance = run(setting, baseline, best, test_episodes, TEST_SEED)
            (m, ci), (vm, vci) = mean_ci(aoi), mean_ci(variance)
            entry[baseline] = {"p": best, "aoi": m, "aoi_ci": ci, "variance": vm, "variance_ci": vci, "tuning": tuning}
            print(f"{name} {baseline} p={best}: AoI {m:.2f} +- {ci:.2f}, variance {vm:.3f}", flush=True)
        results[name] = entry
        results[name]["seconds"] = round(entry.get("seconds", 0.0) + time.time() - start, 1)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
