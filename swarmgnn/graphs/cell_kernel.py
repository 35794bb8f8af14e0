"""The cell-list radius search compiled for the CPU (numba): the kernels behind
`radius_edges` for CPU tensors (`radius_compiled` runs them).

Why compiled: the vectorized cell list (`radius_cells`, used on other devices) expands every
candidate into temporaries and sorts all edges at the end; on the CPU that is ~10 passes over
~600,000 candidates at N = 100,000. Here each unordered pair of candidates is tested once, in cell order
(so a target's candidates are in cache), and the edges are never sorted as a whole: the close
pairs are grouped by node with a counting sort, and each node's short list is ordered in place.

Cells are a hair wider than r, so a target's neighbours lie within one cell of its own in every
dimension. Cell keys (`cell_keys`: environment, then the coordinates, the last varying fastest)
put the 3 cells of a row of that 3^D block (all coordinates but the last fixed) next to each
other in sorted order: a target's candidates are
3^(D-1) ranges of sorted positions, found in a table of cell starts (or by binary search when
occupancy is sparse); only the ranges after the target are searched, which visits each pair
once. The test is `sum((p_j - p_i)^2) <= r^2` in the dtype of the positions, one rounded
operation at a time (no fused multiply-add), the formula of the torch paths.

Steps (`radius_compiled` runs them, compiled by `kernels(D, parallel)`):
`cell_bounds` -> `cell_keys` -> `sort_into_cells` -> `candidate_counts` -> `close_pairs` ->
`neighbour_lists` -> `sorted_edges`; in the parallel build all but the counting sorts run in
parallel blocks of nodes or pairs.

The steps fill arrays they are given (scratch from `scratch.Workspace`, the result from
`scratch.output_array`); beyond those they allocate only small per-environment and per-block
tables (and, where occupancy is sparse, the argsort of the cell keys).

Shapes: V = B N nodes, ids `b * N + i`; D dimensions; E edges.
"""

from __future__ import annotations

import functools
import math
import types
from collections.abc import Callable
from typing import Any, NamedTuple

import numba
import numpy as np

_JIT = {"cache": True, "nogil": True, "boundscheck": False}
MAX_DIMS = 3


@numba.njit(inline="always", **_JIT)
def _cell(x: float, low: float, per_width: float) -> int:
    """Cell coordinate of position x, from 1 at `low`; the cells' slack covers the rounding of
    the reciprocal width."""
    return int(math.floor((x - low) * per_width)) + 1


