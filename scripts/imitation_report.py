"""Tables, JSON and plot of docs/results/imitation.md from the runs of scripts/run_imitation_results.sh.

Usage: python scripts/imitation_report.py RUNS_DIR OUT_DIR   (e.g. runs/imitation docs/results)

Curves: the learner's validation return (greedy policy, 32 episodes on validation seeds, the same
episodes for every run of a seed) against the expert labels it was trained on: DAgger after each
round, BC at the end of training on each dataset size. Mean and min-max over seeds.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from swarmgnn.experiment.metrics import read_metrics  # noqa: E402


def validation_points(run: Path) -> list[tuple[float, float]]:
    """(expert labels, validation return) of each validation row of a run."""
    rows = [r for r in read_metrics(run) if r["validation_return"] == r["validation_return"]]
    if run.name.startswith("bc"):
        labels = float(re.match(r"bc\w*-(\d+)-seed", run.name).group(1))  # type: ignore[union-attr]
        return [(labels, rows[-1]["validation_return"])] if rows else []
    return [(r["transitions"], r["validation_return"]) for r in rows]  # DAgger: one label per transition


def eval_return(run: Path, name: str = "trained") -> dict | None:
    path = run / "eval" / f"{name}.json"
    if not path.is_file():
        return None
    per_policy = next(iter(json.loads(path.read_text())["sizes"].values()))
    return per_policy


def spread(values: list[float]) -> dict[str, float]:
    a = np.array(values)
    return {"mean": float(a.mean()), "min": float(a.min()), "max": float(a.max()), "n": int(a.size)}


def main(runs_dir: Path, out_dir: Path) -> None:
    baselines = eval_return(runs_dir / "dagger-seed0", "potential_field") or {}
    reference = {name: stats["team_return"]["mean"] for name, stats in baselines.items()}
    expert = reference.get("potential_field")
    # The expert and baselines on the validation episodes of every seed (what the curves are scored on).
    on_validation: dict[str, list[float]] = {}
    for path in sorted(runs_dir.glob("dagger-seed*/eval/validation_episodes.json")):
        for name, stats in eval_return(path.parent.parent, "validation_episodes").items():  # type: ignore[union-attr]
            on_validation.setdefault(name, []).append(stats["team_return"]["mean"])
    reference_validation = {name: float(np.mean(v)) for name, v in on_validation.items()}

    curves: dict[str, dict[float, list[float]]] = {"dagger": {}, "daggerlong": {}, "bc": {}, "bclong": {}}
    finals: dict[str, dict[float, list[float]]] = {"dagger": {}, "daggerlong": {}, "bc": {}, "bclong": {}}
    for run in sorted(runs_dir.glob("*-seed*")):
        if not run.is_dir() or not (run / "train_summary.json").is_file():
            continue
        kind = run.name.split("-")[0]  # dagger, bc (2400 Adam steps), daggerlong, bclong (9600)
        for labels, value in validation_points(run):
            curves[kind].setdefault(labels, []).append(value)
        trained = eval_return(run)
        if trained is not None:
            last = float(read_metrics(run)[-1]["transitions"])
            labels = float(run.name.split("-")[1]) if kind.startswith("bc") else last
            finals[kind].setdefault(labels, []).append(trained["trained"]["team_return"]["mean"])

    summary = {
        "task": "flocking (T2), 5 robots",
        "reference_team_return": reference,
        "reference_team_return_validation_episodes": reference_validation,
        "validation_curves": {k: {str(int(x)): spread(v) for x, v in sorted(c.items())} for k, c in curves.items()},
        "evaluation": {k: {str(int(x)): spread(v) for x, v in sorted(c.items())} for k, c in finals.items()},
    }
    if expert:
        summary["evaluation_fraction_of_expert"] = {
            k: {str(int(x)): spread([v / expert for v in vals]) for x, vals in sorted(c.items())}
            for k, c in finals.items()
        }
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "imitation.json").write_text(json.dumps(summary, indent=2))

    fig, ax = plt.subplots(figsize=(7, 4.5))
    kinds = (
        ("dagger", "DAgger, 300 Adam steps per round of 1600 labels", "o"),
        ("bc", "BC on that many labels, 2400 Adam steps", "s"),
        ("bclong", "BC, 9600 Adam steps", "^"),
        ("daggerlong", "DAgger, 1200 Adam steps per round", "D"),
    )
    for kind, label, marker in kinds:
        if not curves[kind]:
            continue
        xs = sorted(curves[kind])
        stats = [spread(curves[kind][x]) for x in xs]
        n = min(s["n"] for s in stats)
        ax.plot(xs, [s["mean"] for s in stats], marker=marker, label=f"{label}, {n} seed{'s' if n > 1 else ''}")
        ax.fill_between(xs, [s["min"] for s in stats], [s["max"] for s in stats], alpha=0.2)
    styles = {"potential_field": ("expert (potential field)", "k", "--"), "goal_seeking": ("goal-seeking", "g", ":")}
    styles.update({"random": ("random", "r", ":"), "idle": ("idle", "grey", ":")})
    for name, (label, color, line) in styles.items():
        if name in reference_validation:
            ax.axhline(reference_validation[name], color=color, linestyle=line, label=label, linewidth=1)
    if "potential_field" in reference_validation:
        ninety = 0.9 * reference_validation["potential_field"]
        ax.axhline(ninety, color="k", linestyle="-", alpha=0.3, linewidth=1, label="90% of the expert")
    ax.set_xlabel("expert labels (single-environment states)")
    ax.set_ylabel("team return (greedy, 32 validation episodes)")
    ax.set_title("T2 flocking, 5 robots: imitation of the potential-field expert")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out_dir / "imitation_t2.png", dpi=120)
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
