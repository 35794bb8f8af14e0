"""Edge sets from positions for B environments in one call: full, radius, kNN.

Every builder returns `edge_index [2, E]` (long) over flattened node ids `b * N + i`; row 0 is
the source j, row 1 the target i (messages flow j -> i), and edges are sorted by target, then
source, so the result is deterministic and CSR-ready. Edges never cross environments.

Two exact radius algorithms:

- **dense**: all pairs of each environment, O(B N^2) time and memory; the fastest for small
  teams (the swarm tasks: 256 x 12, 1024 x 5).
- **cells**: a cell list. On the CPU (float32/float64, D <= 3) it is compiled (numba,
  `cell_kernel`): cells a hair wider than r, each pair tested once in cell order, pairs grouped
  by node with a counting sort and each node's short list ordered in place; no sort of all
  edges. Elsewhere it is vectorized torch: nodes are sorted once by (environment, cell, id),
  with cells a hair larger than r / 2, so a target's neighbours lie within 2 cells of its own
  in every dimension.
  Cell keys are laid out so that the five cells of a row of that block (the last coordinate
  -2..+2) are contiguous in sorted order, so a target's candidates are a few ranges of sorted
  positions: 3 ranges in 2D, 13 in 3D for the forward half of its 5^D block (each unordered
  pair is tested once, then mirrored). Range bounds come from a table of cell starts (or a
  binary search when the occupied cells are sparse, e.g. a few far-apart robots); candidates
  are expanded with repeat/arange and tested on their squared distance. Time and memory grow
  with N + E; no Python loop over nodes, edges or environments (only over the 5^(D-1) rows).
  Large arenas cannot overflow the int64 keys: empty stretches of cell coordinates are
  squeezed first.
  Finally the edges are sorted by (target, source) as unique int64 keys `dst << bits | src`.

An edge j -> i exists iff `sum((p_j - p_i)^2) <= r^2` in the dtype of `pos`, each product and
sum rounded on its own (no fused multiply-add); every path uses that same formula, so they all
return the same edges bit for bit.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from functools import lru_cache
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import torch
from torch import Tensor

from swarmgnn.core.errors import ConfigError
from swarmgnn.core.graph import GraphBatch

if TYPE_CHECKING:
    from swarmgnn.graphs.cell_kernel import Kernels, Workspace

RADIUS_METHODS = ("auto", "dense", "cells")
TOPOLOGIES = ("full", "radius", "knn")
# Cells are a hair wider than r / 2, so rounding in the cell coordinates never hides a pair.
_CELL_SLACK = 1e-6
# Cells are r / 2 wide: a target's candidates then cover 3.1 r^2 (2D, forward half) instead of
# 4.5 r^2 with cells of r, 30% fewer distance tests for one more range per target.
_CELLS_PER_RADIUS = 2
_KEY_LIMIT = 2**62
# On the CPU the radius cell list runs compiled (numba, `cell_kernel`); with this False (the
# tests check both) it is the vectorized code below, as on other devices.
COMPILED_ON_CPU = True
# The compiled cell list uses torch's thread count (`torch.set_num_threads`) from this many
# nodes; below it one thread is faster. Measured (1 vs 2 threads, one process): calls back to
# back, 2,000 nodes 0.32 vs 0.40 ms, 5,000 0.73 vs 0.63; with other work (cKDTree) between
# calls two threads pay off from about 10,000 (1.55 vs 1.49 ms; 50,000: 9.1 vs 7.9).
PARALLEL_MIN_NODES = 4096
# On the CPU a few integer primitives (sort, repeat, nonzero, division) go through numpy, whose
# kernels are 7-10x faster than torch's there (measured: torch 2.13, numpy 2.4); elsewhere, and
# with this False (the tests check both), everything is torch.
NUMPY_ON_CPU = True


# ---------------------------------------------------------------------------------------------
# full


def full_edges(batch: int, n: int, *, loop: bool = False, device: torch.device | str = "cpu") -> Tensor:
    """Every ordered pair of nodes within each environment: `[2, B * n * (n - 1)]` (or
    `[2, B * n * n]` with `loop`), sorted by target then source. Cached per size: do not modify."""
    return _full_edges(int(batch), int(n), bool(loop), str(torch.device(device)))


@lru_cache(maxsize=64)
def _full_edges(batch: int, n: int, loop: bool, device: str) -> Tensor:
    local = torch.arange(n, device=device)
    dst = local.repeat_interleave(n)
    src = local.repeat(n)
    if not loop:
        keep = src != dst
        src, dst = src[keep], dst[keep]
    offset = (torch.arange(batch, device=device) * n).repeat_interleave(src.numel())
    return torch.stack([src.repeat(batch) + offset, dst.repeat(batch) + offset])


# ---------------------------------------------------------------------------------------------
# radius


def radius_edges(
    pos: Tensor,
    radius: float,
    *,
    loop: bool = False,
    max_neighbours: int | None = None,
    method: str = "auto",
) -> Tensor:
    """Edges j -> i for every pair of one environment with `|p_j - p_i| <= radius`.

    Args:
        pos: `[B, N, D]` positions, D = 2 or 3 (any D >= 1 works).
        radius: communication range r > 0 (inclusive).
        loop: also add i -> i for every node.
        max_neighbours: keep each target's nearest `max_neighbours` sources (ties broken by the
            lower source id; a self-loop counts as the nearest). When the cap drops edges this
            warns (`UserWarning`, once per call site under Python's default filter); use
            `radius_edges_with_stats` to get the dropped count instead.
        method: "dense" (O(B N^2)), "cells" (cell list, O(N + E)) or "auto" (`use_dense`
            decides from B and N).
    Returns:
        `edge_index [2, E]`, sorted by target then source.
    """
    edge_index, dropped = radius_edges_with_stats(pos, radius, loop=loop, max_neighbours=max_neighbours, method=method)
    if dropped:
        warn_dropped(dropped, max_neighbours)
    return edge_index


def radius_edges_with_stats(
    pos: Tensor,
    radius: float,
    *,
    loop: bool = False,
    max_neighbours: int | None = None,
    method: str = "auto",
) -> tuple[Tensor, int]:
    """`radius_edges` without the warning: returns `(edge_index [2, E], n_dropped)`, where
    `n_dropped` is how many edges within the radius the `max_neighbours` cap removed."""
    _check_pos(pos)
    pos = pos.detach()
    _check_radius(radius, "radius")
    if method not in RADIUS_METHODS:
        raise ConfigError("method", f"unknown method {method!r}; allowed: {', '.join(RADIUS_METHODS)}")
    if max_neighbours is not None and max_neighbours < 1:
        raise ConfigError("max_neighbours", f"must be >= 1 or None, got {max_neighbours}")
    b, n, _ = pos.shape
    if method == "auto":
        method = "dense" if use_dense(b, n) else "cells"
    want_d2 = max_neighbours is not None
    if method == "dense":
        edge_index, d2 = _dense_pairs(pos, radius, loop=loop, want_d2=want_d2)
    else:
        edge_index, d2 = _cell_pairs(pos, radius, loop=loop, want_d2=want_d2)
    dropped = 0
    if max_neighbours is not None:
        keep = _nearest_per_target(edge_index[1], edge_index[0], d2, max_neighbours, b * n)
        dropped = int(keep.numel() - keep.sum())
        if dropped:
            edge_index = edge_index[:, keep]
    return edge_index, dropped


def warn_dropped(dropped: int, max_neighbours: int | None, stacklevel: int = 2) -> None:
    """The warning `radius_edges` gives when the `max_neighbours` cap removed edges."""
    warnings.warn(
        f"max_neighbours={max_neighbours} dropped {dropped} edges within the radius "
        "(use radius_edges_with_stats to get the count without this warning)",
        UserWarning,
        stacklevel=stacklevel + 1,
    )


def use_dense(batch: int, n: int) -> bool:
    """The `auto` choice: dense while B N^2 <= 12,500 + 30 B N. Measured on 1 CPU thread, dense
    costs about 6 ns per pair and the compiled cell list about 0.075 ms plus 0.18 us per node,
    so dense wins for one environment up to N of about 130 and for batches of teams up to
    about N = 35 (64 environments) or 25 (256); see docs/results/bench_graphs.md."""
    return batch * n * n <= 12_500 + 30 * batch * n


def _dense_pairs(pos: Tensor, radius: float, *, loop: bool, want_d2: bool) -> tuple[Tensor, Tensor | None]:
    """All pairs of each environment: `(edge_index [2, E], d2 [E] or None)`, sorted by (dst, src)."""
    b, n, d = pos.shape
    d2 = _pairwise_sq_dist(pos)  # [B, N(target), N(source)]
    close = d2 <= radius * radius
    if not loop:
        close.diagonal(dim1=1, dim2=2).fill_(False)
    flat = _flatnonzero(close.view(-1))  # (b N + i) N + j, ascending: sorted by (target, source)
    if b * n * n <= _PAIR_TABLE_MAX:
        edge_index = _pair_table(b, n, str(pos.device)).index_select(1, flat)
    else:
        dst, src_local = _divmod(flat, n)
        edge_index = torch.stack([dst - _divmod(dst, n)[1] + src_local, dst])
    return edge_index, (d2.view(-1).index_select(0, flat) if want_d2 else None)


_PAIR_TABLE_MAX = 1 << 18  # entries; a cached table is at most 4 MiB


@lru_cache(maxsize=8)
def _pair_table(b: int, n: int, device: str) -> Tensor:
    """`[2, B N N]`: (source, target) global ids of every entry (b, i, j) of a dense [B, N, N]
    distance matrix, so dense edges are one gather instead of integer divisions."""
    flat = torch.arange(b * n * n, device=device)
    dst = torch.div(flat, n, rounding_mode="floor")
    return torch.stack([dst - dst % n + flat % n, dst])


def _pairwise_sq_dist(pos: Tensor) -> Tensor:
    """`[B, N, N]` squared distances, entry [b, i, j] = |p_j - p_i|^2, one dimension at a time
    (no [B, N, N, D] temporary, and the same rounding as the cell list)."""
    d2 = None
    for k in range(pos.shape[-1]):
        c = pos[..., k]
        d2 = add_square(d2, c.unsqueeze(1) - c.unsqueeze(2))  # [b, i, j] += (c_j - c_i)^2
    return d2


def add_square(d2: Tensor | None, diff: Tensor) -> Tensor:
    """`d2 + diff^2` (`diff^2` when d2 is None), in place in both; the product is rounded before
    the sum, as in the compiled cell list (torch's `addcmul_` fuses them on the CPU)."""
    square = diff.mul_(diff)
    return square if d2 is None else d2.add_(square)


def _cell_pairs(pos: Tensor, radius: float, *, loop: bool, want_d2: bool) -> tuple[Tensor, Tensor | None]:
    """Cell-list radius pairs: `(edge_index [2, E], d2 [E] or None)`, sorted by (dst, src)."""
    b, n, d = pos.shape
    v = b * n
    device = pos.device
    flat = pos.reshape(v, d)
    if v == 0:
        return torch.empty(2, 0, dtype=torch.long, device=device), (flat.new_empty(0) if want_d2 else None)
    if not bool(torch.isfinite(pos).all()):
        raise ConfigError("pos", "positions must be finite for the cell list")
    if _compiled_for(pos):
        edge_index = _compiled_cell_edges(pos, radius, loop)
        return edge_index, (_sq_dist(flat, edge_index[0], edge_index[1]) if want_d2 else None)
    cells = _sort_into_cells(pos, radius)
    # Each unordered pair is visited once, from the target that comes first in sorted order;
    # the edges are mirrored afterwards.
    lo, hi = _candidate_ranges(cells, cells.sorted_key, forward=True)
    src_p, dst_p = _close_in_ranges(flat.index_select(0, cells.order), None, lo, hi, radius)
    a = cells.order.index_select(0, src_p)
    bb = cells.order.index_select(0, dst_p)
    src, dst = [a, bb], [bb, a]
    if loop:
        ids = torch.arange(v, device=device)
        src.append(ids)
        dst.append(ids)
    edge_index = _sorted_edges(src, dst, v)
    return edge_index, (_sq_dist(flat, edge_index[0], edge_index[1]) if want_d2 else None)


def _compiled_for(pos: Tensor) -> bool:
    from swarmgnn.graphs.cell_kernel import MAX_DIMS

    return (
        COMPILED_ON_CPU
        and pos.device.type == "cpu"
        and pos.dtype in (torch.float32, torch.float64)
        and pos.shape[-1] <= MAX_DIMS
    )


def _compiled_cell_edges(pos: Tensor, radius: float, loop: bool) -> Tensor:
    """The compiled cell list (`cell_kernel`) on `[B, N, D]` CPU positions: `edge_index [2, E]`,
    sorted by (dst, src). Cells are a hair wider than r; keys as in `_sort_into_cells` (the
    last coordinate varies fastest, so the 3 cells of a row are contiguous)."""
    import numba

    from swarmgnn.graphs import cell_kernel

    b, n, d = pos.shape
    v = b * n
    flat = pos.reshape(v, d).contiguous().numpy()
    ws = cell_kernel.workspace()
    torch_threads = torch.get_num_threads()
    threads = min(torch_threads, numba.config.NUMBA_NUM_THREADS) if v >= PARALLEL_MIN_NODES else 1
    if threads == 1:  # the plain build: no OpenMP at all
        return _compiled_cell_steps(flat, n, radius, loop, ws, cell_kernel.kernels(d, parallel=False), chunks=1)
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        steps = cell_kernel.kernels(d, parallel=True)
        edge_index = _compiled_cell_steps(flat, n, radius, loop, ws, steps, chunks=4 * threads)
    finally:
        numba.set_num_threads(before)
        if torch.get_num_threads() != torch_threads:
            # numba's OpenMP pool and torch's are one GNU OpenMP runtime (same libgomp.so.1), and
            # starting numba's pool (first call) can set that runtime's thread count to
            # NUMBA_NUM_THREADS (all cores by default).
            torch.set_num_threads(torch_threads)
    return edge_index


def _compiled_cell_steps(
    flat: np.ndarray, n: int, radius: float, loop: bool, ws: Workspace, steps: Kernels, chunks: int
) -> Tensor:
    """`_compiled_cell_edges` on `[V, D]` positions of environments of n nodes, with the
    compiled `steps` in `chunks` blocks (parallel ones on numba's current thread count)."""
    from swarmgnn.graphs import cell_kernel

    v, d = flat.shape
    b = v // n
    per_width = 1.0 / (radius * (1.0 + _CELL_SLACK))
    low, top = cell_kernel.cell_bounds(flat, n, per_width)
    sizes = (top + 2).tolist()  # coordinates start at 1 and have one spare cell on either side
    squeezed = None
    if b * math.prod(sizes) >= _KEY_LIMIT:  # squeeze empty stretches of cell coordinates first
        coords = ws.take("coords", (v, d), np.int64)
        steps.cell_coords(flat, n, low, per_width, coords)
        squeezed, sizes = _compress_coords(torch.from_numpy(coords), spare=1)
        if b * math.prod(sizes) >= _KEY_LIMIT:
            raise ConfigError("radius", "too small for the spread of the positions (cell keys exceed int64)")
    env_size = math.prod(sizes)
    strides = np.array([math.prod(sizes[k + 1 :]) for k in range(d)], dtype=np.int64)
    key = ws.take("key", (v,), np.int64)
    if squeezed is None:
        steps.cell_keys(flat, n, low, per_width, strides, env_size, key)
    else:
        steps.coord_keys(squeezed.numpy(), n, strides, env_size, key)
    n_keys = b * env_size
    order, skey = ws.take("order", (v,), np.int32), ws.take("skey", (v,), np.int64)
    spos = ws.take("spos", (v, d), flat.dtype)
    # The table of cell starts, unless occupancy is sparse (cells are then binary-searched).
    first = ws.take("first", (n_keys + 1 if n_keys <= 8 * v + 4096 else 0,), np.int32)
    steps.sort_into_cells(flat, key, order, spos, skey, first)
    chunk_at, reach = steps.candidate_counts(skey, first, strides, chunks)
    pair_lo, pair_hi = (ws.take(name, (int(chunk_at[-1]),), np.int32) for name in ("pair_lo", "pair_hi"))
    radius_sq = flat.dtype.type(radius * radius)
    chunk_end = steps.close_pairs(spos, skey, first, strides, radius_sq, chunk_at, pair_lo, pair_hi)
    n_pairs = int((chunk_end - chunk_at[:-1]).sum())
    lists = ws.take("lists", (2 * n_pairs,), np.int32)
    start, degree = ws.take("start", (v,), np.int64), ws.take("degree", (v,), np.int64)
    fill = ws.take("fill", (v + 1,), np.int64)
    steps.neighbour_lists(order, pair_lo, pair_hi, chunk_at, chunk_end, reach, fill, lists, start, degree)
    offset = ws.take("offset", (v + 1,), np.int64)
    offset[0] = 0
    np.cumsum(degree + 1 if loop else degree, out=offset[1:])
    edge_index = cell_kernel.output_array((2, int(offset[-1])), np.int64)
    steps.sorted_edges(lists, start, degree, offset, loop, edge_index)
    return torch.from_numpy(edge_index)


class _Cells(NamedTuple):
    """Nodes sorted by (environment, cell, id): `order [V]` (sorted position -> node id),
    `sorted_key [V]` (int64 cell key of each sorted position), the key stride of each dimension,
    and `first_at(q)`: for int64 cell keys q, the first sorted position whose key is >= q."""

    order: Tensor
    sorted_key: Tensor
    strides: tuple[int, ...]
    first_at: Callable[[Tensor], Tensor]


def _candidate_ranges(cells: _Cells, key: Tensor, *, forward: bool) -> tuple[Tensor, Tensor]:
    """Ranges of sorted positions `[lo, hi)` `[M, R]` that hold every node within one radius of
    the M targets whose cell keys are `key [M]`.

    A target's neighbours lie in the block of cells within `_CELLS_PER_RADIUS` (s) of its own,
    in every dimension. The keys are laid out so that the 2s + 1 cells of a row of that block
    (all coordinates but the last fixed) are contiguous in sorted order: one range per row.
    With `forward` (the targets are all V sorted positions, in order) only the rows with a
    larger key than the target's own are taken, and its own row from just after the target:
    every unordered pair is then in exactly one target's ranges.
    """
    s = _CELLS_PER_RADIUS
    lo, hi = [], []
    for off in _row_offsets(cells.strides):
        if forward and off < 0:
            continue
        if forward and off == 0:
            lo.append(torch.arange(1, key.numel() + 1, device=key.device))
        else:
            lo.append(cells.first_at(key + (off - s)))
        hi.append(cells.first_at(key + (off + s + 1)))
    return torch.stack(lo, 1), torch.stack(hi, 1)


def _close_in_ranges(
    sorted_pos: Tensor, targets: Tensor | None, lo: Tensor, hi: Tensor, radius: float
) -> tuple[Tensor, Tensor]:
    """Pairs within `radius` among candidate ranges of sorted positions.

    Args:
        sorted_pos: `[V, D]` positions in cell order. targets: `[M]` sorted positions of the
            targets, or None for all V in order. lo, hi: `[M, R]` candidate ranges [lo, hi).
    Returns:
        `(src_p, dst_p)`: sorted positions of the sources and targets of the close pairs.
    """
    device = sorted_pos.device
    counts = (hi - lo).clamp_(min=0)
    per_target = counts.sum(1)
    counts = counts.view(-1)
    total = int(per_target.sum())
    src_p = _ranges(lo.view(-1), counts, total)
    ids = torch.arange(lo.shape[0], device=device) if targets is None else targets
    dst_p = _repeat(ids, per_target, total)
    close = _flatnonzero(_sq_dist(sorted_pos, src_p, dst_p) <= radius * radius)
    return src_p.index_select(0, close), dst_p.index_select(0, close)


def _gather_rows(x: Tensor, index: Tensor) -> Tensor:
    """`x[index]` for `[V, D]` rows. A float32 row of two coordinates is gathered as one int64
    (a single pass over the index instead of one per coordinate)."""
    if x.dtype == torch.float32 and x.shape[1] == 2:
        packed = x.contiguous().view(torch.int64).view(-1)
        return packed.index_select(0, index).view(torch.float32).view(-1, 2)
    return x.index_select(0, index)


def _sq_dist(flat: Tensor, src: Tensor, dst: Tensor) -> Tensor:
    """`[E]` squared distances |p_src - p_dst|^2 of rows of `flat [V, D]`: the formula of every
    radius test (and of the dense path's `_pairwise_sq_dist`), so all agree bit for bit."""
    src_rows, dst_rows = _gather_rows(flat, src), _gather_rows(flat, dst)
    d2 = None
    for k in range(flat.shape[1]):
        d2 = add_square(d2, src_rows[:, k] - dst_rows[:, k])
    return d2


def _id_bits(v: int) -> int:
    """Bits for a node id below V; (target, source) pairs are packed as `dst << bits | src`."""
    bits = max(1, (v - 1).bit_length())
    if 2 * bits > 62:
        raise ConfigError("pos", f"at most 2**31 nodes per call, got {v}")
    return bits


def _sorted_edges(src: list[Tensor], dst: list[Tensor], v: int) -> Tensor:
    """Concatenates edge parts into `edge_index [2, E]` ordered by (target, source): each edge
    becomes one unique int64 key `dst << bits | src`, sorted and unpacked."""
    bits = _id_bits(v)
    mask = (1 << bits) - 1
    if _numpy_for(src[0]):
        # numpy's SIMD sort is about 10x faster than torch's on the CPU (measured with torch
        # 2.13, numpy 2.4); the keys are unique, so any sort gives the same result.
        key = np.empty(sum(s.numel() for s in src), dtype=np.int64)
        at = 0
        for s, d in zip(src, dst, strict=True):
            part = key[at : at + s.numel()]
            np.left_shift(d.numpy(), bits, out=part)
            np.bitwise_or(part, s.numpy(), out=part)
            at += s.numel()
        key.sort()
        out = np.empty((2, key.size), dtype=np.int64)
        np.bitwise_and(key, mask, out=out[0])
        np.right_shift(key, bits, out=out[1])
        return torch.from_numpy(out)
    key = torch.sort(torch.cat([(d << bits) | s for s, d in zip(src, dst, strict=True)])).values
    return torch.stack([key & mask, key >> bits])


def _numpy_for(t: Tensor) -> bool:
    return NUMPY_ON_CPU and t.device.type == "cpu"


def _ranges(starts: Tensor, counts: Tensor, total: int) -> Tensor:
    """The concatenated integer ranges [starts[i], starts[i] + counts[i]): `[sum(counts)]`."""
    first = counts.cumsum(0) - counts
    if _numpy_for(starts):
        out = np.repeat((starts - first).numpy(), counts.numpy())
        out += np.arange(total, dtype=out.dtype)
        return torch.from_numpy(out)
    out = torch.repeat_interleave(starts - first, counts, output_size=total)
    return out + torch.arange(total, device=starts.device)


def _repeat(values: Tensor, counts: Tensor, total: int) -> Tensor:
    """`torch.repeat_interleave(values, counts)`; numpy's on the CPU (about 7x faster, measured)."""
    if _numpy_for(values):
        return torch.from_numpy(np.repeat(values.numpy(), counts.numpy()))
    return torch.repeat_interleave(values, counts, output_size=total)


def _divmod(x: Tensor, m: int) -> tuple[Tensor, Tensor]:
    """`(x // m, x % m)` for non-negative integers; numpy's on the CPU (about 10x faster, measured)."""
    if _numpy_for(x):
        q = x.numpy() // m
        return torch.from_numpy(q), torch.from_numpy(x.numpy() - q * m)
    q = torch.div(x, m, rounding_mode="floor")
    return q, x - q * m


def _flatnonzero(mask: Tensor) -> Tensor:
    """Indices of the True entries of a 1-D mask; numpy's on the CPU (about 7x faster, measured)."""
    if _numpy_for(mask):
        return torch.from_numpy(np.flatnonzero(mask.numpy()).astype(np.int64, copy=False))
    return mask.nonzero().squeeze(1)


def _sort_into_cells(pos: Tensor, radius: float) -> _Cells:
    """Sorts the `[B, N, D]` nodes by (environment, cell), then node id; cells are a hair wider
    than `radius / _CELLS_PER_RADIUS`."""
    b, n, d = pos.shape
    v = b * n
    s = _CELLS_PER_RADIUS
    device = pos.device
    low = pos.amin(dim=1, keepdim=True).to(torch.float64)
    # Coordinates start at s in every environment and dimension, and each dimension has room
    # for s more cells on either side, so "cell + offset" never wraps into another row or env.
    width = radius / s * (1.0 + _CELL_SLACK)
    coords = torch.floor((pos.to(torch.float64) - low) / width)
    coords = coords.long().add_(s).view(v, d)
    sizes = (coords.amax(dim=0) + s + 1).tolist() if v else [2 * s + 1] * d
    if b * math.prod(sizes) >= _KEY_LIMIT:
        coords, sizes = _compress_coords(coords, spare=s)
        if b * math.prod(sizes) >= _KEY_LIMIT:
            raise ConfigError("radius", "too small for the spread of the positions (cell keys exceed int64)")
    env_size = math.prod(sizes)
    strides = [math.prod(sizes[k + 1 :]) for k in range(d)]
    key = coords[:, d - 1].clone()
    for k in range(d - 1):
        key.add_(coords[:, k], alpha=strides[k])
    key = key.view(b, n).add_((torch.arange(b, device=device) * env_size).unsqueeze(1)).view(v)
    n_keys = b * env_size
    bits = _id_bits(v)
    if _numpy_for(pos) and n_keys < 1 << (63 - bits):
        # One unique int64 per node, key << bits | id: a plain (SIMD) sort is then stable.
        packed = np.sort((key.numpy() << bits) | np.arange(v, dtype=np.int64))
        order = torch.from_numpy(packed & ((1 << bits) - 1))
        sorted_key = torch.from_numpy(packed >> bits)
    else:
        sorted_key, order = torch.sort(key, stable=True)
    if n_keys <= 8 * v + 4096:
        # Dense table over all cell keys: first[q] = number of nodes with key < q.
        first = torch.zeros(n_keys + 1, dtype=torch.long, device=device)
        torch.cumsum(torch.bincount(sorted_key, minlength=n_keys), 0, out=first[1:])

        def first_at(q: Tensor) -> Tensor:
            return first.index_select(0, q)
    else:  # sparse occupancy (a few far-apart robots): binary search instead of a table

        def first_at(q: Tensor) -> Tensor:
            return torch.searchsorted(sorted_key, q)

    return _Cells(order, sorted_key, tuple(strides), first_at)


def _compress_coords(coords: Tensor, spare: int) -> tuple[Tensor, list[int]]:
    """Per dimension, shrinks every gap of more than s = `spare` empty cells between occupied
    cell coordinates to exactly s empty cells: which cells lie within s of each other (and so
    the candidate set) is unchanged, and every coordinate is then below (s + 1)(V + 1).
    Coordinates start at s and `sizes` leave s spare cells after the largest."""
    s = spare
    out = torch.empty_like(coords)
    sizes = []
    for k in range(coords.shape[1]):
        values, inverse = torch.unique(coords[:, k], return_inverse=True)
        steps = torch.diff(values, prepend=values[:1] - s).clamp_(max=s + 1)
        compressed = torch.cumsum(steps, 0)  # starts at s
        out[:, k] = compressed[inverse]
        sizes.append(int(compressed[-1]) + s + 1)
    return out, sizes


@lru_cache(maxsize=8)
def _row_offsets(strides: tuple[int, ...]) -> tuple[int, ...]:
    """Key offsets of the (2s + 1)^(D-1) rows of cells within s of a cell (0 is its own row)."""
    steps = range(-_CELLS_PER_RADIUS, _CELLS_PER_RADIUS + 1)
    prefixes = _offsets(len(strides) - 1, steps)
    return tuple(sum(o * st for o, st in zip(prefix, strides[:-1], strict=True)) for prefix in prefixes)


def _offsets(d: int, steps: range) -> list[tuple[int, ...]]:
    if d == 0:
        return [()]
    return [(o, *rest) for o in steps for rest in _offsets(d - 1, steps)]


def _nearest_per_target(dst: Tensor, src: Tensor, d2: Tensor, k: int, v: int) -> Tensor:
    """`[E]` bool: for edges sorted by (dst, src), True for each target's k nearest sources
    (ties by the lower source id)."""
    n_edges = dst.numel()
    deg = torch.bincount(dst, minlength=v)
    if n_edges == 0 or int(deg.max()) <= k:
        return torch.ones(n_edges, dtype=torch.bool, device=dst.device)
    # A stable sort by (dst, d2) keeps the (dst, src) input order among ties: (dst, d2, src).
    if d2.dtype == torch.float32 and v < 2**31:
        # Non-negative float32s order like their bit patterns: pack (dst, d2) into one int64.
        key = (dst << 32) | (d2.view(torch.int32).to(torch.int64) & 0xFFFFFFFF)
        if _numpy_for(key):
            order = torch.from_numpy(np.argsort(key.numpy(), kind="stable"))
        else:
            order = torch.sort(key, stable=True).indices
    else:
        by_d2 = torch.sort(d2, stable=True).indices
        order = by_d2.index_select(0, torch.sort(dst.index_select(0, by_d2), stable=True).indices)
    first = deg.cumsum(0) - deg
    # The rank within its target of position p is the same in both orders (both are grouped by
    # target), so it ranks the edge order[p] by (d2, src).
    rank = torch.arange(n_edges, device=dst.device) - first.index_select(0, dst)
    keep = torch.zeros(n_edges, dtype=torch.bool, device=dst.device)
    keep[order] = rank < k
    return keep


# ---------------------------------------------------------------------------------------------
# kNN


def knn_edges(pos: Tensor, k: int, *, loop: bool = False, method: str = "auto") -> Tensor:
    """Edges j -> i from each target's k nearest sources in its environment (ties broken by
    the lower source id); with `loop` the target itself is one of the k (at distance 0).

    k is clipped to N - 1 (N with `loop`) when the environment is smaller, so every target then
    receives every other node of its environment.

    Args:
        pos: `[B, N, D]`. k: >= 1.
        method: "dense" (all pairs, O(B N^2), taken in blocks of targets to bound memory),
            "cells" (cell lists with a growing radius: a radius that should hold about 2k
            neighbours is tried first, and only the targets that found fewer than k retry with
            twice the radius; O(N k) for evenly spread robots, more where many robots share one
            cell) or "auto" (`use_dense`).
    Returns:
        `edge_index [2, B * N * k']`, k' the clipped k, sorted by target then source.
    """
    _check_pos(pos)
    pos = pos.detach()
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise ConfigError("k", f"must be an integer >= 1, got {k!r}")
    if method not in RADIUS_METHODS:
        raise ConfigError("method", f"unknown method {method!r}; allowed: {', '.join(RADIUS_METHODS)}")
    b, n, _ = pos.shape
    kk = min(k, n if loop else n - 1)
    if kk <= 0 or b * n == 0:
        return torch.empty(2, 0, dtype=torch.long, device=pos.device)
    if method == "dense" or (method == "auto" and use_dense(b, n)):
        return _knn_dense(pos, kk, loop)
    if not bool(torch.isfinite(pos).all()):
        raise ConfigError("pos", "positions must be finite for the cell list")
    return _knn_cells(pos, kk, loop)


def _knn_dense(pos: Tensor, kk: int, loop: bool, block: int = 2048) -> Tensor:
    b, n, d = pos.shape
    device = pos.device
    parts = []
    for start in range(0, n, block):  # blocks of targets, to bound memory; not a loop over robots
        tgt = pos[:, start : start + block]  # [B, C, D]
        d2 = None
        for c in range(d):
            d2 = add_square(d2, pos[:, None, :, c] - tgt[:, :, None, c])  # [B, C, N]
        if not loop:
            idx = torch.arange(tgt.shape[1], device=device)
            d2[:, idx, idx + start] = torch.inf
        # A stable sort of each row keeps the lower source id first among equal distances.
        nearest = torch.sort(d2, dim=-1, stable=True).indices[..., :kk]
        parts.append(torch.sort(nearest, dim=-1).values)  # [B, C, kk], sources ascending
    src = torch.cat(parts, dim=1) + (torch.arange(b, device=device) * n).view(b, 1, 1)
    dst = torch.arange(b * n, device=device).repeat_interleave(kk)
    return torch.stack([src.view(-1), dst])


def _knn_cells(pos: Tensor, kk: int, loop: bool) -> Tensor:
    b, n, d = pos.shape
    v = b * n
    device = pos.device
    flat = pos.reshape(v, d)
    # First radius: what holds about 2k neighbours if the middle 80% of the robots (per dimension,
    # so far outliers do not inflate it) were spread evenly. Too small only costs extra passes.
    q = torch.quantile(pos.to(torch.float64), torch.tensor([0.1, 0.9], dtype=torch.float64, device=device), dim=1)
    extent = (q[1] - q[0]) / 0.8  # [B, D]
    volume = float(extent.clamp(min=1e-12).prod(dim=1).max())
    unit_ball = math.pi ** (d / 2) / math.gamma(d / 2 + 1)
    radius = (2.0 * kk * volume / (n * unit_ball)) ** (1.0 / d)
    if not radius > 0 or not math.isfinite(radius):
        radius = 1.0
    pending = None  # node ids still short of kk neighbours; None = all
    found_src, found_dst = [], []
    while pending is None or pending.numel():  # a few passes: the radius doubles each time
        cells = _sort_into_cells(pos, radius)
        order = cells.order
        rank = torch.empty_like(order)
        rank[order] = torch.arange(v, device=device)
        targets = rank if pending is None else rank.index_select(0, pending)  # sorted positions
        lo, hi = _candidate_ranges(cells, cells.sorted_key.index_select(0, targets), forward=False)
        src_p, dst_p = _close_in_ranges(flat.index_select(0, order), targets, lo, hi, radius)
        src, dst = order.index_select(0, src_p), order.index_select(0, dst_p)
        if not loop:
            other = _flatnonzero(src != dst)
            src, dst = src.index_select(0, other), dst.index_select(0, other)
        src, dst = _sorted_edges([src], [dst], v).unbind(0)
        deg = torch.bincount(dst, minlength=v)
        done = deg.index_select(0, dst) >= kk
        src, dst = src[done], dst[done]
        keep = _nearest_per_target(dst, src, _sq_dist(flat, src, dst), kk, v)
        found_src.append(src[keep])
        found_dst.append(dst[keep])
        short = deg < kk
        pending = _flatnonzero(short) if pending is None else pending[short.index_select(0, pending)]
        radius *= 2.0
    return _sorted_edges(found_src, found_dst, v)


# ---------------------------------------------------------------------------------------------
# features and graphs


def edge_features(pos: Tensor, edge_index: Tensor, vel: Tensor | None = None) -> Tensor:
    """Per-edge features: source minus target position, distance, and (when `vel` is given)
    source minus target velocity.

    Args:
        pos: `[V, D]` flattened positions; vel: `[V, D]` or None; edge_index: `[2, E]`.
    Returns:
        `[E, D + 1]`, or `[E, 2 D + 1]` with `vel`.
    """
    src, dst = edge_index[0], edge_index[1]
    d = pos.shape[-1]
    rel = pos.index_select(0, src) - pos.index_select(0, dst)
    out = rel.new_empty(rel.shape[0], 2 * d + 1 if vel is not None else d + 1)
    out[:, :d] = rel
    if d == 2:  # hypot is several times faster than vector_norm on the CPU here
        torch.hypot(rel[:, 0], rel[:, 1], out=out[:, 2])
    else:
        out[:, d] = torch.linalg.vector_norm(rel, dim=-1)
    if vel is not None:
        torch.sub(vel.index_select(0, src), vel.index_select(0, dst), out=out[:, d + 1 :])
    return out


def build_graph(
    x: Tensor,
    pos: Tensor,
    topology: str,
    *,
    radius: float | None = None,
    k: int | None = None,
    loop: bool = False,
    vel: Tensor | None = None,
    max_neighbours: int | None = None,
) -> GraphBatch:
    """A robot-only `GraphBatch` for B environments.

    Args:
        x: `[B, N, F]` node features; pos: `[B, N, D]`; vel: `[B, N, D]` or None.
        topology: "full", "radius" (needs `radius`, optional `max_neighbours`) or "knn" (needs `k`).
    Returns:
        GraphBatch with x `[B N, F]`, edge_index `[2, E]` (sorted by target then source),
        edge_attr `[E, D + 1 (+ D)]` (see `edge_features`), pos `[B N, D]`, batch `[B N]`,
        node_type zeros `[B N]`, agent_index `[B, N]`.
    """
    _check_pos(pos)
    if x.dim() != 3 or x.shape[:2] != pos.shape[:2]:
        raise ConfigError("x", f"expected [B, N, F] matching pos {tuple(pos.shape)}, got {tuple(x.shape)}")
    if vel is not None and vel.shape != pos.shape:
        raise ConfigError("vel", f"expected the shape of pos {tuple(pos.shape)}, got {tuple(vel.shape)}")
    b, n, d = pos.shape
    device = pos.device
    if topology == "full":
        edge_index = full_edges(b, n, loop=loop, device=device)
    elif topology == "radius":
        if radius is None:
            raise ConfigError("radius", "required for topology 'radius'")
        edge_index, dropped = radius_edges_with_stats(pos, radius, loop=loop, max_neighbours=max_neighbours)
        if dropped:
            warn_dropped(dropped, max_neighbours)
    elif topology == "knn":
        if k is None:
            raise ConfigError("k", "required for topology 'knn'")
        edge_index = knn_edges(pos, k, loop=loop)
    else:
        raise ConfigError("topology", f"unknown topology {topology!r}; allowed: {', '.join(TOPOLOGIES)}")
    flat_pos = pos.reshape(b * n, d)
    flat_vel = None if vel is None else vel.reshape(b * n, d)
    batch, agent_index = _robot_layout(b, n, str(device))
    return GraphBatch(
        x=x.reshape(b * n, -1),
        edge_index=edge_index,
        edge_attr=edge_features(flat_pos, edge_index, flat_vel),
        pos=flat_pos,
        batch=batch,
        node_type=torch.zeros_like(batch),
        agent_index=agent_index,
    )


@lru_cache(maxsize=32)
def _robot_layout(b: int, n: int, device: str) -> tuple[Tensor, Tensor]:
    batch = torch.arange(b, device=device).repeat_interleave(n)
    return batch, torch.arange(b * n, device=device).view(b, n)


def _check_pos(pos: Tensor) -> None:
    if pos.dim() != 3 or not pos.is_floating_point():
        raise ConfigError("pos", f"expected a float tensor [B, N, D], got {tuple(pos.shape)} {pos.dtype}")


def _check_radius(radius: float | None, field: str) -> None:
    if radius is None or not (radius > 0) or math.isnan(radius):
        raise ConfigError(field, f"must be > 0, got {radius}")
