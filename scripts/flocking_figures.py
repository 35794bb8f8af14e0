"""Figures of docs/results/flocking_delayed.md from the eval JSONs of scripts/run_flocking_results.sh.

python scripts/flocking_figures.py plots RUNS_DIR OUT_DIR       # cost vs K, settings, team size
python scripts/flocking_figures.py gif RUN OUT.gif [--steps 400]  # learned policy vs local controller
python scripts/flocking_figures.py table RUNS_DIR               # every evaluation, all metrics
python scripts/flocking_figures.py summary RUNS_DIR             # the tables of flocking_delayed.md
python scripts/flocking_figures.py cost-over-time RUN           # where the trained policy's cost accrues
python scripts/flocking_figures.py cost-vs-k-vel RUNS_DIR OUT.png  # cost vs K with velocity_feature
python scripts/flocking_figures.py cost-vs-k-cohesive RUNS_DIR OUT.png  # the same against the cohesive teacher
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
from swarmgnn.experiment.evaluate import expert_policy, load_trained_net, trained_policy  # noqa: E402
from swarmgnn.experiment.train import load_run_config  # noqa: E402

EXPERTS = ("flocking_central", "flocking_local")
# The experts of the cost-vs-K tables: the two above and the cohesive teacher, where a sweep evaluated it.
K_TABLE_EXPERTS = (*EXPERTS, "flocking_cohesive")
LABELS = {
    "flocking_central": "centralized expert",
    "flocking_local": "local controller (Tanner)",
    "flocking_cohesive": "cohesive teacher (centralized, spacing 0.7 r)",
}


def _eval(path: Path) -> dict:
    return json.loads(path.read_text())


def _stats(results: dict, policy: str, n: int | None = None) -> dict:
    sizes = results["sizes"]
    return sizes[str(n) if n is not None else next(iter(sizes))][policy]


def _cost(results: dict, policy: str, n: int | None = None) -> tuple[float, float]:
    stats = _stats(results, policy, n)["metric/cost"]
    return stats["mean"], stats["ci95"]


def _connected(results: dict, policy: str, n: int | None = None) -> float:
    """Share of the evaluation episodes whose flock ends connected."""
    return float(_stats(results, policy, n)["metric/connected"]["mean"])


# The cost-vs-K sweeps (configs/flocking_corl19.yaml, 8 episodes side by side): radius -> run-name stem; the
# same K = 3 runs in the original regime (one environment) are `corl19_k3_r{radius}-seed0`.
SWEEPS = {"1.0": "corl19x8_k{k}_r1.0", "0.5": "corl19x8_k{k}_r0.5"}
TEAM_SIZE_RUN = "corl19x8_k3_r1.0-seed0"
COHESIVE_TEAM_SIZE_RUN = "coh_vel_k3_r1.0-seed0"  # the cohesive teacher's K = 3 policy, shorter regime
COHESIVE_SIZE_EXPERTS = ("flocking_central", "flocking_cohesive")
SCALINGS = {"density": "start disc sqrt(N/10) (fixed density)", "reference": "start disc N^(1/4) (gym-flock's)"}


SHORT_SWEEP = "short_k{k}_r1.0"  # cost vs K at r = 1.0 in the shorter regime (configs/flocking_k3.yaml)
VEL_SWEEPS = {"1.0": "vel_k{k}_r1.0", "0.5": "vel_k{k}_r0.5"}  # the shorter regime with velocity_feature
# The same against the cohesive teacher (`flocking_cohesive`); its centralized and local experts are
# the velocity sweeps' (the same start states), the teacher evaluated in the cohesive runs themselves.
COHESIVE_SWEEPS = {"1.0": "coh_vel_k{k}_r1.0", "0.5": "coh_vel_k{k}_r0.5"}
COHESIVE_OTHER_SWEEPS = {
    "r = 1.0, shorter regime, plain features, cohesive teacher": "coh_plain_k{k}_r1.0",
    "r = 1.0, original regime (8 side by side), velocity levels, cohesive teacher": "corl19x8_coh_vel_k{k}_r1.0",
}


def k_sweep(runs: Path, radius: str, stem: str | None = None, *expert_stems: str) -> dict[str, list]:
    """Per K: each seed's trained policy (cost, connected share) of the runs `stem` (default: the radius's
    sweep), and the experts' at the radius, each from the first K = 3, seed 0 run that evaluated it:
    `stem`'s, then `expert_stems`' (default the radius's sweep)."""
    table: dict[str, list] = {"K": [], "seeds": [], "connected": [], "mean": []}
    stem = stem or SWEEPS[radius]
    for k in (1, 2, 3, 4):
        paths = sorted(runs.glob(stem.format(k=k) + "-seed*/eval/trained.json"))
        results = [_eval(p) for p in paths]
        costs = [_cost(r, "trained") for r in results]
        table["K"].append(k)
        table["seeds"].append(costs)
        table["connected"].append([_connected(r, "trained") for r in results])
        table["mean"].append(float(np.mean([c[0] for c in costs])) if costs else float("nan"))
    bases = [runs / (s.format(k=3) + "-seed0") / "eval" for s in (stem, *(expert_stems or (SWEEPS[radius],)))]
    for name in K_TABLE_EXPERTS:
        path = next((base / f"{name}.json" for base in bases if (base / f"{name}.json").exists()), None)
        table[name] = [_cost(_eval(path), name), _connected(_eval(path), name)] if path else None
    return table


def cost_vs_k_figure(
    runs: Path, sweeps: dict[str, str], expert_sweeps: dict[str, str] | None, path: Path, label: str
) -> None:
    """Cost vs K per radius (`sweeps`: radius -> run stem): each seed, the mean over seeds, and the
    experts (evaluated in the stem's own K = 3, seed 0 run, else in `expert_sweeps`' for the radius,
    default the radius's sweep)."""
    fig, axes = plt.subplots(1, len(sweeps), figsize=(9, 3.5), dpi=110, sharey=True)
    colours = {"flocking_central": "tab:green", "flocking_local": "tab:red", "flocking_cohesive": "tab:purple"}
    for ax, (radius, stem) in zip(axes, sweeps.items(), strict=True):
        table = k_sweep(runs, radius, stem, (expert_sweeps or SWEEPS)[radius])
        for k, costs in zip(table["K"], table["seeds"], strict=True):
            ax.scatter([k] * len(costs), [c[0] for c in costs], color="tab:blue", s=18, zorder=3)
        ax.plot(table["K"], table["mean"], color="tab:blue", marker="o", label=f"{label}, mean of seeds")
        for name in K_TABLE_EXPERTS:
            if table[name] is not None:
                ax.axhline(table[name][0][0], color=colours[name], linestyle="--", label=LABELS[name])
        ax.set_yscale("log")
        ax.set_xticks(table["K"])
        ax.set_xlabel("K (hops of delayed aggregation)")
        ax.set_title(f"N = 100, r = {radius}, v_max = 3.0")
    axes[0].set_ylabel("episode cost (1000 steps)")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plots(runs: Path, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    cost_vs_k_figure(runs, SWEEPS, None, out / "flocking_cost_vs_k.png", "delayed filter (DAgger)")

    rows = settings_rows(runs)
    if rows:
        fig, ax = plt.subplots(figsize=(7, 3.5), dpi=110)
        x = np.arange(len(rows))
        for i, (label, colour) in enumerate(
            (("K=3 delayed filter", "tab:blue"), (LABELS[EXPERTS[0]], "tab:green"), (LABELS[EXPERTS[1]], "tab:red"))
        ):
            ax.bar(x + (i - 1) * 0.27, [r[1 + i][0] for r in rows], width=0.27, color=colour, label=label)
        ax.set_xticks(x, [r[0] for r in rows], fontsize=7)
        ax.set_yscale("log")
        ax.set_ylabel("episode cost (1000 steps)")
        ax.set_title("K = 3 retrained per setting (N = 100, shorter regime)")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "flocking_settings.png")
        plt.close(fig)

    folder = runs / TEAM_SIZE_RUN / "eval"
    fig, axes = plt.subplots(1, len(SCALINGS), figsize=(9, 3.5), dpi=110, sharey=True)
    for ax, (scaling, title) in zip(axes, SCALINGS.items(), strict=True):
        for policy, colour, label in (
            ("trained", "tab:blue", "K=3 policy trained at N=100"),
            ("flocking_central", "tab:green", LABELS["flocking_central"]),
            ("flocking_local", "tab:red", LABELS["flocking_local"]),
        ):
            path = folder / f"{policy}_sizes_{scaling}.json"
            if not path.exists():
                continue
            results = _eval(path)
            ns = sorted(int(n) for n in results["sizes"])
            ax.plot(ns, [_cost(results, policy, n)[0] for n in ns], marker="o", color=colour, label=label)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("team size N")
        ax.set_title(f"zero-shot, r = 1.0, {title}", fontsize=8)
    axes[0].set_ylabel("episode cost (1000 steps)")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "flocking_team_size.png")
    plt.close(fig)


