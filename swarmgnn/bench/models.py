"""`swarmgnn bench models`: forward latency of the backbones against team size N and depth K on
the radius graph, and the overhead of the `gnn` backbone over bare PyG layers.

The graph: one environment of N robots spread uniformly over a square sized so that a robot has
about 6 others within the communication radius 1; edges (both directions, no self loops) and
edge features (relative position and distance) from `swarmgnn.graphs.neighbours.build_graph`.
Every forward pass runs under `torch.no_grad()`; a latency is the median over repeats of one call.
"""

from __future__ import annotations

import json
import math
import os
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
import torch_geometric
from torch import nn
from torch_geometric.nn import GATConv

from swarmgnn.core.graph import GraphBatch
from swarmgnn.graphs.neighbours import build_graph
from swarmgnn.models import build_backbone

NODE_DIM = 8
EDGE_DIM = 3
NEIGHBOURS = 6.0
MODELS: dict[str, tuple[str, Callable[[int], dict[str, Any]]]] = {
    "GAT": ("gnn", lambda k: {"conv": "gat", "hidden": [32] * k}),
    "TransformerConv": ("gnn", lambda k: {"conv": "transformer", "hidden": [32] * k}),
    "GN-MLP": ("graphnet", lambda k: {"core": "mlp", "steps": k, "latent": 16, "out_dim": 32}),
}


def radius_graph(n: int, seed: int = 0) -> GraphBatch:
    """One environment of `n` robots at a density of about `NEIGHBOURS` within radius 1."""
    g = torch.Generator().manual_seed(seed)
    side = math.sqrt(n * math.pi / NEIGHBOURS)
    pos = torch.rand(1, n, 2, generator=g) * side
    return build_graph(torch.randn(1, n, NODE_DIM, generator=g), pos, "radius", radius=1.0)


def _median_ms(fn: Callable[[], Any], seconds: float, min_repeats: int = 5) -> float:
    """Median wall time of one `fn()` call in ms, repeated for `seconds` (at least `min_repeats`)."""
    fn()  # warm-up
    times: list[float] = []
    start = time.perf_counter()
    while len(times) < min_repeats or time.perf_counter() - start < seconds:
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1000.0 * statistics.median(times)


class BareGAT(nn.Module):
    """Reference: PyG `GATConv` layers called directly in a loop, ReLU after each, the same
    configuration as the `gnn` backbone with `conv: gat` (self loops, residual, edge features)."""

    def __init__(self, widths: list[int], edge_features: bool) -> None:
        super().__init__()
        dims = [NODE_DIM, *widths]
        edge_dim = EDGE_DIM if edge_features else None
        self.convs = nn.ModuleList(
            GATConv(i, o, heads=1, concat=False, add_self_loops=True, edge_dim=edge_dim, residual=True)
            for i, o in zip(dims[:-1], dims[1:], strict=True)
        )
        self.edge_features = edge_features

    def forward(self, x: torch.Tensor, edge_index: torch.Tensor, edge_attr: torch.Tensor) -> torch.Tensor:
        attr = edge_attr if self.edge_features else None
        for conv in self.convs:
            x = torch.relu(conv(x, edge_index, edge_attr=attr))
        return x


def _latency(sizes: list[int], depths: list[int], seconds: float) -> list[dict[str, Any]]:
    rows = []
    for n in sizes:
        graph = radius_graph(n)
        for model, (backbone, options) in MODELS.items():
            for k in depths:
                torch.manual_seed(0)
                net = build_backbone(backbone, NODE_DIM, EDGE_DIM, options(k)).eval()
                with torch.no_grad():
                    ms = _median_ms(lambda net=net, graph=graph: net(graph), seconds)
                rows.append(
                    {
                        "model": model,
                        "N": n,
                        "K": k,
                        "edges": graph.num_edges,
                        "ms": round(ms, 4),
                        "edges_per_s": round(graph.num_edges / (ms / 1000.0)),
                    }
                )
                print(f"  {model:<16} N={n:<6} K={k}  {ms:9.3f} ms  {graph.num_edges / ms * 1000:,.0f} edges/s")
    return rows


