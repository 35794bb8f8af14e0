"""`swarmgnn bench graphs`: swarmgnn's radius-graph builder against two references in this process.

- dense: all pairs of each environment in torch (`torch.cdist` without the matrix-product
  shortcut, so it is exact), then `nonzero`; skipped where its B x N x N matrices would not fit.
- cKDTree: `scipy.spatial.cKDTree(p).query_pairs(r, output_type="ndarray")`, one environment at a
  time, including building the tree and turning the pairs into a torch `edge_index` with both
  directions.

Positions are uniform in a square whose side is chosen from N and r so that a robot has about
6 neighbours within r. Times are medians over at least `repeats` calls (fast ones get more
rounds, up to 200), wall-clock and CPU time of the process, the methods interleaved so that
load from other processes hits them alike. Peak memory is the growth of the process's resident
memory during one call (Linux `VmHWM`, reset through `/proc/self/clear_refs`, after
`malloc_trim`): it counts torch's, numpy's and scipy's C++ allocations alike.
"""

from __future__ import annotations

import ctypes
import gc
import math
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numba
import torch
from scipy.spatial import cKDTree
from torch import Tensor

from swarmgnn.bench import machine, settings
from swarmgnn.bench.results import ResultFiles, heading, write_results
from swarmgnn.graphs.radius import radius_edges, use_dense
from swarmgnn.graphs.radius_compiled import PARALLEL_MIN_NODES
from swarmgnn.graphs.scratch import workspace

if TYPE_CHECKING:
    from matplotlib.figure import Figure

RADIUS = 1.0
NEIGHBOURS = 6.0
FULL = settings.FULL["graphs"]
DENSE_LIMIT_BYTES = 2 * 1024**3  # the dense reference holds ~5 bytes per pair (distance + mask)
SLOW_CALL_S = 0.5  # methods slower than this get at most 3 timed calls
MAX_ROUNDS = 200
PACKAGES = ("scipy",)


def arena_side(n: int, radius: float = RADIUS, neighbours: float = NEIGHBOURS) -> float:
    """Side of the square in which N uniform robots have `neighbours` others within r on average."""
    return math.sqrt(n * math.pi * radius * radius / neighbours)


def positions(b: int, n: int, seed: int = 0) -> Tensor:
    """`[b, n, 2]` uniform positions in the square of `arena_side(n)`."""
    g = torch.Generator().manual_seed(seed)
    return torch.rand(b, n, 2, generator=g) * arena_side(n)


def dense_reference(pos: Tensor, radius: float) -> Tensor:
    """All pairs of each environment with torch.cdist: `[2, E]`, sorted by target then source."""
    b, n, _ = pos.shape
    close = torch.cdist(pos, pos, compute_mode="donot_use_mm_for_euclid_dist") <= radius
    close.diagonal(dim1=1, dim2=2).fill_(False)
    env, i, j = close.nonzero(as_tuple=True)
    return torch.stack([env * n + j, env * n + i])


def kdtree_reference(pos: Tensor, radius: float) -> Tensor:
    """scipy's cKDTree, one environment at a time: `[2, E]`, both directions, unsorted."""
    b, n, _ = pos.shape
    parts = []
    for env in range(b):  # the reference works one environment at a time
        pairs = cKDTree(pos[env].numpy()).query_pairs(radius, output_type="ndarray")
        parts.append(torch.from_numpy(pairs).t() + env * n)
    one_way = torch.cat(parts, dim=1)
    return torch.cat([one_way, one_way.flip(0)], dim=1)


def swarmgnn_builder(pos: Tensor, radius: float, method: str = "auto") -> Tensor:
    return radius_edges(pos, radius, method=method)


