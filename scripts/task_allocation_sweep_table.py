"""A task-allocation sweep's table for docs/results/task_allocation.md: per configuration, each
seed's evaluated tasks completed (RUN/eval/sweep.json, the sweep's `eval:` section), their mean,
and each seed's team return, duplicate approaches and box contacts.

    .venv/bin/python scripts/task_allocation_sweep_table.py runs/sweeps/ta_paper_cnn_lr

Rows are ranked by the mean tasks completed; a configuration with a seed not yet evaluated shows
only the seeds that are.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from swarmgnn.sweep.evaluation import read_eval

COLUMNS = (
    ("team return", "team_return", "{:.1f}"),
    ("duplicate approaches", "metric/duplicate_approaches", "{:.1f}"),
    ("box contacts", "metric/obstacle_collisions", "{:.1f}"),
)
TASKS = "metric/tasks_completed"


def evaluated(trial: dict) -> dict | None:
    """The trained policy's evaluation at the trained team size (the first in the file), or None."""
    results = read_eval(Path(trial["run_dir"]))
    if results is None:
        return None
    return next(iter(results["sizes"].values()))["trained"]


def main() -> None:
    root = Path(sys.argv[1])
    if not (root / "sweep.json").is_file():
        sys.exit(f"error: {root / 'sweep.json'} does not exist (swarmgnn sweep writes it when the sweep ends)")
    sweep = json.loads((root / "sweep.json").read_text())
    configs: dict[str, dict] = {}
    for trial in sweep["trials"]:
        result = evaluated(trial)
        if result is None:
            continue
        entry = configs.setdefault(trial["config_id"], {"varied": trial["varied"], "seeds": {}})
        entry["seeds"][trial["seed"]] = result
    if not configs:
        print(f"no evaluated trial in {root}")
        return
    varied = list(next(iter(configs.values()))["varied"])
    header = [*varied, "tasks completed (seeds)", "mean", *(name for name, _, _ in COLUMNS)]
    rows = []
    for entry in configs.values():
        seeds = [entry["seeds"][s] for s in sorted(entry["seeds"])]
        tasks = [s[TASKS]["mean"] for s in seeds]
        mean = sum(tasks) / len(tasks)
        cells = [str(entry["varied"][k]) for k in varied]
        cells += [", ".join(f"{t:.2f}" for t in tasks), f"{mean:.2f}"]
        cells += [", ".join(fmt.format(s[key]["mean"]) for s in seeds) for _, key, fmt in COLUMNS]
        rows.append((mean, cells))
    rows.sort(key=lambda row: -row[0])
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for _, cells in rows:
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