def _overhead(sizes: list[int], seconds: float, rounds: int = 5) -> list[dict[str, Any]]:
    """The 3-layer hidden-32 `gnn` GAT backbone against `BareGAT` on the same graph, timed in
    alternating rounds so that a change in machine load hits both sides alike."""
    rows = []
    for n in sizes:
        graph = radius_graph(n)
        for edge_features in (True, False):
            torch.manual_seed(0)
            options = {"conv": "gat", "hidden": [32, 32, 32], "edge_features": edge_features}
            ours = build_backbone("gnn", NODE_DIM, EDGE_DIM, options).eval()
            bare = BareGAT([32, 32, 32], edge_features).eval()
            bare.load_state_dict({k: v for k, v in ours.state_dict().items() if k.startswith("convs.")})
            ms_ours, ms_bare = [], []
            with torch.no_grad():
                assert torch.allclose(ours(graph), bare(graph.x, graph.edge_index, graph.edge_attr), atol=1e-5)
                args = (graph.x, graph.edge_index, graph.edge_attr)
                for _ in range(rounds):
                    ms_bare.append(_median_ms(lambda bare=bare, args=args: bare(*args), seconds))
                    ms_ours.append(_median_ms(lambda ours=ours, graph=graph: ours(graph), seconds))
            ratio = statistics.median(o / b for o, b in zip(ms_ours, ms_bare, strict=True))
            row = {
                "N": n,
                "edges": graph.num_edges,
                "edge_features": edge_features,
                "bare_ms": round(statistics.median(ms_bare), 4),
                "swarmgnn_ms": round(statistics.median(ms_ours), 4),
                "ratio": round(ratio, 4),
                "goal": 1.15,
                "met": ratio <= 1.15,
            }
            rows.append(row)
            print(f"  overhead N={n} edge_features={edge_features}: {row}")
    return rows


def machine(threads: int) -> dict[str, Any]:
    return {
        "cpu_count": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
        "platform": platform.platform(),
        "torch": str(torch.__version__),
        "torch_geometric": str(torch_geometric.__version__),
        "threads": threads,
        "load_average": [round(v, 2) for v in os.getloadavg()],
    }


def run_bench(
    sizes: list[int], depths: list[int], overhead_sizes: list[int], seconds: float, threads: int = 1
) -> dict[str, Any]:
    """All measurements; `seconds` is the time budget of one latency measurement."""
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        before = machine(threads)
        latency = _latency(sizes, depths, seconds)
        overhead = _overhead(overhead_sizes, seconds)
        after = machine(threads)
    finally:
        torch.set_num_threads(previous)
    return {
        "machine": {**before, "load_average_after": after["load_average"]},
        "graph": {"kind": "radius 1, uniform square", "neighbours": NEIGHBOURS, "node_dim": NODE_DIM, "edge_dim": 3},
        "models": {name: {"backbone": b, "options(K=3)": opts(3)} for name, (b, opts) in MODELS.items()},
        "latency": latency,
        "overhead": overhead,
    }


