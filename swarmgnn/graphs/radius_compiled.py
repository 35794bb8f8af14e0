"""The compiled cell list (numba, CPU): radius pairs for float32/float64 positions, D <= 3.

This module runs the compiled steps of `cell_kernel` (the algorithm is described there) on
numba's threads, with scratch memory from `scratch`. Cells are a hair wider than r; keys are
laid out as in the vectorized cell list (`radius_cells`: the last coordinate varies fastest, so
the 3 cells of a row are contiguous). numba is imported on the first call, not with the package.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import torch
from torch import Tensor

from swarmgnn.graphs import scratch
from swarmgnn.graphs.cell_grid import CELL_SLACK, check_keys_fit, compress_coords, keys_overflow
from swarmgnn.graphs.checks import check_finite
from swarmgnn.graphs.distance import sq_dist

if TYPE_CHECKING:
    from swarmgnn.graphs.cell_kernel import Kernels

# The compiled cell list uses torch's thread count (`torch.set_num_threads`) from this many
# nodes; below it one thread is faster. Measured (1 vs 2 threads, one process): calls back to
# back, 2,000 nodes 0.32 vs 0.40 ms, 5,000 0.73 vs 0.63; with other work (cKDTree) between
# calls two threads pay off from about 10,000 (1.55 vs 1.49 ms; 50,000: 9.1 vs 7.9).
PARALLEL_MIN_NODES = 4096


def compiled_supports(pos: Tensor) -> bool:
    """Whether the compiled cell list takes `pos [B, N, D]`: a CPU tensor, float32 or float64,
    D <= `cell_kernel.MAX_DIMS`."""
    from swarmgnn.graphs.cell_kernel import MAX_DIMS

    return pos.device.type == "cpu" and pos.dtype in (torch.float32, torch.float64) and pos.shape[-1] <= MAX_DIMS


def compiled_pairs(
    pos: Tensor,
    radius: float,
    *,
    loop: bool,
    want_d2: bool,
    strict: bool = False,
    parallel_min_nodes: int = PARALLEL_MIN_NODES,
) -> tuple[Tensor, Tensor | None]:
    """Radius pairs by the compiled cell list.

    Args:
        pos: `[B, N, D]` finite positions that `compiled_supports`; radius: r > 0 (inclusive);
        loop: add i -> i for every node; want_d2: also return each edge's squared distance;
        strict: only pairs with squared distance < r^2 (the open disc);
        parallel_min_nodes: from this many nodes (B N) the steps run in parallel on
            min(torch's, numba's) thread count, below it on one thread.
    Returns:
        `(edge_index [2, E], d2 [E] or None)`, sorted by (target, source).
    """
    b, n, d = pos.shape
    v = b * n
    flat = pos.reshape(v, d)
    if v == 0:
        return torch.empty(2, 0, dtype=torch.long), (flat.new_empty(0) if want_d2 else None)
    check_finite(pos)
    edge_index = _compiled_edges(pos, radius, loop, strict, parallel_min_nodes)
    return edge_index, (sq_dist(flat, edge_index[0], edge_index[1]) if want_d2 else None)


def _compiled_edges(pos: Tensor, radius: float, loop: bool, strict: bool, parallel_min_nodes: int) -> Tensor:
    """`edge_index [2, E]` of `[B, N, D]` CPU positions, sorted by (dst, src), on one thread or
    on numba's pool."""
    import numba

    from swarmgnn.graphs import cell_kernel

    b, n, d = pos.shape
    v = b * n
    flat = pos.reshape(v, d).contiguous().numpy()
    ws = scratch.workspace()
    torch_threads = torch.get_num_threads()
    threads = min(torch_threads, numba.config.NUMBA_NUM_THREADS) if v >= parallel_min_nodes else 1
    if threads == 1:  # the plain build: no OpenMP at all
        return _compiled_steps(flat, n, radius, loop, strict, ws, cell_kernel.kernels(d, parallel=False), chunks=1)
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        steps = cell_kernel.kernels(d, parallel=True)
        edge_index = _compiled_steps(flat, n, radius, loop, strict, ws, steps, chunks=4 * threads)
    finally:
        numba.set_num_threads(before)
        if torch.get_num_threads() != torch_threads:
            # numba's OpenMP pool and torch's are one GNU OpenMP runtime (same libgomp.so.1), and
            # starting numba's pool (first call) can set that runtime's thread count to
            # NUMBA_NUM_THREADS (all cores by default).
            torch.set_num_threads(torch_threads)
    return edge_index


def _compiled_steps(
    flat: np.ndarray,
    n: int,
    radius: float,
    loop: bool,
    strict: bool,
    ws: scratch.Workspace,
    steps: Kernels,
    chunks: int,
) -> Tensor:
    """`_compiled_edges` on `[V, D]` positions of environments of n nodes, with the compiled
    `steps` in `chunks` blocks (parallel ones on numba's current thread count)."""
    from swarmgnn.graphs import cell_kernel

    v, d = flat.shape
    b = v // n
    per_width = 1.0 / (radius * (1.0 + CELL_SLACK))
    low, top = cell_kernel.cell_bounds(flat, n, per_width)
    sizes = (top + 2).tolist()  # coordinates start at 1 and have one spare cell on either side
    squeezed = None
    if keys_overflow(b, sizes):  # squeeze empty stretches of cell coordinates first
        coords = ws.take("coords", (v, d), np.int64)
        steps.cell_coords(flat, n, low, per_width, coords)
        squeezed, sizes = compress_coords(torch.from_numpy(coords), spare=1)
        check_keys_fit(b, sizes)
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
    if strict:  # d2 < r^2 is d2 <= the float just below r^2
        radius_sq = np.nextafter(radius_sq, flat.dtype.type(-np.inf))
    chunk_end = steps.close_pairs(spos, skey, first, strides, radius_sq, chunk_at, pair_lo, pair_hi)
    n_pairs = int((chunk_end - chunk_at[:-1]).sum())
    lists = ws.take("lists", (2 * n_pairs,), np.int32)
    start, degree = ws.take("start", (v,), np.int64), ws.take("degree", (v,), np.int64)
    fill = ws.take("fill", (v + 1,), np.int64)
    steps.neighbour_lists(order, pair_lo, pair_hi, chunk_at, chunk_end, reach, fill, lists, start, degree)
    offset = ws.take("offset", (v + 1,), np.int64)
    offset[0] = 0
    np.cumsum(degree + 1 if loop else degree, out=offset[1:])
    edge_index = scratch.output_array((2, int(offset[-1])), np.int64)
    steps.sorted_edges(lists, start, degree, offset, loop, edge_index)
    return torch.from_numpy(edge_index)
