"""Evaluates the runs behind docs/results and writes the tables, JSON and plots.

Usage: .venv/bin/python scripts/make_results.py   (after scripts/run_results.sh)
It writes swarm_dqn.json, the curves and swarm_dqn_tables.md, whose tables are pasted
into docs/results/swarm_dqn.md. Each trained run is evaluated greedily on 100 episodes (eval seed 10000) next to the
random, idle and goal-seeking baselines on the same episodes.
"""

from __future__ import annotations

import json
from pathlib import Path

import torch

from swarmgnn.experiment.evaluate import evaluate
from swarmgnn.experiment.metrics import read_metrics
from swarmgnn.experiment.plots import plot_runs
from swarmgnn.experiment.stats import mean_ci
from swarmgnn.experiment.train import load_run_config

RUNS = Path("runs")
OUT = Path("docs/results")
EPISODES = 100
POLICIES = ["trained", "random", "idle", "goal_seeking"]
T3_POLICIES = [*POLICIES, "obstacle_avoiding"]  # the T3 rows also show the detouring expert
GROUPS = {
    "T1 go to position": "t1",
    "T2 flocking": "t2",
    "T3 obstacle avoidance": "t3",
    "T3 randomized goal + obstacle": "t3rand",
    "T3 without expert exploration (160k)": "t3noexpert",
    "T3 randomized without expert exploration (160k)": "t3randnoexpert",
    "T3 + obstacle-avoiding demonstrations": "t3demo",
    "T3 randomized + obstacle-avoiding demonstrations": "t3randdemo",
    "T3 + goal-seeking demonstrations (96k)": "t3dqfd",
}


def checkpoint_of(run: Path) -> Path:
    """The validated best checkpoint where training kept one, else the last."""
    best = run / "checkpoints" / "best.pt"
    return best if best.is_file() else run / "checkpoints" / "last.pt"


def seeds_of(prefix: str) -> list[Path]:
    return sorted(p for p in RUNS.glob(f"{prefix}-seed*") if (p / "checkpoints" / "last.pt").is_file())


def fmt(stats: dict) -> str:
    return f"{stats['mean']:.2f} ± {stats['ci95']:.2f}"


def main() -> None:
    torch.set_num_threads(1)
    OUT.mkdir(parents=True, exist_ok=True)
    everything: dict = {"episodes": EPISODES, "tasks": {}, "team_sizes": {}}
    lines = [
        "| task | seeds | trained | random | idle | goal-seeking | obstacle-avoiding | trained team return "
        "| goal-seeking team return |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    extra_lines = [
        "| task | policy | robots on goal | robot-robot contacts | obstacle contacts |",
        "|---|---|---|---|---|",
    ]
    for title, prefix in GROUPS.items():
        runs = seeds_of(prefix)
        if not runs:
            continue
        policies = T3_POLICIES if prefix.startswith("t3") else POLICIES
        per_seed = []
        for run in runs:
            cfg = load_run_config(run)
            result = evaluate(cfg, run, policies, [cfg.task.n_agents], EPISODES, checkpoint=checkpoint_of(run))
            per_seed.append({**result["sizes"][str(cfg.task.n_agents)], "checkpoint": str(checkpoint_of(run))})
        summary = {
            policy: {
                "normalized_return": mean_ci([s[policy]["normalized_return"] for s in per_seed]),
                "team_return": mean_ci([s[policy]["team_return"]["mean"] for s in per_seed]),
                **{
                    k: mean_ci([s[policy][k]["mean"] for s in per_seed])
                    for k in per_seed[0][policy]
                    if k.startswith("metric/")
                },
            }
            for policy in policies
        }
        everything["tasks"][prefix] = {"runs": [str(r) for r in runs], "per_seed": per_seed, "summary": summary}
        norm = [fmt(summary[p]["normalized_return"]) if p in summary else "-" for p in T3_POLICIES]
        lines.append(
            f"| {title} | {len(runs)} | {' | '.join(norm)} | {fmt(summary['trained']['team_return'])} "
            f"| {fmt(summary['goal_seeking']['team_return'])} |"
        )
        for policy in ("trained", "goal_seeking", "obstacle_avoiding"):
            if policy not in summary:
                continue
            s = summary[policy]
            obstacle = fmt(s["metric/obstacle_collisions"]) if "metric/obstacle_collisions" in s else "-"
            extra_lines.append(
                f"| {title} | {policy} | {fmt(s['metric/on_goal'])} "
                f"| {fmt(s['metric/robot_collisions'])} | {obstacle} |"
            )
        columns = ["episode_return"] + (["metric/obstacle_collisions"] if prefix.startswith("t3") else [])
        greedy = "validation/obstacle_collisions"
        # per run, the greedy validation episodes' contacts (logged by runs that log validation/ columns)
        logged = [[r.get(greedy, float("nan")) for r in read_metrics(run)] for run in runs]
        validated = [[v for v in values if v == v] for values in logged]  # drop NaN (rows without validation)
        logged_greedy = prefix.startswith("t3") and all(validated)
        if logged_greedy:
            columns += ["validation_return", greedy]
        if "noexpert" not in prefix:
            plot_runs(runs, OUT / f"curves_{prefix}.png", columns, title=title)
        if prefix.startswith("t3"):
            first, last = [], []
            for run in runs:
                rows = read_metrics(run)
                first.append(rows[0]["metric/obstacle_collisions"])
                last.append(sum(r["metric/obstacle_collisions"] for r in rows[-5:]) / 5)
            everything["tasks"][prefix]["obstacle_collisions_first_log"] = mean_ci(first)
            everything["tasks"][prefix]["obstacle_collisions_last_5_logs"] = mean_ci(last)
            if logged_greedy:
                everything["tasks"][prefix]["greedy_obstacle_collisions_per_validation"] = validated

    size_lines = [
        "| run | trained with | evaluated with | trained | goal-seeking | idle | random |",
        "|---|---|---|---|---|---|---|",
    ]
    size_runs = [("t1-seed0", [5]), ("t1n9-seed0", [9]), ("t1n12-seed0", [12]), ("t1radius-seed0", [5, 9, 12, 50])]
    for name, sizes in size_runs:
        run = RUNS / name
        if not (run / "checkpoints" / "last.pt").is_file():
            continue
        cfg = load_run_config(run)
        result = evaluate(cfg, run, POLICIES, sizes, EPISODES, checkpoint=checkpoint_of(run))
        result["checkpoint"] = str(checkpoint_of(run))
        everything["team_sizes"][name] = result
        for n, stats in result["sizes"].items():
            cells = [f"{stats[p]['normalized_return']:.3f}" for p in ("trained", "goal_seeking", "idle", "random")]
            size_lines.append(f"| {name} ({cfg.task.topology}) | {cfg.task.n_agents} | {n} | {' | '.join(cells)} |")
    (OUT / "swarm_dqn.json").write_text(json.dumps(everything, indent=2))
    (OUT / "swarm_dqn_tables.md").write_text(
        "## Normalized return (idle = 0, goal-seeking = 1), mean ± 95% CI over seeds\n\n"
        + "\n".join(lines)
        + "\n\n## Task metrics at episode end (per episode, mean ± 95% CI over seeds)\n\n"
        + "\n".join(extra_lines)
        + "\n\n## Team sizes (normalized return on 100 episodes, one seed)\n\n"
        + "\n".join(size_lines)
        + "\n"
    )
    print((OUT / "swarm_dqn_tables.md").read_text())


if __name__ == "__main__":
    main()