def settings_rows(runs: Path) -> list[list]:
    """Per setting of the shorter regime: label, then (cost, ci95, connected) of K = 3 and of both experts."""
    settings = [("r = 1.0", "flocking_k3")]
    settings += [(f"r = {v}", f"flocking_k3_r{v}") for v in ("0.5", "2.0", "4.0")]
    settings += [(f"v_max = {v}", f"flocking_k3_v{v}") for v in ("0.5", "1.5", "4.5")]
    settings += [("accel 100 (paper era)", "flocking_k3_a100")]
    rows = []
    for label, name in settings:
        folder = runs / f"{name}-seed0" / "eval"
        paths = [folder / "trained.json"] + [folder / f"{e}.json" for e in EXPERTS]
        if not all(p.exists() for p in paths):
            continue
        row: list = [label]
        for path, policy in zip(paths, ("trained", *EXPERTS), strict=True):
            results = _eval(path)
            row.append((*_cost(results, policy), _connected(results, policy)))
        rows.append(row)
    return rows


def _num(x: float) -> str:
    return f"{x:,.0f}" if x >= 1000 else f"{x:.1f}"


def _k_table(table: dict[str, list]) -> list[str]:
    """Markdown rows of one cost-vs-K table (`k_sweep`)."""
    central = table["flocking_central"]
    lines = [
        "| policy | seed 0 | seed 1 | mean | / centralized | / K=1 | connected at the end |",
        "|---|---|---|---|---|---|---|",
    ]
    k1 = table["mean"][0]
    rows = zip(table["K"], table["seeds"], table["connected"], table["mean"], strict=True)
    for k, costs, connected, mean in rows:
        cells = [f"{_num(c)} ± {_num(ci)}" for c, ci in costs] + [""] * (2 - len(costs))
        ratio = f"{mean / central[0][0]:.2f}x" if central else ""
        shares = ", ".join(f"{x:.2f}" for x in connected)
        ratio_k1 = f"{mean / k1:.2f}"
        lines.append(
            f"| delayed filter K = {k} | {cells[0]} | {cells[1]} | {_num(mean)} | {ratio} | {ratio_k1} | {shares} |"
        )
    for name in K_TABLE_EXPERTS:
        if table[name] is not None:
            (cost, ci), connected = table[name]
            ratio = f"{cost / central[0][0]:.2f}x" if central else ""
            lines.append(f"| {LABELS[name]} | {_num(cost)} ± {_num(ci)} | | | {ratio} | | {connected:.2f} |")
    return lines


