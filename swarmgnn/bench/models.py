"""`swarmgnn bench models`: forward latency of the backbones against team size N and depth K on
the radius graph, and the overhead of the `gnn` backbone over bare PyG layers.

The graph: one environment of N robots spread uniformly over a square sized so that a robot has
about 6 others within the communication radius 1; edges (both directions, no self loops) and
edge features (relative position and distance) from `swarmgnn.graphs.build_graph`.
Every forward pass runs under `torch.no_grad()`; a latency is the median over repeats of one call.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch
from torch import nn
from torch_geometric.nn import GATConv

from swarmgnn.bench import machine, settings
from swarmgnn.bench.results import ResultFiles, heading, write_results
from swarmgnn.core.graph import GraphBatch
from swarmgnn.graphs import build_graph
from swarmgnn.models import build_backbone

if TYPE_CHECKING:
    from matplotlib.figure import Figure

NODE_DIM = 8
EDGE_DIM = 3
NEIGHBOURS = 6.0
MODELS: dict[str, tuple[str, Callable[[int], dict[str, Any]]]] = {
    "GAT": ("gnn", lambda k: {"conv": "gat", "hidden": [32] * k}),
    "TransformerConv": ("gnn", lambda k: {"conv": "transformer", "hidden": [32] * k}),
    "GN-MLP": ("graphnet", lambda k: {"core": "mlp", "steps": k, "latent": 16, "out_dim": 32}),
}
PACKAGES = ("torch_geometric",)
FULL = settings.FULL["models"]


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


def _latency(sizes: Sequence[int], depths: Sequence[int], seconds: float) -> list[dict[str, Any]]:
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


def _overhead(sizes: Sequence[int], seconds: float, rounds: int = 5) -> list[dict[str, Any]]:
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


def run_bench(
    sizes: Sequence[int] = FULL["sizes"],
    depths: Sequence[int] = FULL["depths"],
    overhead_sizes: Sequence[int] = FULL["overhead_sizes"],
    seconds: float = FULL["seconds"],
    threads: int = 1,
) -> dict[str, Any]:
    """All measurements; `seconds` is the time budget of one latency measurement."""
    with machine.torch_threads(threads):
        info = machine.machine_info(PACKAGES)
        latency = _latency(sizes, depths, seconds)
        overhead = _overhead(overhead_sizes, seconds)
        machine.finish(info)
    return {
        "machine": info,
        "graph": {"kind": "radius 1, uniform square", "neighbours": NEIGHBOURS, "node_dim": NODE_DIM, "edge_dim": 3},
        "models": {name: {"backbone": b, "options(K=3)": opts(3)} for name, (b, opts) in MODELS.items()},
        "latency": latency,
        "overhead": overhead,
    }


def write(results: dict[str, Any], out: Path, command: str | None = None) -> list[Path]:
    """Write `out` (JSON), the Markdown tables and the figure beside it (same stem).

    The page shows `command`, by default `swarmgnn bench models --out OUT`.
    """
    return write_results(results, out, markdown, command or f"swarmgnn bench models --out {out}", figure=figure)


def markdown(results: dict[str, Any], files: ResultFiles, command: str) -> str:
    """The page `files.markdown`: latency per model, K and N; the overhead table; the figure."""
    m = results["machine"]
    sizes = sorted({r["N"] for r in results["latency"]})
    lines = [
        *heading("models", command, files),
        machine.describe(m, PACKAGES),
        "",
    ]
    if machine.busy(m):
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
    if files.png is not None:
        lines += ["", f"![latency vs N and K]({files.png.name})"]
    return "\n".join(lines) + "\n"


def figure(results: dict[str, Any]) -> Figure:
    """Latency against N at K = 3 (or the deepest K run) and against K at the largest N."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.2), dpi=110)
    axes = fig.subplots(1, 2)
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
    fig.suptitle(
        f"radius graph, ~6 neighbours; {m['cpu_count']} cores, {m['torch_threads']} thread(s), torch {m['torch']}"
    )
    fig.tight_layout()
    return fig