@numba.njit(**_JIT)
def cell_bounds(pos: np.ndarray, n: int, per_width: float) -> tuple[np.ndarray, np.ndarray]:
    """Where each environment's cells start, and how many there are.

    Args:
        pos: `[V, D]` float positions of B = V / n environments of `n` nodes; per_width: 1 / the
            cell side.
    Returns:
        `(low [B, D] float64, top [D] int64)`: the lowest coordinate of each environment, and
        the largest cell coordinate (`_cell`, which starts at 1) over all environments.
    """
    v, d = pos.shape
    low = np.empty((v // n, d), np.float64)
    top = np.ones(d, np.int64)
    for env in range(v // n):
        for k in range(d):
            lo, hi = np.inf, -np.inf
            for i in range(env * n, env * n + n):
                x = np.float64(pos[i, k])
                lo, hi = min(lo, x), max(hi, x)
            low[env, k] = lo
            top[k] = max(top[k], _cell(hi, lo, per_width))  # _cell grows with the position
    return low, top


def cell_coords(pos: np.ndarray, n: int, low: np.ndarray, per_width: float, coords: np.ndarray) -> None:
    """Fills coords `[V, D]` int64 with the cell coordinates of every node (`cell_bounds`'s low)."""
    v, d = pos.shape
    for i in numba.prange(v):
        for k in range(d):
            coords[i, k] = _cell(np.float64(pos[i, k]), low[i // n, k], per_width)


def cell_keys(
    pos: np.ndarray, n: int, low: np.ndarray, per_width: float, strides: np.ndarray, env_size: int, key: np.ndarray
) -> None:
    """Fills key `[V]` int64: environment * env_size + sum of cell coordinate * stride."""
    v, d = pos.shape
    for i in numba.prange(v):
        env = i // n
        q = env * env_size
        for k in range(d):
            q += _cell(np.float64(pos[i, k]), low[env, k], per_width) * strides[k]
        key[i] = q


def coord_keys(coords: np.ndarray, n: int, strides: np.ndarray, env_size: int, key: np.ndarray) -> None:
    """Fills key `[V]` int64 as `cell_keys` does, from given (e.g. squeezed) coordinates."""
    v, d = coords.shape
    for i in numba.prange(v):
        q = (i // n) * env_size
        for k in range(d):
            q += coords[i, k] * strides[k]
        key[i] = q


def sort_into_cells(
    pos: np.ndarray, key: np.ndarray, order: np.ndarray, spos: np.ndarray, skey: np.ndarray, first: np.ndarray
) -> None:
    """Sorts the nodes by (environment, cell key), then id.

    Args:
        pos: `[V, D]`; key: `[V]` int64 cell keys (`cell_keys`).
    Fills:
        order `[V]` int32 (sorted position -> node id); spos `[V, D]` positions in sorted order;
        skey `[V]` int64 sorted keys; first `[number of keys + 1]` int32, first[q] = number of
        nodes with key < q: the table of cell starts. With `first` of size 0 there is no table
        (sparse occupancy: cells are then found by binary search in skey).
    """
    v, d = pos.shape
    if first.size:
        first[:] = 0
        for i in range(v):
            first[key[i] + 1] += 1
        for q in range(first.size - 1):
            first[q + 1] += first[q]
        for i in range(v):  # a counting sort, stable: ids ascend within a cell
            p = first[key[i]]
            first[key[i]] = p + 1
            order[p] = i
        for q in range(first.size - 1, 0, -1):  # the fill moved each start to the next cell's
            first[q] = first[q - 1]
        first[0] = 0
    else:
        order[:] = np.argsort(key, kind="mergesort")
    for p in numba.prange(v):
        i = order[p]
        skey[p] = key[i]
        for k in range(d):
            spos[p, k] = pos[i, k]


@numba.njit(inline="always", **_JIT)
def _block_bounds(v: int, chunks: int) -> np.ndarray:
    """`[chunks + 1]` int64: the sorted positions where each of `chunks` equal blocks starts
    (the same blocks in every step that splits the targets)."""
    return np.linspace(0, v, chunks + 1).astype(np.int64)


@numba.njit(inline="always", **_JIT)
def _first_at(first: np.ndarray, skey: np.ndarray, q: int) -> int:
    """The first sorted position whose cell key is >= q."""
    if first.size:
        return first[q]
    lo, hi = 0, skey.size
    while lo < hi:
        mid = (lo + hi) >> 1
        if skey[mid] < q:
            lo = mid + 1
        else:
            hi = mid
    return lo


@numba.njit(inline="always", **_JIT)
def _forward_range(first: np.ndarray, skey: np.ndarray, p: int, offset: int) -> tuple[int, int]:
    """Sorted positions `[lo, hi)` of the forward candidates of target p in the row of cells at
    key offset `offset` from its own: empty for rows before its own (offset < 0), after p in its
    own row, the whole row after it. Every unordered pair of nodes within one cell in every
    dimension is then in exactly one target's forward ranges."""
    if offset < 0:
        return 0, 0
    q = skey[p] + offset
    lo = p + 1 if offset == 0 else _first_at(first, skey, q - 1)
    return lo, _first_at(first, skey, q + 2)


def _pair_search_functions(dims: int) -> tuple[Callable[..., Any], Callable[..., Any]]:
    """`(candidate_counts, close_pairs)` for D = `dims` (1 to `MAX_DIMS`), a constant in the
    code: the loops over coordinates and over rows of cells are then unrolled (measured: a
    run-time D made the search about 30% slower)."""
    if not 1 <= dims <= MAX_DIMS:
        raise ValueError(f"dims must be 1 to {MAX_DIMS}, got {dims}")
    # Rows of the 3^D block around a cell: offsets -1..1 in the first D - 1 coordinates.
    span0 = 1 if dims >= 2 else 0
    span1 = 1 if dims >= 3 else 0

    def candidate_counts(
        skey: np.ndarray, first: np.ndarray, strides: np.ndarray, chunks: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """For `chunks` equal blocks of targets (sorted positions): `(at [chunks + 1] int64,
        reach [chunks] int64)`. Block c's forward candidates start at `at[c]` (the last entry
        is their total, a bound on the close pairs); none lies more than `reach[c]` sorted
        positions after its target."""
        v = skey.size
        stride0 = strides[0] if dims >= 2 else 0
        stride1 = strides[1] if dims >= 3 else 0
        bounds = _block_bounds(v, chunks)
        at = np.zeros(chunks + 1, np.int64)
        reach = np.zeros(chunks, np.int64)
        for c in numba.prange(chunks):
            total, far = 0, 0
            for p in range(bounds[c], bounds[c + 1]):
                for o0 in range(-span0, span0 + 1):
                    for o1 in range(-span1, span1 + 1):
                        lo, hi = _forward_range(first, skey, p, o0 * stride0 + o1 * stride1)
                        total += max(hi - lo, 0)
                        far = max(far, hi - 1 - p)
            at[c + 1] = total
            reach[c] = far
        for c in range(chunks):
            at[c + 1] += at[c]
        return at, reach

    def close_pairs(
        spos: np.ndarray,
        skey: np.ndarray,
        first: np.ndarray,
        strides: np.ndarray,
        radius_sq: np.floating,
        chunk_at: np.ndarray,
        pair_lo: np.ndarray,
        pair_hi: np.ndarray,
    ) -> np.ndarray:
        """Every unordered pair within the radius, once, as sorted positions lo < hi.

        Targets are visited in sorted (cell) order, in the blocks of `candidate_counts` run in
        parallel; block c writes its pairs from `chunk_at[c]` on.
        Args:
            spos, skey, first: from `sort_into_cells`; strides: `[D]` key strides; radius_sq:
            r^2 as a scalar of the positions' dtype; chunk_at: `candidate_counts`.
        Fills:
            pair_lo, pair_hi `[chunk_at[-1]]` int32.
        Returns:
            `[chunks]` int64: where each block's pairs end.
        """
        v = spos.shape[0]
        chunks = chunk_at.size - 1
        stride0 = strides[0] if dims >= 2 else 0
        stride1 = strides[1] if dims >= 3 else 0
        bounds = _block_bounds(v, chunks)
        ends = np.empty(chunks, np.int64)
        for c in numba.prange(chunks):
            at = chunk_at[c]
            for p in range(bounds[c], bounds[c + 1]):
                # The target's coordinates in locals: the pair stores could alias spos for the
                # compiler, which would reload them for every candidate otherwise.
                x0 = spos[p, 0]
                x1 = spos[p, 1] if dims >= 2 else x0
                x2 = spos[p, 2] if dims >= 3 else x0
                for o0 in range(-span0, span0 + 1):
                    for o1 in range(-span1, span1 + 1):
                        lo, hi = _forward_range(first, skey, p, o0 * stride0 + o1 * stride1)
                        for s in range(lo, hi):
                            diff = spos[s, 0] - x0
                            d2 = diff * diff
                            if dims >= 2:
                                diff = spos[s, 1] - x1
                                d2 += diff * diff
                            if dims >= 3:
                                diff = spos[s, 2] - x2
                                d2 += diff * diff
                            # Written always, kept when close: no unpredictable branch per candidate.
                            pair_lo[at] = p
                            pair_hi[at] = s
                            at += d2 <= radius_sq
            ends[c] = at
        return ends

    return candidate_counts, close_pairs


def neighbour_lists(
    order: np.ndarray,
    pair_lo: np.ndarray,
    pair_hi: np.ndarray,
    chunk_at: np.ndarray,
    chunk_end: np.ndarray,
    reach: np.ndarray,
    fill: np.ndarray,
    lists: np.ndarray,
    start: np.ndarray,
    degree: np.ndarray,
) -> None:
    """Both directions of every close pair, grouped by node: a counting sort by sorted position
    (the pairs of a node lie near each other in memory).

    The blocks of `close_pairs` run in parallel on the pairs whose both nodes are the block's
    own; the few at the end of a block that may reach into the next (lo within `reach` of the
    block's end: pairs are in lo order) are done after, in one thread.
    Args:
        order: `[V]` sorted position -> node id; pair_lo, pair_hi, chunk_at, chunk_end: from
            `close_pairs`; reach: from `candidate_counts`; fill: `[V + 1]` int64 scratch.
    Fills (indexed by node id): the neighbour ids of node i are
        `lists[start[i] : start[i] + degree[i]]`, unordered; lists `[2 pairs]` int32, start and
        degree `[V]` int64.
    """
    v = order.size
    chunks = chunk_end.size
    bounds = _block_bounds(v, chunks)
    own_end = np.empty(chunks, np.int64)  # block c's pairs before this have both nodes in c
    for c in range(chunks):
        pairs = pair_lo[chunk_at[c] : chunk_end[c]]
        own_end[c] = chunk_at[c] + np.searchsorted(pairs, bounds[c + 1] - reach[c])
    fill[:] = 0
    for c in numba.prange(chunks):
        _count_pairs(pair_lo, pair_hi, chunk_at[c], own_end[c], fill)
    for c in range(chunks):
        _count_pairs(pair_lo, pair_hi, own_end[c], chunk_end[c], fill)
    for p in range(v):
        fill[p + 1] += fill[p]
    for p in numba.prange(v):
        start[order[p]] = fill[p]
        degree[order[p]] = fill[p + 1] - fill[p]
    for c in numba.prange(chunks):
        _scatter_pairs(order, pair_lo, pair_hi, chunk_at[c], own_end[c], fill, lists)
    for c in range(chunks):
        _scatter_pairs(order, pair_lo, pair_hi, own_end[c], chunk_end[c], fill, lists)


@numba.njit(inline="always", **_JIT)
def _count_pairs(pair_lo: np.ndarray, pair_hi: np.ndarray, first: int, end: int, fill: np.ndarray) -> None:
    """Counts pairs first..end-1 for both their nodes, at fill[sorted position + 1]."""
    for k in range(first, end):
        fill[pair_lo[k] + 1] += 1
        fill[pair_hi[k] + 1] += 1


@numba.njit(inline="always", **_JIT)
def _scatter_pairs(
    order: np.ndarray,
    pair_lo: np.ndarray,
    pair_hi: np.ndarray,
    first: int,
    end: int,
    fill: np.ndarray,
    lists: np.ndarray,
) -> None:
    """Writes pairs first..end-1 into both nodes' lists at their cursors fill[sorted position]."""
    for k in range(first, end):
        a, b = pair_lo[k], pair_hi[k]
        lists[fill[a]] = order[b]
        fill[a] += 1
        lists[fill[b]] = order[a]
        fill[b] += 1


_UNUSED = np.int32(2**31 - 1)  # pads a short row for the sorting network: sorts last


@numba.njit(inline="always", **_JIT)
def _exchange(a: int, b: int) -> tuple[int, int]:
    return min(a, b), max(a, b)


@numba.njit(inline="always", **_JIT)
def _sort8(
    v0: int, v1: int, v2: int, v3: int, v4: int, v5: int, v6: int, v7: int
) -> tuple[int, int, int, int, int, int, int, int]:
    """The 8 values ascending: an optimal sorting network (19 compare-exchanges in 6 layers,
    Knuth TAOCP 5.3.4), branch-free, so short rows sort without mispredicted loop exits."""
    v0, v2 = _exchange(v0, v2)
    v1, v3 = _exchange(v1, v3)
    v4, v6 = _exchange(v4, v6)
    v5, v7 = _exchange(v5, v7)
    v0, v4 = _exchange(v0, v4)
    v1, v5 = _exchange(v1, v5)
    v2, v6 = _exchange(v2, v6)
    v3, v7 = _exchange(v3, v7)
    v0, v1 = _exchange(v0, v1)
    v2, v3 = _exchange(v2, v3)
    v4, v5 = _exchange(v4, v5)
    v6, v7 = _exchange(v6, v7)
    v2, v4 = _exchange(v2, v4)
    v3, v5 = _exchange(v3, v5)
    v1, v4 = _exchange(v1, v4)
    v3, v6 = _exchange(v3, v6)
    v1, v2 = _exchange(v1, v2)
    v3, v4 = _exchange(v3, v4)
    v5, v6 = _exchange(v5, v6)
    return v0, v1, v2, v3, v4, v5, v6, v7


@numba.njit(inline="always", **_JIT)
def _row_value(lists: np.ndarray, a: int, m: int, k: int, self_id: int, loop: bool) -> int:
    """Entry k of a row of m neighbours at lists[a:], then the node itself with `loop`, then
    padding."""
    if k < m:
        return lists[a + k]
    if loop and k == m:
        return self_id
    return _UNUSED


_SORT_BLOCKS = 64  # blocks of targets in sorted_edges, each with its own row buffer


def sorted_edges(
    lists: np.ndarray, start: np.ndarray, degree: np.ndarray, offset: np.ndarray, loop: bool, out: np.ndarray
) -> None:
    """`edge_index` sorted by (target, source) from `neighbour_lists`' output (i's neighbours
    are the sources of the edges into i), with i -> i for every node when `loop`.

    Rows of up to 8 sources (most: about 6 on average) go through a sorting network; rows of up
    to 16 are copied into a buffer padded to 16 and each entry is ranked by counting the smaller
    ones over all 16 (a fixed, branch-free loop); longer ones are ranked over the row itself
    (ids are unique).
    Args:
        offset: `[V + 1]` int64, where each target's row starts in `out` (its last entry is E).
    Fills:
        out `[2, E]` int64.
    """
    v = degree.size
    extra = 1 if loop else 0
    bounds = _block_bounds(v, _SORT_BLOCKS)
    for c in numba.prange(_SORT_BLOCKS):
        row = np.empty(16, np.int32)
        for i in range(bounds[c], bounds[c + 1]):
            a, m, at = start[i], degree[i], offset[i]
            if m + extra <= 8:
                short = _sort8(
                    _row_value(lists, a, m, 0, i, loop),
                    _row_value(lists, a, m, 1, i, loop),
                    _row_value(lists, a, m, 2, i, loop),
                    _row_value(lists, a, m, 3, i, loop),
                    _row_value(lists, a, m, 4, i, loop),
                    _row_value(lists, a, m, 5, i, loop),
                    _row_value(lists, a, m, 6, i, loop),
                    _row_value(lists, a, m, 7, i, loop),
                )
                for x in range(m + extra):
                    out[0, at + x] = short[x]
                    out[1, at + x] = i
            elif m + extra <= 16:
                for x in range(16):
                    row[x] = _row_value(lists, a, m, x, i, loop)
                for x in range(m + extra):
                    rank = 0
                    for y in range(16):
                        rank += row[y] < row[x]
                    out[0, at + rank] = row[x]
                    out[1, at + rank] = i
            else:
                _rank_long_row(lists, a, m, i, loop, at, out)


@numba.njit(inline="always", **_JIT)
def _rank_long_row(lists: np.ndarray, a: int, m: int, i: int, loop: bool, at: int, out: np.ndarray) -> None:
    """Writes the row of m neighbours at lists[a:] (and i itself with `loop`) sorted into out
    from column `at`, each entry at its rank."""
    extra = 1 if loop else 0
    below_self = 0
    for x in range(a, a + m):
        rank = extra * (i < lists[x])
        for y in range(a, a + m):
            rank += lists[y] < lists[x]
        out[0, at + rank] = lists[x]
        out[1, at + rank] = i
        below_self += lists[x] < i
    if loop:
        out[0, at + below_self] = i
        out[1, at + below_self] = i


class Kernels(NamedTuple):
    """The compiled steps for one D, one thread or parallel (see the module docstring)."""

    cell_coords: Callable[..., None]
    cell_keys: Callable[..., None]
    coord_keys: Callable[..., None]
    sort_into_cells: Callable[..., None]
    candidate_counts: Callable[..., tuple[np.ndarray, np.ndarray]]
    close_pairs: Callable[..., np.ndarray]
    neighbour_lists: Callable[..., None]
    sorted_edges: Callable[..., None]


@functools.cache
def kernels(dims: int, parallel: bool) -> Kernels:
    """The steps compiled for D = `dims`, with their `prange` loops run in parallel (numba's
    OpenMP pool, `numba.set_num_threads`) or as plain loops. The plain ones never touch OpenMP:
    like torch on one thread they work in a child forked after the parent ran parallel code,
    where numba's pool aborts the process."""
    functions = (cell_coords, cell_keys, coord_keys, sort_into_cells, *_pair_search_functions(dims))
    compiled = []
    for fn in (*functions, neighbour_lists, sorted_edges):
        # A name of its own per D and variant: numba's on-disk cache tells functions apart by
        # name (not by the parallel flag), and with one name for all Ds the second D compiled
        # in a process failed on return (numba 0.68: "In 'NRT_adapt_ndarray_to_python',
        # 'descr' is NULL").
        name = f"{fn.__name__}_{dims}d_{'parallel' if parallel else 'serial'}"
        copy = types.FunctionType(fn.__code__, fn.__globals__, name, fn.__defaults__, fn.__closure__)
        copy.__qualname__ = name
        compiled.append(numba.njit(parallel=parallel, **_JIT)(copy))
    return Kernels(*compiled)
