"""The thesis's team-size table from the thesis sweeps (sweeps/thesis_*.yaml): for each task, the
policies trained at 5, 9 and 12 robots evaluated at their own size, beside the 5-robot policies
run zero-shot at 9, 12 and 50, as normalized return (idle 0, goal-seeking 1), mean ± 95% CI over
the seeds and the lowest seed.

Usage: .venv/bin/python scripts/thesis_table.py [runs/sweeps] > table.md
(after `swarmgnn sweep sweeps/thesis_TASK.yaml` for T1, T2, T3 and T3 randomized; the rows of
sweeps/thesis_n12_demos.yaml, T1 and T2 at 12 robots with goal-seeking demonstrations, where it ran)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from swarmgnn.experiment.stats import mean_ci

TASKS = {
    "thesis_t1": "T1 go to position",
    "thesis_t2": "T2 flocking",
    "thesis_t3": "T3 obstacle avoidance",
    "thesis_t3rand": "T3 randomized goal + obstacle",
}
DEMOS = {"go_to_position": "T1 go to position", "flocking": "T2 flocking"}  # thesis_n12_demos's task.name
SIZES = ("5", "9", "12", "50")


def cell(values: list[float]) -> str:
    if not values:
        return "-"
    stats = mean_ci(values)
    return f"{stats['mean']:.3f} ± {stats['ci95']:.3f} ({min(values):.3f}, {len(values)})"


def row(label: str, trained: int, detail: str, group: list[dict]) -> str:
    """One table row: the trials of `group` (one configuration, its seeds), trained at `trained` robots;
    `detail` follows the budget in the "trained with" cell."""
    members = [t for t in group if t["eval_normalized_return"]]
    cells = []
    for n in SIZES:
        per_size = [t["eval_normalized_return"].get(n, {}) for t in members]
        values = [s["trained"] for s in per_size if s.get("trained") is not None]
        text = cell(values)
        cells.append(f"**{text}**" if n == str(trained) and values else text)
    done = sum(t["status"] == "finished" for t in group)
    budget = max((t["transitions"] for t in group), default=0) // 1000
    return (
        f"| {label} | {trained}, {budget}k transitions{detail} ({done} of {len(group)} seeds finished) | "
        + " | ".join(cells)
        + " |"
    )


def main(root: Path) -> None:
    lines = [
        "| task | trained with | " + " | ".join(f"at {n}" for n in SIZES) + " |",
        "|" + "---|" * (2 + len(SIZES)),
    ]
    baselines = []
    for name, label in TASKS.items():
        path = root / name / "sweep.json"
        if not path.is_file():
            lines.append(f"| {label} | no trial finished yet |" + " |" * len(SIZES))
            continue
        trials = json.loads(path.read_text())["trials"]
        for trained in (5, 9, 12):
            group = [t for t in trials if t["varied"]["task.n_agents"] == trained]
            lines.append(row(label, trained, "", group))
        evaluated = [t for t in trials if t["eval_normalized_return"]]
        for policy in ("random", "obstacle_avoiding"):
            cells = []
            for n in SIZES:
                per_size = [t["eval_normalized_return"].get(n, {}) for t in evaluated]
                values = [s[policy] for s in per_size if s.get(policy) is not None]
                cells.append(f"{sum(values) / len(values):.3f}" if values else "-")
            if any(c != "-" for c in cells):
                baselines.append(f"| {label} | {policy} | " + " | ".join(cells) + " |")
    demos = root / "thesis_n12_demos" / "sweep.json"
    if demos.is_file():
        trials = json.loads(demos.read_text())["trials"]
        for task, label in DEMOS.items():
            group = [t for t in trials if t["varied"]["task.name"] == task]
            lines.append(row(label, 12, ", goal-seeking demonstrations", group))
    print("\n".join(lines))
    if baselines:
        print("\nBaselines on the same episodes (normalized; idle 0 and goal-seeking 1 by definition):\n")
        print("| task | policy | " + " | ".join(f"at {n}" for n in SIZES) + " |")
        print("|" + "---|" * (2 + len(SIZES)))
        print("\n".join(baselines))


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("runs/sweeps"))