def summary(runs: Path) -> str:
    """The tables of flocking_delayed.md: cost vs K per radius, the other settings, team sizes."""
    lines: list[str] = []
    for radius in SWEEPS:
        lines += [f"### r = {radius}", "", *_k_table(k_sweep(runs, radius)), ""]
    lines += ["### r = 1.0, shorter regime", "", *_k_table(k_sweep(runs, "1.0", SHORT_SWEEP)), ""]
    for radius, stem in VEL_SWEEPS.items():
        table = k_sweep(runs, radius, stem, stem)
        lines += [f"### r = {radius}, shorter regime with velocity_feature", "", *_k_table(table), ""]
    for radius, stem in COHESIVE_SWEEPS.items():
        table = k_sweep(runs, radius, stem, VEL_SWEEPS[radius])
        lines += [f"### r = {radius}, shorter regime with velocity_feature, cohesive teacher", "", *_k_table(table), ""]
    for title, stem in COHESIVE_OTHER_SWEEPS.items():
        table = k_sweep(runs, "1.0", stem, COHESIVE_SWEEPS["1.0"], VEL_SWEEPS["1.0"])
        lines += [f"### {title}", "", *_k_table(table), ""]
    lines += [
        "### K = 3, seed 0: one environment (the original) against 8 episodes side by side",
        "",
        "| r | one environment | 8 side by side | connected (one, 8) |",
        "|---|---|---|---|",
    ]
    for radius, stem in SWEEPS.items():
        paths = [
            runs / f"corl19_k3_r{radius}-seed0/eval/trained.json",
            runs / (stem.format(k=3) + "-seed0/eval/trained.json"),
        ]
        if all(p.exists() for p in paths):
            one, eight = (_eval(p) for p in paths)
            (c1, ci1), (c8, ci8) = _cost(one, "trained"), _cost(eight, "trained")
            lines.append(
                f"| {radius} | {_num(c1)} ± {_num(ci1)} | {_num(c8)} ± {_num(ci8)} "
                f"| {_connected(one, 'trained'):.2f}, {_connected(eight, 'trained'):.2f} |"
            )
    lines.append("")
    lines += [
        "### The shorter regime's learner on 1000-step episodes, 20 rounds (seed 0)",
        "",
        "| r | K | cost | / centralized | / K=1 | connected |",
        "|---|---|---|---|---|---|",
    ]
    for radius in SWEEPS:
        paths = {k: runs / f"longer_k{k}_r{radius}-seed0/eval/trained.json" for k in (1, 3, 4)}
        found = {k: _eval(p) for k, p in paths.items() if p.exists()}
        central = k_sweep(runs, radius)["flocking_central"]
        for k, results in found.items():
            cost, ci = _cost(results, "trained")
            ratio = f"{cost / central[0][0]:.2f}x" if central else ""
            k1 = f"{cost / _cost(found[1], 'trained')[0]:.2f}" if 1 in found else ""
            connected = _connected(results, "trained")
            lines.append(f"| {radius} | {k} | {_num(cost)} ± {_num(ci)} | {ratio} | {k1} | {connected:.2f} |")
    lines.append("")
    rows = settings_rows(runs)
    if rows:
        lines += [
            "### Other settings (K = 3, shorter regime, seed 0)",
            "",
            "| setting | K = 3 delayed filter | centralized expert | local controller | K = 3 / centralized "
            "| connected (K = 3, central, local) |",
            "|---|---|---|---|---|---|",
        ]
        for label, trained, central, local in rows:
            lines.append(
                f"| {label} | {_num(trained[0])} ± {_num(trained[1])} | {_num(central[0])} ± {_num(central[1])} "
                f"| {_num(local[0])} ± {_num(local[1])} | {trained[0] / central[0]:.2f}x "
                f"| {trained[2]:.2f}, {central[2]:.2f}, {local[2]:.2f} |"
            )
        lines.append("")
    lines += team_size_tables(runs / TEAM_SIZE_RUN / "eval", EXPERTS, "K = 3 policy")
    lines += team_size_tables(runs / COHESIVE_TEAM_SIZE_RUN / "eval", COHESIVE_SIZE_EXPERTS, "K = 3, cohesive teacher")
    return "\n".join(lines)


