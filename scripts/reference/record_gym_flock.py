"""Record short trajectories of gym-flock's flocking env (the CoRL'19 reference) as a test fixture.

Runs in a virtualenv of its own (numpy<2, gym; see record_gym_flock.sh), never inside swarmgnn:
it loads `flocking_relative.py` (github.com/katetolstaya/gym-flock at 3236d1d, MIT) from
`../shared/reference/gym-flock/` by path and drives it with its own controller.

For N in (20, 100), each of the two experts (`controller(centralized=True)` and `False`) and
seeds 0, 1, 2: reset (numpy's global RNG seeded with the seed, as gym-flock draws from it),
then 100 steps of the expert's actions. Written to one `.npz` (float64): the start state
`x0 [N, 4]` (px, py, vx, vy), the states, observations (`state_values`, summed over neighbours)
and expert actions at the snapshot steps, and the cost (`-instant_cost()`) after every step.
"""

from __future__ import annotations

import argparse
import configparser
import importlib.util
from pathlib import Path

import numpy as np

SIZES = (20, 100)
SEEDS = (0, 1, 2)
STEPS = 100
SNAPSHOTS = (0, 25, 50, 75, 100)
SETTINGS = {"comm_radius": 1.0, "v_max": 3.0, "dt": 0.01}


def load_env_class(reference: Path) -> type:
    spec = importlib.util.spec_from_file_location("flocking_relative", reference / "flocking_relative.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.FlockingRelativeEnv


def make_env(env_class: type, n: int):
    parser = configparser.ConfigParser()
    parser["flock"] = {"n_agents": str(n), **{k: str(v) for k, v in SETTINGS.items()}}
    env = env_class()
    env.params_from_cfg(parser["flock"])  # once per env: it scales r_max by sqrt(N) each call
    return env


def record(env_class: type, n: int, centralized: bool, seed: int) -> dict[str, np.ndarray]:
    env = make_env(env_class, n)
    np.random.seed(seed)
    env.reset()
    x0 = env.x.copy()
    states, observations, actions, costs = [], [], [], []
    for t in range(STEPS + 1):
        u = env.controller(centralized=centralized)
        if t in SNAPSHOTS:
            states.append(env.x.copy())
            observations.append(env.state_values.copy())
            actions.append(u.copy())
        if t == STEPS:
            break
        _, reward, _, _ = env.step(u)
        costs.append(-reward)
    return {
        "x0": x0,
        "states": np.stack(states),
        "observations": np.stack(observations),
        "actions": np.stack(actions),
        "costs": np.asarray(costs),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", type=Path, required=True, help="folder holding flocking_relative.py")
    parser.add_argument("--out", type=Path, required=True, help=".npz file to write")
    args = parser.parse_args()
    env_class = load_env_class(args.reference)
    arrays: dict[str, np.ndarray] = {"snapshots": np.asarray(SNAPSHOTS)}
    for key, value in SETTINGS.items():
        arrays[key] = np.asarray(value)
    for n in SIZES:
        for expert in ("central", "local"):
            for seed in SEEDS:
                for key, value in record(env_class, n, expert == "central", seed).items():
                    arrays[f"n{n}/{expert}/seed{seed}/{key}"] = value
    args.out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(args.out, **arrays)
    print(f"written {args.out}: {len(arrays)} arrays, {args.out.stat().st_size:,} bytes")


if __name__ == "__main__":
    main()
