"""Figures of docs/results/flocking_delayed.md from the eval JSONs of scripts/run_flocking_results.sh.

python scripts/flocking_figures.py plots RUNS_DIR OUT_DIR       # cost vs K, settings, team size
python scripts/flocking_figures.py gif RUN OUT.gif [--steps 400]  # learned policy vs local controller
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import imageio.v2 as imageio
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from swarmgnn.experiment.build import build_task  # noqa: E402
from swarmgnn.experiment.evaluate import expert_policy, greedy_policy, load_trained_net  # noqa: E402
from swarmgnn.experiment.train import load_run_config  # noqa: E402

EXPERTS = ("flocking_central", "flocking_local")
LABELS = {"flocking_central": "centralized expert", "flocking_local": "local controller (Tanner)"}


def _eval(path: Path) -> dict:
    return json.loads(path.read_text())


def _cost(results: dict, policy: str, n: int | None = None) -> tuple[float, float]:
    sizes = results["sizes"]
    stats = sizes[str(n) if n is not None else next(iter(sizes))][policy]["metric/cost"]
    return stats["mean"], stats["ci95"]


# The K sweeps: run-name suffix -> communication radius (N = 100, v_max = 3.0).
SWEEPS = {"": "1.0", "_r0.5": "0.5"}


def k_sweep(runs: Path, suffix: str = "") -> dict[str, list]:
    """Per K: mean cost of each seed's trained policy (runs `flocking_k{K}{suffix}-seed*`), and
    the experts' costs at the sweep's radius (N = 100)."""
    table: dict[str, list] = {"K": [], "seeds": [], "mean": []}
    for k in (1, 2, 3, 4):
        paths = sorted(runs.glob(f"flocking_k{k}{suffix}-seed*/eval/trained.json"))
        costs = [_cost(_eval(p), "trained")[0] for p in paths]
        table["K"].append(k)
        table["seeds"].append(costs)
        table["mean"].append(float(np.mean(costs)) if costs else float("nan"))
    base = next(iter(sorted(runs.glob(f"flocking_k3{suffix}-seed*/eval"))), None)
    for name in EXPERTS:
        found = base is not None and (base / f"{name}.json").exists()
        table[name] = [_cost(_eval(base / f"{name}.json"), name)[0]] if found else [float("nan")]
    return table


def plots(runs: Path, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, len(SWEEPS), figsize=(9, 3.5), dpi=110, sharey=True)
    colours = {"flocking_central": "tab:green", "flocking_local": "tab:red"}
    for ax, (suffix, radius) in zip(axes, SWEEPS.items(), strict=True):
        table = k_sweep(runs, suffix)
        for k, costs in zip(table["K"], table["seeds"], strict=True):
            ax.scatter([k] * len(costs), costs, color="tab:blue", s=18, zorder=3)
        ax.plot(table["K"], table["mean"], color="tab:blue", marker="o", label="delayed filter (DAgger), mean of seeds")
        for name in EXPERTS:
            ax.axhline(table[name][0], color=colours[name], linestyle="--", label=LABELS[name])
        ax.set_yscale("log")
        ax.set_xticks(table["K"])
        ax.set_xlabel("K (hops of delayed aggregation)")
        ax.set_title(f"N = 100, r = {radius}, v_max = 3.0")
    axes[0].set_ylabel("episode cost (1000 steps)")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "flocking_cost_vs_k.png")
    plt.close(fig)

    settings = [("r", v, f"flocking_k3_r{v}") for v in ("0.5", "2.0", "4.0")]
    settings += [("v_max", v, f"flocking_k3_v{v}") for v in ("0.5", "1.5", "4.5")]
    rows = []
    for key, value, name in settings:
        folder = next(iter(sorted(runs.glob(f"{name}-seed*/eval"))), None)
        if folder is None or not (folder / "trained.json").exists():
            continue
        row = [f"{key}={value}", _cost(_eval(folder / "trained.json"), "trained")[0]]
        row += [_cost(_eval(folder / f"{e}.json"), e)[0] for e in EXPERTS]
        rows.append(row)
    if rows:
        fig, ax = plt.subplots(figsize=(6, 3.5), dpi=110)
        x = np.arange(len(rows))
        for i, (label, colour) in enumerate(
            (("K=3 delayed filter", "tab:blue"), (LABELS[EXPERTS[0]], "tab:green"), (LABELS[EXPERTS[1]], "tab:red"))
        ):
            ax.bar(x + (i - 1) * 0.27, [r[1 + i] for r in rows], width=0.27, color=colour, label=label)
        ax.set_xticks(x, [r[0] for r in rows])
        ax.set_yscale("log")
        ax.set_ylabel("episode cost (1000 steps)")
        ax.set_title("K = 3 retrained per setting (N = 100)")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "flocking_settings.png")
        plt.close(fig)

    folder = runs / "flocking_k3-seed0" / "eval"
    if (folder / "trained_sizes.json").exists():
        fig, ax = plt.subplots(figsize=(5, 3.5), dpi=110)
        for policy, colour, label in (
            ("trained", "tab:blue", "K=3 policy trained at N=100"),
            ("flocking_central", "tab:green", LABELS["flocking_central"]),
            ("flocking_local", "tab:red", LABELS["flocking_local"]),
        ):
            path = folder / f"{policy}_sizes.json"
            if not path.exists():
                continue
            results = _eval(path)
            ns = sorted(int(n) for n in results["sizes"])
            ax.plot(ns, [_cost(results, policy, n)[0] for n in ns], marker="o", color=colour, label=label)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("team size N")
        ax.set_ylabel("episode cost (1000 steps)")
        ax.set_title("zero-shot across team sizes (r = 1.0)")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "flocking_team_size.png")
        plt.close(fig)


def _row(results: dict, policy: str, n: int | None = None) -> str:
    sizes = results["sizes"]
    stats = sizes[str(n) if n is not None else next(iter(sizes))][policy]

    def cell(key: str, digits: int) -> str:
        return f"{stats[key]['mean']:.{digits}f} ± {stats[key]['ci95']:.{digits}f}"

    return (
        f"{cell('metric/cost', 1)} | {cell('metric/final_velocity_variance', 4)} | {cell('metric/min_spacing', 3)} | "
        f"{cell('metric/mean_spacing', 3)} | {stats['metric/connected']['mean']:.2f} | {cell('metric/collisions', 1)}"
    )


def tables(runs: Path) -> str:
    """Markdown tables (mean ± 95% CI over the evaluation episodes) of every eval JSON."""
    head = "| cost | final vel. var. | min spacing | mean spacing | connected | collisions |"
    lines = [
        "# Flocking with delayed communication: every evaluation, 1000-step episodes, mean ± 95% CI",
        "",
        "Written by `python scripts/flocking_figures.py table runs/flocking`; see flocking_delayed.md.",
        "",
        "| run | policy " + head,
        "|---|---|---|---|---|---|---|---|",
    ]
    for folder in sorted(runs.glob("flocking_k*-seed*/eval")):
        for name in ("trained", *EXPERTS):
            path = folder / f"{name}.json"
            if path.exists():
                lines.append(f"| {folder.parent.name} | {name} | {_row(_eval(path), name)} |")
    folder = runs / "flocking_k3-seed0" / "eval"
    lines += ["", "| N | policy " + head, "|---|---|---|---|---|---|---|---|"]
    for name in ("trained", *EXPERTS):
        path = folder / f"{name}_sizes.json"
        if path.exists():
            results = _eval(path)
            for n in sorted(int(k) for k in results["sizes"]):
                lines.append(f"| {n} | {name} | {_row(results, name, n)} |")
    return "\n".join(lines)


@torch.no_grad()
def gif(run: Path, out: Path, steps: int, every: int, seed: int) -> None:
    """One episode from the same start: the trained policy (left) and the local controller (right)."""
    config = load_run_config(run)
    panels = []
    for policy_name in ("trained", "flocking_local"):
        env = build_task(config.task, seed=seed, num_envs=1, max_steps=steps + 1)
        if policy_name == "trained":
            policy = greedy_policy(load_trained_net(config, run, env, run / "checkpoints" / "best.pt"))
        else:
            policy = expert_policy(policy_name, seed)
        obs = env.reset(seed=seed)
        frames, cost = [], 0.0
        for t in range(steps):
            if t % every == 0:
                s = env.state()
                frames.append((s["pos"][0].clone().numpy(), s["vel"][0].clone().numpy(), t, cost))
            result = env.step(policy(obs, env).clamp(-1, 1))
            cost += float(-result.reward[0, 0])
            obs = result.obs
        panels.append(frames)
    images = []
    titles = (f"learned (K={config.task.options.levels}, delayed)", "local controller")
    for left, right in zip(*panels, strict=True):
        fig, axes = plt.subplots(1, 2, figsize=(8, 4), dpi=70)
        for ax, (pos, vel, t, cost), title in zip(axes, (left, right), titles, strict=True):
            centre = pos.mean(0)
            ax.quiver(pos[:, 0], pos[:, 1], vel[:, 0], vel[:, 1], color="tab:blue", scale=40, width=0.004)
            ax.scatter(pos[:, 0], pos[:, 1], s=6, color="k")
            ax.set_xlim(centre[0] - 8, centre[0] + 8)
            ax.set_ylim(centre[1] - 8, centre[1] + 8)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"{title}\nstep {t}, cost so far {cost:.0f}", fontsize=9)
        fig.tight_layout()
        fig.canvas.draw()
        images.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
        plt.close(fig)
    out.parent.mkdir(parents=True, exist_ok=True)
    imageio.mimsave(out, images, duration=0.1, loop=0)


def main() -> None:
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("plots")
    p.add_argument("runs", type=Path)
    p.add_argument("out", type=Path)
    g = sub.add_parser("gif")
    g.add_argument("run", type=Path)
    g.add_argument("out", type=Path)
    g.add_argument("--steps", type=int, default=400)
    g.add_argument("--every", type=int, default=8)
    g.add_argument("--seed", type=int, default=10_000)
    t = sub.add_parser("table")
    t.add_argument("runs", type=Path)
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.command == "plots":
        plots(args.runs, args.out)
    elif args.command == "table":
        print(tables(args.runs))
    else:
        gif(args.run, args.out, args.steps, args.every, args.seed)


if __name__ == "__main__":
    main()