def team_size_tables(folder: Path, experts: tuple[str, str], policy_label: str) -> list[str]:
    """Markdown tables of a policy trained at N = 100 (`trained_sizes_{scaling}.json`) and two experts
    (`{expert}_sizes_{scaling}.json`) at other team sizes, one per reset scaling evaluated."""
    lines: list[str] = []
    for scaling, title in SCALINGS.items():
        paths = {p: folder / f"{p}_sizes_{scaling}.json" for p in ("trained", *experts)}
        if not all(path.exists() for path in paths.values()):
            continue
        results = {p: _eval(path) for p, path in paths.items()}
        first, second = (LABELS[e] for e in experts)
        lines += [
            f"### Team sizes, {policy_label}, {title}",
            "",
            f"| N | {policy_label} (trained at N = 100) | {first} | {second} | policy / centralized "
            "| connected (policy, experts) |",
            "|---|---|---|---|---|---|",
        ]
        for n in sorted(int(k) for k in results["trained"]["sizes"]):
            cost = {p: _cost(r, p, n) for p, r in results.items()}
            conn = ", ".join(f"{_connected(r, p, n):.2f}" for p, r in results.items())
            cells = " | ".join(f"{_num(cost[p][0])} ± {_num(cost[p][1])}" for p in results)
            lines.append(f"| {n:,} | {cells} | {cost['trained'][0] / cost['flocking_central'][0]:.2f}x | {conn} |")
        lines.append("")
    return lines


