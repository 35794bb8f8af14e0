"""The settings of each benchmark's full run and of its `--quick` run.

A quick run measures the same things and writes the same JSON keys as the full run, with fewer
sizes and shorter time budgets, so that it finishes in under a minute on a 2-core machine. This
module imports nothing heavy: the command line reads it for its help and defaults.
"""

from __future__ import annotations

from typing import Any

FULL: dict[str, dict[str, Any]] = {
    "dqn": {"seconds": 5.0},
    "ppo": {"sizes": (64, 256, 1024), "seconds": 5.0},
    "graphs": {
        "repeats": 7,
        "single": (100, 1_000, 10_000, 100_000),
        "batched": ((256, 12), (1024, 5)),
        # the sweep of swarmgnn's dense vs cell-list builder that `auto` chooses between
        "crossover": (
            (1, 50),
            (1, 100),
            (1, 130),
            (1, 200),
            (1, 400),
            (64, 12),
            (64, 25),
            (64, 35),
            (64, 50),
            (64, 100),
            (256, 25),
            (256, 35),
        ),
    },
    "models": {
        "sizes": (10, 100, 1000, 10000),
        "depths": (1, 2, 3, 4),
        "overhead_sizes": (1000, 10000),
        "seconds": 0.5,
    },
    "flocking": {
        "seconds": 3.0,
        "rollout_sizes": ((64, 100), (1, 10_000)),
        "aggregation_sizes": (100, 1_000, 5_000),
        "expert_sizes": ((64, 100), (1, 1_000), (16, 1_000), (1, 10_000), (1, 100_000)),
    },
    "render": {"sizes": (64, 256), "seconds": 5.0},
    "task_allocation": {"sizes": (64, 256), "seconds": 5.0},
    "coverage": {
        "sizes": (64, 256),
        "seconds": 3.0,
        "depths": (3, 5, 9, 13, 19),
        "horizons": (5, 19),
        "full_map_vrp_steps": 2,
        "episode_envs": 100,
        "window_expert_steps": 50,
    },
    "data_distribution": {"sizes": (40, 100, 400), "num_envs": 32, "seconds": 3.0},
}

QUICK: dict[str, dict[str, Any]] = {
    "dqn": {"seconds": 0.5},
    "ppo": {"sizes": (64, 256), "seconds": 0.5},
    "graphs": {
        "repeats": 3,
        "single": (100, 1_000, 10_000),
        "batched": ((256, 12),),
        "crossover": ((1, 100), (1, 200), (64, 25), (64, 50)),
    },
    "models": {"sizes": (10, 100, 1000), "depths": (1, 3), "overhead_sizes": (1000,), "seconds": 0.05},
    "flocking": {
        "seconds": 0.3,
        "rollout_sizes": ((64, 100), (1, 2_000)),
        "aggregation_sizes": (100, 1_000),
        "expert_sizes": ((64, 100), (1, 1_000)),
    },
    "render": {"sizes": (64, 256), "seconds": 0.5},
    "task_allocation": {"sizes": (64, 256), "seconds": 0.5},
    "coverage": {
        "sizes": (64, 256),
        "seconds": 0.3,
        "depths": (3, 5),
        "horizons": (5,),
        "full_map_vrp_steps": 0,
        "episode_envs": 8,
        "window_expert_steps": 2,
    },
    "data_distribution": {"sizes": (40, 100), "num_envs": 8, "seconds": 0.3},
}

BENCHES = tuple(FULL)


def settings(bench: str, quick: bool, **given: Any) -> dict[str, Any]:
    """The full (or quick) settings of `bench`, with the values in `given` that are not None on top."""
    return {**(QUICK if quick else FULL)[bench], **{k: v for k, v in given.items() if v is not None}}


def text(value: Any) -> str:
    """A setting as it is typed on the command line: `64,256` for a tuple of integers."""
    if isinstance(value, tuple | list):
        return ",".join(str(v) for v in value)
    return f"{value:g}" if isinstance(value, float) else str(value)
