"""A task-allocation sweep's table for docs/results/task_allocation.md: per configuration, each
seed's evaluated tasks completed (RUN/eval/sweep.json, the sweep's `eval:` section), their mean,
and each seed's team return, duplicate approaches and box contacts.

    .venv/bin/python scripts/task_allocation_sweep_table.py runs/sweeps/ta_paper_cnn_lr
    .venv/bin/python scripts/task_allocation_sweep_table.py sweeps/ta_paper_cnn_arch.yaml   # part-run

Given a sweep folder, the trials are those of its sweep.json (written when the sweep ends); given
the sweep file, those the file makes, in its default folder (runs/sweeps/NAME/), so a sweep still
running can be tabulated. Rows are ranked by the mean tasks completed; a configuration with a seed
not yet evaluated shows only the seeds that are.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from swarmgnn.sweep.evaluation import read_eval
from swarmgnn.sweep.spec import load_sweep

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


def trials_of(path: Path) -> list[dict]:
    """The trials (config_id, varied, seed, run_dir) of a sweep folder's sweep.json or of a sweep file."""
    if path.is_file():
        return [t.to_dict() for t in load_sweep(path).trials]
    if not (path / "sweep.json").is_file():
        sys.exit(
            f"error: {path / 'sweep.json'} does not exist (swarmgnn sweep writes it when the sweep ends);"
            " give the sweep file instead to tabulate the trials evaluated so far"
        )
    return json.loads((path / "sweep.json").read_text())["trials"]


def main() -> None:
    root = Path(sys.argv[1])
    configs: dict[str, dict] = {}
    for trial in trials_of(root):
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