def _row(results: dict, policy: str, n: int | None = None) -> str:
    stats = _stats(results, policy, n)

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
    folders = [
        folder
        for stem in ("corl19", "short", "longer", "flocking_k3")
        for folder in sorted(runs.glob(f"{stem}*-seed*/eval"))
    ]
    for folder in folders:
        for name in ("trained", *EXPERTS):
            path = folder / f"{name}.json"
            if path.exists():
                lines.append(f"| {folder.parent.name} | {name} | {_row(_eval(path), name)} |")
    folder = runs / TEAM_SIZE_RUN / "eval"
    for scaling in SCALINGS:
        lines += ["", f"reset scaling: {scaling}", "", "| N | policy " + head, "|---|---|---|---|---|---|---|---|"]
        for name in ("trained", *EXPERTS):
            path = folder / f"{name}_sizes_{scaling}.json"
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
            policy = trained_policy(load_trained_net(config, run, env, run / "checkpoints" / "best.pt"))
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


COST_TIMES = (10, 30, 50, 100, 200, 500, 1000)


def cost_over_time(run: Path, episodes: int, seed: int) -> str:
    """A Markdown table: the cost accrued by step t and the cost of step t, mean over `episodes`
    1000-step episodes from the evaluation starts (`seed`), for the run's best checkpoint, the
    centralized expert and the cohesive teacher."""
    config = load_run_config(run)
    rows = ["| policy | " + " | ".join(f"by step {t}" for t in COST_TIMES) + " | cost of step 1000 |"]
    rows.append("|---" * (len(COST_TIMES) + 2) + "|")
    for name in ("trained", "flocking_central", "flocking_cohesive"):
        env = build_task(config.task, seed=0, num_envs=episodes, max_steps=COST_TIMES[-1])
        if name == "trained":
            policy = trained_policy(load_trained_net(config, run, env, run / "checkpoints" / "best.pt"))
        else:
            policy = expert_policy(name, seed)
        obs, costs = env.reset(seed=seed), []
        with torch.no_grad():
            for _ in range(COST_TIMES[-1]):
                result = env.step(policy(obs, env))
                obs = result.obs
                costs.append(-result.info["team_reward"].double().mean())
        per_step = torch.stack(costs)
        accrued = per_step.cumsum(0)
        cells = [f"{float(accrued[t - 1]):.1f}" for t in COST_TIMES] + [f"{float(per_step[-1]):.4f}"]
        rows.append(f"| {LABELS.get(name, 'trained (best checkpoint)')} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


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
    m = sub.add_parser("summary")
    m.add_argument("runs", type=Path)
    v = sub.add_parser("cost-vs-k-vel")
    v.add_argument("runs", type=Path)
    v.add_argument("out", type=Path)
    h = sub.add_parser("cost-vs-k-cohesive")
    h.add_argument("runs", type=Path)
    h.add_argument("out", type=Path)
    c = sub.add_parser("cost-over-time")
    c.add_argument("run", type=Path)
    c.add_argument("--episodes", type=int, default=8)
    c.add_argument("--seed", type=int, default=10_000)
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.command == "plots":
        plots(args.runs, args.out)
    elif args.command == "table":
        print(tables(args.runs))
    elif args.command == "summary":
        print(summary(args.runs))
    elif args.command == "cost-vs-k-vel":
        cost_vs_k_figure(args.runs, VEL_SWEEPS, VEL_SWEEPS, args.out, "delayed filter + velocity levels (DAgger)")
    elif args.command == "cost-vs-k-cohesive":
        label = "velocity levels, DAgger on the cohesive teacher"
        cost_vs_k_figure(args.runs, COHESIVE_SWEEPS, VEL_SWEEPS, args.out, label)
    elif args.command == "cost-over-time":
        print(cost_over_time(args.run, args.episodes, args.seed))
    else:
        gif(args.run, args.out, args.steps, args.every, args.seed)


if __name__ == "__main__":
    main()
