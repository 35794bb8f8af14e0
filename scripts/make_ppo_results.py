"""Evaluates the PPO runs behind docs/results/ppo.md and writes its tables, JSON and plots.

Usage: .venv/bin/python scripts/make_ppo_results.py   (after `bash scripts/run_ppo_results.sh train`)
Every finished run `runs/ppo-<task>-<mode>-seed<k>` (it holds train_summary.json) is evaluated
with deterministic actions on 100 episodes (eval seed 10000), next to the random, idle and
goal-seeking baselines on the same episodes. Writes docs/results/ppo.json,
docs/results/ppo_tables.md (pasted into ppo.md) and docs/results/ppo_curves_<task>.png: the
training return (normalized by the baselines) against environment steps, mean and min-max
over seeds, beside DQN's curves from runs/t1-seed*, runs/t2-seed* (same task settings).
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from swarmgnn.experiment.evaluate import evaluate  # noqa: E402
from swarmgnn.experiment.metrics import read_metrics  # noqa: E402
from swarmgnn.experiment.stats import mean_ci, normalized  # noqa: E402
from swarmgnn.experiment.train import load_run_config  # noqa: E402

RUNS = Path("runs")
OUT = Path("docs/results")
EPISODES = 100
SEED = 10_000
TASKS = {"t1": "T1 go to position", "t2": "T2 flocking", "nav": "VMAS navigation"}
MODES = ("ippo", "mappo", "mappo_team")
LABELS = {"ippo": "IPPO", "mappo": "MAPPO", "mappo_team": "MAPPO team value"}
DQN = {"t1": "t1", "t2": "t2"}  # DQN run prefixes with the same task settings


def finished(prefix: str) -> list[Path]:
    return sorted(p for p in RUNS.glob(f"{prefix}-seed*") if (p / "train_summary.json").is_file())


def evaluated(run: Path) -> dict:
    """Deterministic evaluation of the run's last checkpoint (cached next to it)."""
    cache = run / "eval" / "ppo_report.json"
    ckpt = run / "checkpoints" / "last.pt"
    if cache.is_file() and cache.stat().st_mtime > ckpt.stat().st_mtime:
        return json.loads(cache.read_text())
    config = load_run_config(run)
    result = evaluate(config, run, ["trained"], [config.task.n_agents], EPISODES, seed=SEED)
    stats = result["sizes"][str(config.task.n_agents)]["trained"]
    cache.parent.mkdir(parents=True, exist_ok=True)
    cache.write_text(json.dumps(stats, indent=2))
    return stats


def baselines(run: Path) -> dict:
    """Random, idle and goal-seeking on the run's task and evaluation episodes (cached in the run)."""
    cache = run / "eval" / "ppo_baselines.json"
    if cache.is_file():
        return json.loads(cache.read_text())
    config = load_run_config(run)
    result = evaluate(config, None, ["random", "idle", "goal_seeking"], [config.task.n_agents], EPISODES, seed=SEED)
    stats = result["sizes"][str(config.task.n_agents)]
    cache.parent.mkdir(parents=True, exist_ok=True)
    cache.write_text(json.dumps(stats, indent=2))
    return stats


def curve(runs: list[Path], zero: float, one: float, end: float, points: int = 60) -> tuple[np.ndarray, ...]:
    """Normalized training return vs env-steps on a common grid: x, mean, min, max over runs."""
    series = []
    for run in runs:
        rows = [r for r in read_metrics(run) if r["episode_return"] == r["episode_return"] and r["transitions"] <= end]
        series.append((np.array([r["transitions"] for r in rows]), np.array([r["episode_return"] for r in rows])))
    start = max(s[0][0] for s in series)
    stop = min(s[0][-1] for s in series)
    x = np.linspace(start, stop, points)
    ys = np.stack([(np.interp(x, sx, sy) - zero) / (one - zero) for sx, sy in series])
    return x, ys.mean(axis=0), ys.min(axis=0), ys.max(axis=0)


CHECKPOINTS = (32_000, 64_000, 128_000, 192_000, 224_000)


def at_steps(table: list[str], title: str, name: str, seeds: int, x: np.ndarray, *ys: np.ndarray) -> None:
    """A row of the curve's mean [min, max] at the `CHECKPOINTS` it reaches."""
    cells = []
    for k in CHECKPOINTS:
        if k < x[0] or k > x[-1]:
            cells.append("-")
            continue
        mean, low, high = (float(np.interp(k, x, y)) for y in ys)
        cells.append(f"{mean:.2f} [{low:.2f}, {high:.2f}]" if seeds > 1 else f"{mean:.2f}")
    table.append(f"| {title} | {name} | {seeds} | " + " | ".join(cells) + " |")


