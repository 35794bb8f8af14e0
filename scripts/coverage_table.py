"""The tables and the plot of docs/results/coverage.md from the runs' evaluations.

    .venv/bin/python scripts/coverage_table.py [runs/coverage] [docs/results]
    .venv/bin/python scripts/coverage_table.py --seeds [runs/coverage]   # the training-seeds table alone
    .venv/bin/python scripts/coverage_table.py --mixed [runs/coverage]   # 4-robot vs 4-10-robot training alone

Reads RUN/eval/{best,vrp_ortools,vrp_pyvrp}.json of runs/coverage/bc_{mlp,linear}_K<K> (100 episodes,
seed 10000, the same episodes for every policy), runs/coverage/timing.json (scripts/coverage_timing.py),
the exploration run and the 100-robot evaluations; prints Markdown and writes coverage_vs_K.png.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from swarmgnn.report.tables import over_seeds  # noqa: E402

KS = (3, 5, 9, 13, 19)
COLUMNS = (  # (label, run core, eval file, policy key)
    ("VRP, OR-Tools", "mlp", "vrp_ortools", "vrp_ortools"),
    ("VRP, PyVRP", "mlp", "vrp_pyvrp", "vrp_pyvrp"),
    ("GN-MLP", "mlp", "best", "trained"),
    ("GN-Linear", "linear", "best", "trained"),
    ("greedy", "mlp", "best", "coverage_greedy"),
    ("random", "mlp", "best", "random"),
)


def _stats(root: Path, run: str, name: str, policy: str) -> dict | None:
    path = root / run / "eval" / f"{name}.json"
    if not path.is_file():
        return None
    sizes = json.loads(path.read_text())["sizes"]
    return next(iter(sizes.values())).get(policy)


def _cell(stats: dict | None, key: str = "team_return") -> str:
    if stats is None:
        return "-"
    return f"{stats[key]['mean']:.1f} ± {stats[key]['ci95']:.1f}"


def reward_table(root: Path) -> tuple[str, dict[str, list[float | None]]]:
    lines = ["| K | " + " | ".join(c[0] for c in COLUMNS) + " | GN-MLP / OR-Tools |", "|---" * (len(COLUMNS) + 2) + "|"]
    curves: dict[str, list[float | None]] = {c[0]: [] for c in COLUMNS}
    for k in KS:
        cells, means = [], {}
        for label, core, name, policy in COLUMNS:
            stats = _stats(root, f"bc_{core}_K{k}", name, policy)
            cells.append(_cell(stats))
            means[label] = stats["team_return"]["mean"] if stats else None
            curves[label].append(means[label])
        ratio = "-"
        if means["GN-MLP"] is not None and means["VRP, OR-Tools"]:
            ratio = f"{means['GN-MLP'] / means['VRP, OR-Tools']:.2f}"
        lines.append(f"| {k} | " + " | ".join(cells) + f" | {ratio} |")
    return "\n".join(lines), curves


def coverage_table(root: Path) -> str:
    lines = ["| K | " + " | ".join(c[0] for c in COLUMNS) + " |", "|---" * (len(COLUMNS) + 1) + "|"]
    for k in KS:
        cells = []
        for _, core, name, policy in COLUMNS:
            stats = _stats(root, f"bc_{core}_K{k}", name, policy)
            cells.append("-" if stats is None else f"{stats['metric/coverage']['mean']:.3f}")
        lines.append(f"| {k} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def timing_table(root: Path) -> tuple[str, dict[str, list[float | None]]]:
    path = root / "timing.json"
    names = (
        ("GN-MLP", "gn_mlp"),
        ("GN-Linear", "gn_linear"),
        ("VRP, OR-Tools", "vrp_ortools"),
        ("greedy", "coverage_greedy"),
    )
    curves: dict[str, list[float | None]] = {label: [] for label, _ in names}
    if not path.is_file():
        return "(no timing.json)", curves
    data = json.loads(path.read_text())
    header = "| K | " + " | ".join(f"{label} (ms)" for label, _ in names) + " | OR-Tools / GN-MLP |"
    lines = [header, "|---" * (len(names) + 2) + "|"]
    for k in KS:
        row = data["K"].get(str(k), {})
        cells = []
        for label, key in names:
            seconds = row.get(key, {}).get("seconds")
            curves[label].append(seconds)
            cells.append("-" if seconds is None else f"{seconds * 1000:.0f}")
        speedup = "-"
        if "gn_mlp" in row and "vrp_ortools" in row:
            speedup = f"{row['vrp_ortools']['seconds'] / row['gn_mlp']['seconds']:.1f}x"
        lines.append(f"| {k} | " + " | ".join(cells) + f" | {speedup} |")
    return "\n".join(lines) + f"\n\n({data['episodes']} single-environment episodes per cell, one thread.)", curves


def batched_timing_table(root: Path) -> str:
    """Seconds per episode when 100 episodes run as one batch (`swarmgnn eval`'s `seconds_per_episode`)."""
    names = (
        ("GN-MLP", "mlp", "best", "trained"),
        ("GN-Linear", "linear", "best", "trained"),
        ("VRP, OR-Tools", "mlp", "vrp_ortools", "vrp_ortools"),
        ("VRP, PyVRP", "mlp", "vrp_pyvrp", "vrp_pyvrp"),
        ("greedy", "mlp", "best", "coverage_greedy"),
    )
    lines = [
        "| K | " + " | ".join(f"{n[0]} (ms)" for n in names) + " | OR-Tools / GN-MLP |",
        "|---" * (len(names) + 2) + "|",
    ]
    for k in KS:
        cells, seconds = [], {}
        for label, core, name, policy in names:
            stats = _stats(root, f"bc_{core}_K{k}", name, policy)
            value = stats.get("seconds_per_episode") if stats else None
            seconds[label] = value
            cells.append("-" if value is None else f"{value * 1000:.1f}")
        speedup = "-"
        if seconds["GN-MLP"] and seconds["VRP, OR-Tools"]:
            speedup = f"{seconds['VRP, OR-Tools'] / seconds['GN-MLP']:.1f}x"
        lines.append(f"| {k} | " + " | ".join(cells) + f" | {speedup} |")
    return "\n".join(lines)


COLOURS = {
    "VRP, OR-Tools": "tab:blue",
    "VRP, PyVRP": "tab:orange",
    "GN-MLP": "tab:green",
    "GN-Linear": "tab:red",
    "greedy": "tab:purple",
    "random": "tab:brown",
}


def plot(rewards: dict[str, list[float | None]], times: dict[str, list[float | None]], out: Path) -> None:
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    for label, values in rewards.items():
        points = [(k, v) for k, v in zip(KS, values, strict=True) if v is not None]
        if points:
            left.plot(*zip(*points, strict=True), marker="o", label=label, color=COLOURS[label])
    left.set_xlabel("K (receptive field = expert horizon, hops)")
    left.set_ylabel("mean episode reward (points visited)")
    left.legend(fontsize=8)
    left.grid(alpha=0.3)
    for label, values in times.items():
        if len(values) != len(KS):  # no timing.json yet
            continue
        points = [(k, v * 1000) for k, v in zip(KS, values, strict=True) if v is not None]
        if points:
            right.plot(*zip(*points, strict=True), marker="o", label=label, color=COLOURS[label])
    right.set_yscale("log")
    right.set_xlabel("K")
    right.set_ylabel("ms per episode (one environment)")
    right.legend(fontsize=8)
    right.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _seeded(run: str, seed: int) -> str:
    """The run folder of `run` trained with `seed`: `run` itself for seed 0, else `run_s<seed>`."""
    return f"{run}_s{seed}" if seed else run


def seed_cells(root: Path, run: str, name: str, seeds: tuple[int, ...]) -> tuple[list[str], list[float]]:
    """The trained policy's reward cell of `run` (RUN/eval/NAME.json) for each training seed, and the
    means of the seeds that have one."""
    cells, values = [], []
    for seed in seeds:
        stats = _stats(root, _seeded(run, seed), name, "trained")
        cells.append(_cell(stats))
        if stats:
            values.append(stats["team_return"]["mean"])
    return cells, values


def seeds_table(root: Path, seeds: tuple[int, ...] = (0, 1, 2)) -> str:
    """GN-MLP and GN-Linear per training seed (seed 0: bc_<core>_K<K>, seed S: bc_<core>_K<K>_s<S>),
    with the mean over the seeds and its 95% t-interval; rows only for the K that have a run."""
    head = [f"{core} seed {seed}" for core in ("GN-MLP", "GN-Linear") for seed in seeds]
    head += ["GN-MLP over seeds", "GN-Linear over seeds"]
    lines = ["| K | " + " | ".join(head) + " |", "|---" * (len(head) + 1) + "|"]
    for k in KS:
        cells, means = [], []
        for core in ("mlp", "linear"):
            core_cells, values = seed_cells(root, f"bc_{core}_K{k}", "best", seeds)
            cells += core_cells
            means.append(over_seeds(values, places=1, each=False))
        if any(cell != "-" for cell in cells):
            lines.append(f"| {k} | " + " | ".join(cells + means) + " |")
    return "\n".join(lines)


def extra_table(root: Path, rows: list[tuple[str, str, str, str]]) -> str:
    lines = ["| setting | policy | reward | coverage | s / episode |", "|---|---|---|---|---|"]
    for setting, run, name, policy in rows:
        stats = _stats(root, run, name, policy)
        if stats is None:
            continue
        seconds = stats.get("seconds_per_episode")
        lines.append(
            f"| {setting} | {policy} | {_cell(stats)} | {stats['metric/coverage']['mean']:.3f} | "
            + ("-" if seconds is None else f"{seconds:.3g}")
            + " |"
        )
    return "\n".join(lines)


def mixed_sizes_table(root: Path, seeds: tuple[int, ...] = (0, 1, 2)) -> str:
    """GN-MLP at K = 9 cloned from 4-robot teams (bc_mlp_K9) and from 4-10-robot teams
    (bc_mlp_K9_n4-10), per training seed: reward on the 4-robot windows (100 episodes) and with 100
    robots on the whole map (10 episodes), with the mean over the seeds and its 95% t-interval."""
    lines = [
        "| trained on | evaluated on | " + " | ".join(f"seed {s}" for s in seeds) + " | over seeds |",
        "|---" * (len(seeds) + 3) + "|",
    ]
    for label, run in (("4 robots", "bc_mlp_K9"), ("4, 6, 8, 10 robots", "bc_mlp_K9_n4-10")):
        for where, name in (("4-robot windows", "best"), ("100 robots, whole map", "full_map_n100")):
            cells, values = seed_cells(root, run, name, seeds)
            if values:
                lines.append(
                    f"| {label} | {where} | " + " | ".join(cells) + f" | {over_seeds(values, places=1, each=False)} |"
                )
    return "\n".join(lines)


STAGES = ("bc", "dagger", "dagger2", "dagger3")  # cloned, then each DAgger round (run folder prefixes)


def linear_dagger_table(root: Path, seeds: tuple[int, ...] = (0, 1, 2)) -> str:
    """GN-Linear at K = 19 per training seed: cloned, after each DAgger round, and each round's
    reward over the OR-Tools expert's on the same episodes; the last row, means over the seeds."""
    expert = _stats(root, "bc_mlp_K19", "vrp_ortools", "vrp_ortools")
    rounds = len(STAGES) - 1
    head = ["seed", "BC", *(f"DAgger round {r}" for r in range(1, rounds + 1))]
    head += [f"round {r} / OR-Tools" for r in range(2, rounds + 1)]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    finals: dict[str, list[float]] = {stage: [] for stage in STAGES[2:]}
    for seed in seeds:
        stats = [_stats(root, _seeded(f"{stage}_linear_K19", seed), "best", "trained") for stage in STAGES]
        ratios = []
        for stage, final in zip(STAGES[2:], stats[2:], strict=True):
            if final and expert:
                finals[stage].append(final["team_return"]["mean"])
                ratios.append(f"{final['team_return']['mean'] / expert['team_return']['mean']:.3f}")
            else:
                ratios.append("-")
        lines.append(f"| {seed} | " + " | ".join(_cell(cell) for cell in stats) + " | " + " | ".join(ratios) + " |")
    means = [over_seeds(values, places=1, each=False) if values else "" for values in finals.values()]
    if any(means):
        lines.append("| over seeds | | | " + " | ".join(means) + " |" + " |" * len(means))
    return "\n".join(lines)


QUIET_EXPERT = ("VRP, OR-Tools (reference settings)", "dagger2_linear_K19", "timing_quiet_vrp_ortools", "vrp_ortools")
QUIET_TIMING = (  # (label, run, eval name, policy): `swarmgnn eval` at K = 19 with nothing else running
    ("GN-Linear, BC then two DAgger rounds", "dagger2_linear_K19", "timing_quiet", "trained"),
    ("GN-Linear, BC", "bc_linear_K19", "timing_quiet", "trained"),
    ("GN-MLP, BC", "bc_mlp_K19", "timing_quiet", "trained"),
    QUIET_EXPERT,
    ("greedy", "dagger2_linear_K19", "timing_quiet_greedy", "coverage_greedy"),
)


def quiet_timing_table(root: Path) -> str:
    """Reward and seconds per episode of the K = 19 policies and experts timed on a quiet machine,
    with the OR-Tools expert's time per episode over each one's."""
    rows = [(label, _stats(root, run, name, policy)) for label, run, name, policy in QUIET_TIMING]
    expert = _stats(root, *QUIET_EXPERT[1:])
    lines = ["| policy | reward | s / episode | OR-Tools / this |", "|---|---|---|---|"]
    for label, stats in rows:
        if stats is None:
            continue
        seconds = stats["seconds_per_episode"]
        ratio = "-" if expert is None else f"{expert['seconds_per_episode'] / seconds:.1f}x"
        lines.append(f"| {label} | {_cell(stats)} | {seconds:.4f} | {ratio} |")
    return "\n".join(lines)


def main() -> None:
    if sys.argv[1:2] == ["--seeds"]:  # the training-seeds table alone (writes no plot)
        print(seeds_table(Path(sys.argv[2] if len(sys.argv) > 2 else "runs/coverage")))
        return
    if sys.argv[1:2] == ["--mixed"]:  # the team-size training table alone (writes no plot)
        print(mixed_sizes_table(Path(sys.argv[2] if len(sys.argv) > 2 else "runs/coverage")))
        return
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/coverage")
    docs = Path(sys.argv[2] if len(sys.argv) > 2 else "docs/results")
    rewards_md, rewards = reward_table(root)
    times_md, times = timing_table(root)
    print("## Mean episode reward vs K\n\n" + rewards_md + "\n")
    print("## Fraction of points of interest visited vs K\n\n" + coverage_table(root) + "\n")
    print("## Training seeds (same datasets and evaluation episodes)\n\n" + seeds_table(root) + "\n")
    print("## Time per episode vs K\n\n" + times_md + "\n")
    print("## Time per episode in a batch of 100 (swarmgnn eval)\n\n" + batched_timing_table(root) + "\n")
    print("## K = 19 in a batch of 100, nothing else running\n\n" + quiet_timing_table(root) + "\n")
    explore = [
        ("exploration, windows", "explore_mlp_K9", "best", policy)
        for policy in ("trained", "coverage_greedy", "random")
    ] + [
        ("exploration, windows", "explore_mlp_K9", "vrp_ortools", "vrp_ortools"),
        ("exploration, windows, omniscient", "explore_mlp_K9", "vrp_ortools_omniscient", "vrp_ortools"),
    ]
    print("## Exploration\n\n" + extra_table(root, explore) + "\n")
    print("## Trained on 4 robots or on 4-10 robots (K = 9)\n\n" + mixed_sizes_table(root) + "\n")
    zero = [
        row
        for task, run in (("coverage", "bc_mlp_K9"), ("exploration", "explore_mlp_K9"))
        for row in [
            *[
                (f"{task}, 100 robots, whole map", run, "full_map_n100", p)
                for p in ("trained", "coverage_greedy", "random")
            ],
            (f"{task}, 100 robots, whole map", run, "full_map_n100_vrp_pyvrp", "vrp_pyvrp"),
        ]
    ]
    after = [
        ("K = 13, BC (the table's GN-MLP)", "bc_mlp_K13", "best", "trained"),
        ("K = 13, BC then PPO (16k transitions)", "ppo_mlp_K13", "best", "trained"),
        ("K = 13, BC then DAgger (9.6k transitions)", "dagger_mlp_K13", "best", "trained"),
        ("K = 13, the expert", "bc_mlp_K13", "vrp_ortools", "vrp_ortools"),
        ("K = 19, BC (the table's GN-MLP)", "bc_mlp_K19", "best", "trained"),
        ("K = 19, BC then DAgger (9.6k transitions)", "dagger_mlp_K19", "best", "trained"),
        ("K = 19, then a second DAgger round (12.8k, beta 0.3, lr 3e-4)", "dagger2_mlp_K19", "best", "trained"),
        ("K = 19, the expert", "bc_mlp_K19", "vrp_ortools", "vrp_ortools"),
        ("K = 19, GN-Linear BC", "bc_linear_K19", "best", "trained"),
        ("K = 19, GN-Linear BC then DAgger (9.6k transitions)", "dagger_linear_K19", "best", "trained"),
        (
            "K = 19, GN-Linear, a second DAgger round (12.8k, beta 0.3, lr 3e-4)",
            "dagger2_linear_K19",
            "best",
            "trained",
        ),
    ]
    print("## After cloning: DAgger and PPO\n\n" + extra_table(root, after) + "\n")
    print("## GN-Linear at K = 19, DAgger per training seed\n\n" + linear_dagger_table(root) + "\n")
    print("## Zero-shot: 100 robots on the whole map\n\n" + extra_table(root, zero) + "\n")
    plot(rewards, times, docs / "coverage_vs_K.png")
    print(f"written {docs / 'coverage_vs_K.png'}")


if __name__ == "__main__":
    main()