def write_results(results: dict[str, Any], out: Path) -> list[Path]:
    """`out` (JSON), the markdown table and the plot next to it (same stem)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    md = out.with_suffix(".md")
    md.write_text(markdown(results))
    png = out.with_suffix(".png")
    plot(results, png)
    return [out, md, png]


def markdown(results: dict[str, Any]) -> str:
    m = results["machine"]
    sizes = sorted({r["N"] for r in results["latency"]})
    lines = [
        "# `swarmgnn bench models`",
        "",
        "    swarmgnn bench models        # writes docs/results/bench_models.{json,md,png}",
        "",
        f"Machine: {m['cpu_count']} CPU cores ({m['processor']}), torch {m['torch']}, torch-geometric "
        f"{m['torch_geometric']}, {m['threads']} torch thread(s); load average (1, 5, 15 min) "
        f"{m['load_average']} before, {m['load_average_after']} after (other processes shared the machine "
        "when the load average is above 0).",
        "",
    ]
    if m["load_average"][0] > 0.5 * (m["cpu_count"] or 1):
        lines += [
            "**The machine was busy** while this ran: absolute times are inflated and noisy; the overhead "
            "ratios come from alternating rounds, so both sides saw the same load.",
            "",
        ]
    lines += [
        "Graph: one environment, N robots uniform in a square sized for about 6 neighbours within "
        "radius 1 (edges both ways, no self loops; edge features: relative position, distance), node "
        "features 8. Latency: median of repeated `forward` calls under `torch.no_grad()`. K: layers "
        "(GAT, TransformerConv, width 32, edge features on) or core steps (GN-MLP, latent 16).",
        "",
        "## Forward latency (ms) and edges per second",
        "",
        "| model | K | " + " | ".join(f"N = {n:,}" for n in sizes) + " | edges/s at N = " + f"{sizes[-1]:,} |",
        "|---|---|" + "---|" * len(sizes) + "---|",
    ]
    by_key = {(r["model"], r["K"], r["N"]): r for r in results["latency"]}
    for model in results["models"]:
        for k in sorted({r["K"] for r in results["latency"]}):
            cells = [f"{by_key[(model, k, n)]['ms']:.3f}" for n in sizes]
            eps = by_key[(model, k, sizes[-1])]["edges_per_s"]
            lines.append(f"| {model} | {k} | " + " | ".join(cells) + f" | {eps / 1e6:.2f} M |")
    edges = {r["N"]: r["edges"] for r in results["latency"]}
    lines += ["", "Edges: " + ", ".join(f"N = {n:,}: {edges[n]:,}" for n in sizes) + ".", ""]
    lines += [
        "## Overhead: 3-layer hidden-32 `gnn` GAT backbone vs bare PyG `GATConv` layers",
        "",
        "Bare: three `GATConv(heads=1, concat=False, add_self_loops=True, residual=True, edge_dim)` "
        "called in a loop with ReLU, same weights, graph and threads; timed in 5 alternating rounds, "
        "ratio = median of the per-round ratios. The outputs are checked equal first. The `gnn` backbone adds "
        "the self loops (edge feature: mean of the incoming ones) once per forward pass; the bare layers add "
        "them in every layer, as `GATConv` does.",
        "",
        "| N | edge features | bare (ms) | swarmgnn (ms) | ratio | goal <= 1.15 |",
        "|---|---|---|---|---|---|",
    ]
    for r in results["overhead"]:
        lines.append(
            f"| {r['N']:,} | {'on' if r['edge_features'] else 'off'} | {r['bare_ms']:.3f} | "
            f"{r['swarmgnn_ms']:.3f} | **{r['ratio']:.3f}x** | {'met' if r['met'] else 'not met'} |"
        )
    return "\n".join(lines) + "\n"


def plot(results: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    depths = sorted({r["K"] for r in results["latency"]})
    sizes = sorted({r["N"] for r in results["latency"]})
    k_show = 3 if 3 in depths else depths[-1]
    for model in results["models"]:
        rows = sorted((r for r in results["latency"] if r["model"] == model and r["K"] == k_show), key=lambda r: r["N"])
        axes[0].plot([r["N"] for r in rows], [r["ms"] for r in rows], marker="o", label=model)
        rows = sorted(
            (r for r in results["latency"] if r["model"] == model and r["N"] == sizes[-1]), key=lambda r: r["K"]
        )
        axes[1].plot([r["K"] for r in rows], [r["ms"] for r in rows], marker="o", label=model)
    axes[0].set(xscale="log", yscale="log", xlabel="robots N", ylabel="forward latency (ms)", title=f"K = {k_show}")
    axes[1].set(xlabel="layers / steps K", ylabel="forward latency (ms)", title=f"N = {sizes[-1]:,}", xticks=depths)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    m = results["machine"]
    fig.suptitle(f"radius graph, ~6 neighbours; {m['cpu_count']} cores, {m['threads']} thread(s), torch {m['torch']}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