def _rss_kib(field: str) -> int | None:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(field + ":"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def peak_memory_mib(fn: Callable[[], Any]) -> float | None:
    """Growth of the resident set during one call of `fn`, in MiB (None where not measurable)."""
    gc.collect()
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")  # resets VmHWM to the current resident set
    except OSError:
        return None
    before = _rss_kib("VmRSS")
    result = fn()
    peak = _rss_kib("VmHWM")
    del result
    if before is None or peak is None:
        return None
    return max(peak - before, 0) / 1024


def _time_interleaved(fns: dict[str, Callable[[], Any]], repeats: int) -> tuple[dict[str, float], dict[str, float]]:
    """Median wall-clock and CPU seconds (this process) per call of each function, calls
    interleaved; one warm-up call each; at least `repeats` timed calls."""
    first: dict[str, float] = {}
    for name, fn in fns.items():
        start = time.perf_counter()
        fn()
        first[name] = time.perf_counter() - start
    wall: dict[str, list[float]] = {name: [] for name in fns}
    cpu: dict[str, list[float]] = {name: [] for name in fns}
    # Fast calls get more rounds (up to about 0.5 s in all) so that their medians are stable.
    rounds = max(repeats, min(MAX_ROUNDS, int(0.5 / max(sum(first.values()), 1e-9))))
    for rep in range(rounds):
        for name, fn in fns.items():
            if first[name] > SLOW_CALL_S and rep >= 3:
                continue
            start, start_cpu = time.perf_counter(), time.process_time()
            fn()
            wall[name].append(time.perf_counter() - start)
            cpu[name].append(time.process_time() - start_cpu)
    return (
        {name: statistics.median(s) for name, s in wall.items()},
        {name: statistics.median(s) for name, s in cpu.items()},
    )


def _case(b: int, n: int, repeats: int) -> dict[str, Any]:
    scratch = workspace()
    scratch.clear()  # so that what it holds afterwards is this case's
    pos = positions(b, n)
    fns: dict[str, Callable[[], Any]] = {
        "swarmgnn": lambda: swarmgnn_builder(pos, RADIUS),
        "kdtree": lambda: kdtree_reference(pos, RADIUS),
    }
    dense_bytes = 5 * b * n * n
    if dense_bytes <= DENSE_LIMIT_BYTES:
        fns["dense"] = lambda: dense_reference(pos, RADIUS)
    ours = swarmgnn_builder(pos, RADIUS)
    edges = {"swarmgnn": int(ours.shape[1]), "kdtree": int(kdtree_reference(pos, RADIUS).shape[1])}
    identical_to_dense = None
    if "dense" in fns:
        dense = dense_reference(pos, RADIUS)
        edges["dense"] = int(dense.shape[1])
        identical_to_dense = bool(torch.equal(ours, dense))
    times, cpu_times = _time_interleaved(fns, repeats)
    memory = {name: peak_memory_mib(fn) for name, fn in fns.items()}
    ms = {name: t * 1e3 for name, t in times.items()}
    cpu_ms = {name: t * 1e3 for name, t in cpu_times.items()}
    return {
        "B": b,
        "N": n,
        "arena_side": arena_side(n),
        "radius": RADIUS,
        "auto_method": "dense" if use_dense(b, n) else "cells",
        "edges": edges,
        "mean_degree": edges["swarmgnn"] / (b * n),
        "edge_counts_agree": len(set(edges.values())) == 1,
        "identical_to_dense": identical_to_dense,
        "dense_skipped": None if "dense" in fns else f"needs about {dense_bytes / 1024**3:.0f} GiB",
        "time_ms": ms,
        "cpu_ms": cpu_ms,
        "peak_mib": memory,
        "kept_scratch_mib": scratch.nbytes() / 1024**2,
        "ratio_vs_kdtree": ms["swarmgnn"] / ms["kdtree"],
        "ratio_vs_dense": ms["swarmgnn"] / ms["dense"] if "dense" in ms else None,
        "cpu_ratio_vs_kdtree": cpu_ms["swarmgnn"] / max(cpu_ms["kdtree"], 1e-9),
        "cpu_ratio_vs_dense": cpu_ms["swarmgnn"] / max(cpu_ms["dense"], 1e-9) if "dense" in cpu_ms else None,
    }


def _crossover(repeats: int, layouts: tuple[tuple[int, int], ...] = FULL["crossover"]) -> list[dict[str, Any]]:
    rows = []
    for b, n in layouts:
        pos = positions(b, n, seed=1)
        times, _ = _time_interleaved(
            {m: (lambda m=m, pos=pos: swarmgnn_builder(pos, RADIUS, m)) for m in ("dense", "cells")}, repeats
        )
        rows.append(
            {
                "B": b,
                "N": n,
                "dense_ms": times["dense"] * 1e3,
                "cells_ms": times["cells"] * 1e3,
                "auto_method": "dense" if use_dense(b, n) else "cells",
            }
        )
    return rows


def run_bench(
    repeats: int = FULL["repeats"],
    threads: int = 1,
    single: tuple[int, ...] = FULL["single"],
    batched: tuple[tuple[int, int], ...] = FULL["batched"],
    crossover: tuple[tuple[int, int], ...] = FULL["crossover"],
) -> dict[str, Any]:
    """The cases (one environment of each N in `single`, then each (B, N) of `batched`) and the
    dense vs cell-list sweep over the (B, N) of `crossover`, on `threads` torch threads."""
    torch.set_num_threads(threads)
    info = machine.machine_info(PACKAGES)
    cases = [_case(1, n, repeats) for n in single] + [_case(b, n, repeats) for b, n in batched]
    crossover_rows = _crossover(repeats, crossover)
    info["numba_threading_layer"] = _numba_layer()
    machine.finish(info)
    return {
        "machine": info,
        "repeats": repeats,
        "neighbours_target": NEIGHBOURS,
        "cases": cases,
        "crossover": crossover_rows,
    }


# cKDTree's time at N = 10,000 on the 2-core reference machine that the goals below are set for.
KDTREE_10K_REFERENCE_MS = 4.0


def _speed_gauge(results: dict[str, Any]) -> list[str]:
    """How fast this machine ran: cKDTree at N = 10,000 against its time on the reference machine."""
    ten_k = [c for c in results["cases"] if c["B"] == 1 and c["N"] == 10_000]
    if not ten_k:
        return []
    measured = ten_k[0]["time_ms"]["kdtree"]
    return [
        "",
        f"Speed of the machine in this run: cKDTree took {measured:.2f} ms at N = 10,000 against about "
        f"{KDTREE_10K_REFERENCE_MS:.0f} ms on the 2-core reference machine of the goals, i.e. "
        f"{measured / KDTREE_10K_REFERENCE_MS:.2f}x slower; the host is shared, and times in ms move with it "
        "(the ratios, timed interleaved, move much less).",
    ]


def _numba_layer() -> str | None:
    try:
        return numba.threading_layer()
    except ValueError:  # no parallel kernel ran
        return None


def _fmt(value: float | None, digits: int = 2) -> str:
    return "—" if value is None else f"{value:,.{digits}f}"


def render_markdown(results: dict[str, Any], files: ResultFiles, command: str) -> str:
    """The page `files.markdown`: one row per case with its goal, CPU times where the machine was
    busy, the figure and the crossover sweep."""
    m = results["machine"]
    busy = machine.busy(m)
    # CPU time sums all threads, so it only stands in for wall-clock time on one thread.
    judge_cpu = busy and m["torch_threads"] == 1
    lines = [
        *heading("graphs", command, files),
        machine.describe(m, PACKAGES),
        f"The compiled cell list uses as many threads as torch, from {PARALLEL_MIN_NODES:,} nodes; cKDTree's "
        "`query_pairs` has one."
        + (
            " **Other processes were running**, so absolute times are inflated; the ratios compare"
            " methods timed interleaved in the same process."
            if busy
            else ""
        ),
        "",
        "Radius graph, r = 1, robots uniform in a square sized for about 6 neighbours each. "
        "swarmgnn is `radius_edges(pos, r)` (method `auto`: dense, or the cell list compiled with numba); "
        "its output is sorted by target then source. dense = `torch.cdist` (exact mode) + `nonzero`; "
        "cKDTree = `query_pairs(r, "
        "output_type='ndarray')` per environment, tree build and conversion to a two-way torch "
        "`edge_index` included (unsorted). Times: median ms per call (at least the given repeats; "
        "more for fast calls, up to 200). Peak: growth of the resident "
        "set during one call (MiB; below ~1 MiB is allocator noise); for swarmgnn also the scratch "
        "memory its cell list keeps between calls (+ kept).",
        "",
        "| B x N | edges | auto | swarmgnn ms | dense ms | cKDTree ms | vs cKDTree | vs dense | "
        f"peak MiB (ours / dense / cKDTree) | goal{' (judged on CPU time, see below)' if judge_cpu else ''} |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in results["cases"]:
        t, p = c["time_ms"], c["peak_mib"]
        # On a busy machine wall-clock time includes waiting for a core; CPU time does not.
        judged = c["cpu_ms"] if judge_cpu else t
        vs_kdtree = judged["swarmgnn"] / max(judged["kdtree"], 1e-9)
        if c["B"] == 1 and c["N"] >= 10_000:
            fast = "met" if judged["swarmgnn"] < 20 else "not met"
            close = "met" if vs_kdtree <= 1.5 else "not met"
            goal = f"< 20 ms: {fast}; <= 1.5x cKDTree: {close}"
        elif c["B"] > 1 and "dense" in judged:
            goal = f"<= 1.1x dense: {'met' if judged['swarmgnn'] / judged['dense'] <= 1.1 else 'not met'}"
        else:
            goal = ""
        dense_ms = _fmt(t.get("dense")) if "dense" in t else f"skipped ({c['dense_skipped']})"
        kept = f" + {c['kept_scratch_mib']:.1f} kept" if c.get("kept_scratch_mib") else ""
        agree = "" if c["edge_counts_agree"] and c["identical_to_dense"] is not False else " (MISMATCH)"
        lines.append(
            f"| {c['B']} x {c['N']:,} | {c['edges']['swarmgnn']:,}{agree} | {c['auto_method']} | "
            f"{_fmt(t['swarmgnn'])} | {dense_ms} | {_fmt(t['kdtree'])} | {c['ratio_vs_kdtree']:.2f}x | "
            f"{_fmt(c['ratio_vs_dense'])}{'x' if c['ratio_vs_dense'] is not None else ''} | "
            f"{_fmt(p.get('swarmgnn'), 1)}{kept} / {_fmt(p.get('dense'), 1)} / {_fmt(p.get('kdtree'), 1)} | {goal} |"
        )
    if busy:
        lines += [
            "",
            "The same calls in CPU time of this process (median ms; less sensitive to other processes "
            "than wall-clock time, though cache and memory-bandwidth contention remain"
            + (
                ""
                if judge_cpu
                else "; on more than one thread it sums the threads, so the goals above are judged on wall-clock time"
            )
            + "):",
            "",
            "| B x N | swarmgnn cpu ms | dense cpu ms | cKDTree cpu ms | vs cKDTree | vs dense |",
            "|---|---|---|---|---|---|",
        ]
        for c in results["cases"]:
            cm = c["cpu_ms"]
            vs_dense = "—" if c["cpu_ratio_vs_dense"] is None else f"{c['cpu_ratio_vs_dense']:.2f}x"
            lines.append(
                f"| {c['B']} x {c['N']:,} | {_fmt(cm['swarmgnn'])} | {_fmt(cm.get('dense'))} | {_fmt(cm['kdtree'])} | "
                f"{c['cpu_ratio_vs_kdtree']:.2f}x | {vs_dense} |"
            )
    agree_all = all(c["edge_counts_agree"] for c in results["cases"])
    lines += [
        "",
        f"Edge counts agree between all methods in every case: {'yes' if agree_all else 'NO'}; where dense "
        "ran, swarmgnn's edge_index is identical to it (same pairs, same order): "
        + ("yes." if all(c["identical_to_dense"] in (True, None) for c in results["cases"]) else "NO."),
        "",
        "Notes: the goals hold on the 2-core reference machine: for N >= 10,000 under 20 ms and "
        "within 1.5x of cKDTree; for the batched small graphs within 1.1x of dense. swarmgnn's output "
        "is sorted by (target, source) (each target's short list is ordered in place, no sort of all "
        "edges); the cKDTree reference's is not sorted. Peak memory of swarmgnn is mostly its output: "
        "the cell list's scratch arrays are kept between calls and reused. The batched cases run "
        "swarmgnn's dense path (`auto`), which is the reference's algorithm with squared distances "
        "and numpy's nonzero on the CPU.",
        *_speed_gauge(results),
        "",
        f"![time vs N]({files.png.name})" if files.png is not None else "",
        "",
        "## Where `auto` switches from dense to the cell list",
        "",
        "swarmgnn's own two builders on the same layouts (median ms per call):",
        "",
        "| B x N | dense ms | cells ms | faster | auto picks |",
        "|---|---|---|---|---|",
    ]
    for r in results["crossover"]:
        faster = "dense" if r["dense_ms"] <= r["cells_ms"] else "cells"
        lines.append(
            f"| {r['B']} x {r['N']} | {r['dense_ms']:.3f} | {r['cells_ms']:.3f} | {faster} | {r['auto_method']} |"
        )
    lines += [
        "",
        "`auto` uses dense while B N^2 <= 12,500 + 30 B N (`swarmgnn.graphs.radius.use_dense`).",
        "",
    ]
    return "\n".join(lines)


def figure(results: dict[str, Any]) -> Figure:
    """Build time against N for one environment, each method, with the 20 ms goal line."""
    from matplotlib.figure import Figure

    single = [c for c in results["cases"] if c["B"] == 1]
    fig = Figure(figsize=(6, 4.2), dpi=120)
    ax = fig.subplots()
    styles = (("swarmgnn", "swarmgnn (auto)", "o"), ("kdtree", "cKDTree", "s"), ("dense", "dense", "^"))
    for name, label, marker in styles:
        pts = [(c["N"], c["time_ms"][name]) for c in single if name in c["time_ms"]]
        ax.plot([p[0] for p in pts], [p[1] for p in pts], marker=marker, label=label)
    if single:
        ax.set_xscale("log")
        ax.set_yscale("log")
    ax.axhline(20.0, color="grey", linestyle="--", linewidth=0.8, label="goal for N >= 10,000: 20 ms")
    ax.set_xlabel("robots N (B = 1, about 6 neighbours each)")
    ax.set_ylabel("radius graph build, ms (median)")
    m = results["machine"]
    ax.set_title(f"{m['cpu_count']} cores, {m['torch_threads']} torch thread(s), torch {m['torch']}", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return fig


def write(results: dict[str, Any], out: Path, command: str | None = None) -> list[Path]:
    """Write the JSON `out`, the Markdown page generated from it and the figure beside each other.

    The page shows `command`, by default `swarmgnn bench graphs --out OUT`.
    """
    return write_results(results, out, render_markdown, command or f"swarmgnn bench graphs --out {out}", figure=figure)
