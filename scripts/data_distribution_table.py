"""The tables and plots of docs/results/data_distribution.md.

    .venv/bin/python scripts/data_distribution_table.py [docs/results]

Reads docs/results/data_distribution/baselines.json (scripts/data_distribution_baselines.py) and the
evaluations RUN/eval/*.json of the runs under runs/dd/; prints Markdown tables and writes
data_distribution_power.png and data_distribution_team_size.png.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ORIGINAL_BASELINES = ("mst", "random_flooding", "round_robin")
BASELINES = (*ORIGINAL_BASELINES, "aoi_scheduler", "velocity_scheduler")
LABELS = {
    "mst": "MST",
    "random_flooding": "random flooding",
    "round_robin": "round robin",
    "aoi_scheduler": "centralized scheduler",
    "velocity_scheduler": "velocity scheduler",
}
# The original's tuned baselines at 40 stationary robots (Learning-Connectivity,
# tuned_baselines_csv/old/tuned-power.csv, MIT licence): mean AoI by transmission range.
ORIGINAL_POWER = {  # power fraction (range / 250 m)^2 -> (random flooding, MST, round robin)
    0.64: (76.29, 63.86, 69.77),
    1.0: (44.88, 44.58, 46.52),
    4.0: (15.44, 16.73, 19.34),
    9.0: (12.30, 13.88, 18.08),
    16.0: (11.49, 13.04, 18.07),
}
POWERS = (
    ("power_0.2", 0.2),
    ("power_0.5", 0.5),
    ("power_0.64", 0.64),
    ("power_0.75", 0.75),
    ("stationary_40", 1.0),
    ("power_4", 4.0),
    ("power_9", 9.0),
    ("power_16", 16.0),
)
SIZES = (("n_20", 20), ("stationary_40", 40), ("n_80", 80), ("n_160", 160))


def cell(entry: dict | None) -> str:
    if not entry:
        return "-"
    text = f"{entry['aoi']:.1f} ± {entry['aoi_ci']:.1f}"
    return text + (f" (p {entry['p']})" if entry.get("p") else "")


def learned_by_size(run: Path) -> dict[int, float]:
    """Mean AoI of a run's policy by team size, from its evaluations n40, sizes and n160."""
    out: dict[int, float] = {}
    for name in ("sizes", "n40", "n160"):
        path = run / "eval" / f"{name}.json"
        if path.is_file():
            for n, policies in json.loads(path.read_text())["sizes"].items():
                out[int(n)] = policies["trained"]["metric/aoi"]["mean"]
    return dict(sorted(out.items()))


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("docs/results")
    data = json.loads((out / "data_distribution" / "baselines.json").read_text())
    print("| setting | " + " | ".join(LABELS[b] for b in BASELINES) + " |")
    print("|---|" + "---|" * len(BASELINES))
    for name, entry in data.items():
        print(f"| {name} | " + " | ".join(cell(entry.get(b)) for b in BASELINES) + " |")
    print()
    print("| power (range) | " + " | ".join(f"{LABELS[b]} (original)" for b in ORIGINAL_BASELINES) + " |")
    print("|---|" + "---|" * len(ORIGINAL_BASELINES))
    for fraction, original in ORIGINAL_POWER.items():
        name = next((n for n, f in POWERS if f == fraction), None)
        if fraction == 0.64 and "power_0.64_connect_200" in data:
            name = "power_0.64_connect_200"  # starts connected at 200 m, as the original draws them
        if name not in data:
            continue
        ours = data[name]
        row = [f"{ours[b]['aoi']:.1f} ({original[(1, 0, 2)[i]]:.1f})" for i, b in enumerate(ORIGINAL_BASELINES)]
        print(f"| {fraction} ({250 * fraction**0.5:.0f} m) | " + " | ".join(row) + " |")

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, table, xlabel in ((axes[0], POWERS, "transmit power (fraction of full)"), (axes[1], SIZES, "robots")):
        for baseline in BASELINES:
            xs = [x for name, x in table if baseline in data.get(name, {})]
            ys = [data[name][baseline]["aoi"] for name, _ in table if baseline in data.get(name, {})]
            if xs:  # the velocity scheduler runs on moving robots only, none of these settings
                ax.plot(xs, ys, marker="o", label=LABELS[baseline])
        ax.set_xscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("mean AoI (time units)")
        ax.grid(alpha=0.3)
    axes[0].plot(list(ORIGINAL_POWER), [v[1] for v in ORIGINAL_POWER.values()], "k--", label="MST, original")
    for k, style in ((0, "s:"), (1, "^:"), (3, "D:"), (5, "v:")):
        sizes = learned_by_size(Path("runs/dd") / f"dagger_K{k}_s0")
        if sizes:
            axes[1].plot(list(sizes), list(sizes.values()), style, label=f"GN-MLP DAgger, K = {k}")
    axes[1].legend()
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(out / "data_distribution_baselines.png", dpi=110)


if __name__ == "__main__":
    main()
