"""The tables of docs/results/task_allocation.md from the runs' evaluations (RUN/eval/NAME.json).

    .venv/bin/python scripts/task_allocation_table.py [runs/ta]

Per group of runs (one per seed), for each evaluation name: the trained policy's mean over its
seeds (with the 95% t-interval over seeds and every seed's value), and the baselines evaluated on
the same episodes (their values are the same for every seed's evaluation).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from swarmgnn.report.tables import over_seeds

GROUPS = (  # (label, how trained, run folder prefix)
    ("GNN, DAgger", "imitating the assignment expert, 96k transitions", "gnn_dagger_s"),
    ("GNN, DAgger + PPO", "DAgger, then IPPO fine-tuning (lr 1e-4, 320k)", "gnn_dagger_ppo_s"),
    ("GNN 64-64 head, DAgger", "imitating the assignment expert, 192k, 300 Adam steps per round", "gnn_dagger_h64_s"),
    ("GNN 64-64 head, DAgger + PPO", "DAgger (192k), then IPPO fine-tuning (lr 1e-4, 320k)", "gnn_dagger_ppo_h64_s"),
    ("GNN, IPPO", "from scratch, 320k", "gnn_ippo_s"),
    ("GNN, IPPO, typed edges, sensed within 0.5", "from scratch, 320k", "gnn_ippo_sensed_s"),
    ("CNN, MAPPO", "from scratch, 96k", "cnn_mappo_s"),
    ("hybrid CNN + GNN, DAgger", "imitating the assignment expert, 96k", "hybrid_dagger_s"),
    (
        "GNN, DAgger + PPO + team PPO",
        "the seed-0 policy, then IPPO on the team's summed reward (320k)",
        "gnn_dagger_ppo_team_s",
    ),
)
METRICS = (
    ("tasks completed", "metric/tasks_completed"),
    ("team return", "team_return"),
    ("duplicate approaches", "metric/duplicate_approaches"),
    ("box contacts", "metric/obstacle_collisions"),
    ("robot contacts", "metric/robot_collisions"),
)


def _load(run: Path, name: str) -> dict | None:
    path = run / "eval" / f"{name}.json"
    if not path.is_file():
        return None
    sizes = json.loads(path.read_text())["sizes"]
    return next(iter(sizes.values()))


def table(root: Path, name: str) -> tuple[str, dict | None]:
    """The learned policies' rows for evaluation `name`, and one evaluation's baselines."""
    header = "| policy | how trained | seeds | " + " | ".join(label for label, _ in METRICS) + " |"
    lines = [header, "|" + "---|" * (3 + len(METRICS))]
    baselines = None
    for label, how, prefix in GROUPS:
        evals = [e for run in sorted(root.glob(f"{prefix}[0-9]")) if (e := _load(run, name)) is not None]
        if not evals:
            continue
        baselines = baselines or evals[0]
        cells = [over_seeds([e["trained"][key]["mean"] for e in evals]) for _, key in METRICS]
        lines.append(f"| {label} | {how} | {len(evals)} | " + " | ".join(cells) + " |")
    return "\n".join(lines), baselines


def baseline_table(evaluation: dict) -> str:
    lines = [
        "| policy | " + " | ".join(label for label, _ in METRICS) + " |",
        "|" + "---|" * (1 + len(METRICS)),
    ]
    for policy, stats in evaluation.items():
        if policy == "trained":
            continue
        cells = [f"{stats[key]['mean']:.2f} ± {stats[key]['ci95']:.2f}" for _, key in METRICS]
        lines.append(f"| {policy} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/ta")
    for name, title in (
        ("best", "3 robots, 10 tasks"),
        ("best_n5", "zero-shot: 5 robots, 17 tasks"),
        ("best_n10", "zero-shot: 10 robots, 33 tasks"),
    ):
        rows, baselines = table(root, name)
        if baselines is None:
            continue
        print(f"### {title}\n\n{rows}\n\nBaselines on the same episodes:\n\n{baseline_table(baselines)}\n")


if __name__ == "__main__":
    main()
