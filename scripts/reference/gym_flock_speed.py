"""Robot-steps per second of gym-flock's env stepped with its centralized controller (the reference
for `swarmgnn bench flocking`'s expert-in-the-loop figures). Runs in the reference virtualenv
(see record_gym_flock.sh); prints one JSON line per team size.

    python gym_flock_speed.py --reference ../shared/reference/gym-flock --sizes 100,1000 --seconds 5
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from record_gym_flock import load_env_class, make_env


def speed(env_class: type, n: int, seconds: float) -> dict[str, float]:
    import numpy as np

    env = make_env(env_class, n)
    # gym-flock's reset redraws the whole swarm until every robot has 2 neighbours and none is
    # closer than 0.1 to another, which does not finish at N = 1,000; the speed of a step does not
    # depend on that, so the start is one draw from the same distribution.
    rng = np.random.default_rng(0)
    length = np.sqrt(rng.uniform(0, env.r_max, size=n))
    angle = np.pi * rng.uniform(0, 2, size=n)
    bias = rng.uniform(-env.v_bias, env.v_bias, size=2)
    env.x = np.stack(
        [length * np.cos(angle), length * np.sin(angle), *(rng.uniform(-env.v_max, env.v_max, (2, n)) + bias[:, None])],
        axis=1,
    )
    env.compute_helpers()
    steps, start = 0, time.perf_counter()
    while True:
        env.step(env.controller(centralized=True))
        steps += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds and steps >= 3:
            break
    return {"n_agents": n, "steps": steps, "seconds": elapsed, "robot_steps_per_s": n * steps / elapsed}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", type=Path, required=True)
    parser.add_argument("--sizes", default="100,1000")
    parser.add_argument("--seconds", type=float, default=5.0)
    args = parser.parse_args()
    env_class = load_env_class(args.reference)
    for n in (int(v) for v in args.sizes.split(",")):
        row = speed(env_class, n, args.seconds)
        row["threads"] = os.environ.get("OMP_NUM_THREADS", "unset")
        print(json.dumps({"side": "gym-flock", **row}), flush=True)


if __name__ == "__main__":
    main()