def fmt(stats: dict) -> str:
    return f"{stats['mean']:.2f} ± {stats['ci95']:.2f}"


def main() -> None:
    torch.set_num_threads(1)
    everything: dict = {"episodes": EPISODES, "eval_seed": SEED, "tasks": {}}
    table = [
        "| task | mode | seeds | env-steps | normalized return (trained) | team return (trained) "
        "| random | idle | goal-seeking | robots on goal |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    steps_table = [
        "| task | learner | seeds | " + " | ".join(f"{k // 1000}k" for k in CHECKPOINTS) + " |",
        "|---|---|---|" + "---|" * len(CHECKPOINTS),
    ]
    base_table = [
        "| task | random | idle | goal-seeking | goal-seeking robots on goal |",
        "|---|---|---|---|---|",
    ]
    for task, title in TASKS.items():
        runs_by_mode = {mode: finished(f"ppo-{task}-{mode}") for mode in MODES}
        any_run = next((r[0] for r in runs_by_mode.values() if r), None)
        if any_run is None:
            continue
        base = baselines(any_run)
        zero, one = base["idle"]["team_return"]["mean"], base["goal_seeking"]["team_return"]["mean"]
        base_table.append(
            f"| {title} | "
            + " | ".join(f"{fmt(base[p]['team_return'])}" for p in ("random", "idle", "goal_seeking"))
            + f" | {fmt(base['goal_seeking']['metric/on_goal'])} |"
        )
        entry: dict = {"baselines": base, "modes": {}}
        fig, ax = plt.subplots(figsize=(7, 4.2))
        end = 0.0
        for mode, runs in runs_by_mode.items():
            if not runs:
                continue
            per_run = {r.name: evaluated(r) for r in runs}
            norms = [normalized(s["team_return"]["mean"], zero, one) for s in per_run.values()]
            returns = [s["team_return"]["mean"] for s in per_run.values()]
            on_goal = [s["metric/on_goal"]["mean"] for s in per_run.values()]
            steps = int(json.loads((runs[0] / "train_summary.json").read_text())["transitions"])
            end = max(end, steps)
            entry["modes"][mode] = {
                "runs": {
                    name: {"normalized_return": n, **s} for (name, s), n in zip(per_run.items(), norms, strict=True)
                },
                "normalized_return": mean_ci(norms),
                "team_return": mean_ci(returns),
                "on_goal": mean_ci(on_goal),
                "env_steps": steps,
            }
            label = LABELS[mode]
            random_norm = normalized(base["random"]["team_return"]["mean"], zero, one)
            table.append(
                f"| {title} | {label} | {len(runs)} | {steps} | {fmt(mean_ci(norms))} | {fmt(mean_ci(returns))} "
                f"| {random_norm:.2f} | 0.00 | 1.00 | {fmt(mean_ci(on_goal))} |"
            )
            x, mean, low, high = curve(runs, zero, one, float("inf"))
            at_steps(steps_table, title, f"PPO {label}", len(runs), x, mean, low, high)
            ax.plot(x, mean, label=f"PPO {label} ({len(runs)} seed{'s' if len(runs) > 1 else ''})")
            ax.fill_between(x, low, high, alpha=0.2)
        dqn_runs = finished(DQN[task]) if task in DQN else []
        if dqn_runs:
            x, mean, low, high = curve(dqn_runs, zero, one, end)
            at_steps(steps_table, title, "DQN (B = 32)", len(dqn_runs), x, mean, low, high)
            ax.plot(x, mean, label=f"DQN ({len(dqn_runs)} seeds, B = 32)", color="gray")
            ax.fill_between(x, low, high, alpha=0.2, color="gray")
            entry["dqn_runs"] = [r.name for r in dqn_runs]
        ax.axhline(1.0, ls="--", lw=0.8, color="green", label="goal-seeking")
        ax.axhline(0.5, ls=":", lw=0.8, color="black", label="0.5")
        ax.set_xlabel("environment steps (transitions of one environment)")
        ax.set_ylabel("training return, normalized (idle 0, goal-seeking 1)")
        ax.set_title(f"{title}: training return, mean and min-max over seeds")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(OUT / f"ppo_curves_{task}.png", dpi=110)
        plt.close(fig)
        everything["tasks"][task] = entry
    (OUT / "ppo.json").write_text(json.dumps(everything, indent=2))
    text = "\n".join(table) + "\n\nBaselines, team return on the same 100 episodes (mean ± 95% CI over episodes):\n\n"
    text += "\n".join(base_table) + "\n"
    text += "\nNormalized training return at equal environment steps (mean [min, max] over seeds):\n\n"
    text += "\n".join(steps_table) + "\n"
    (OUT / "ppo_tables.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
