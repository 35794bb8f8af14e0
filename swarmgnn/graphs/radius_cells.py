"""The vectorized cell list (torch, any device): radius pairs in O(N + E) time and memory.

Nodes are sorted once by (environment, cell, id), with cells a hair larger than r / 2, so a
target's neighbours lie within 2 cells of its own in every dimension. Cell keys are laid out so
that the five cells of a row of that block (the last coordinate -2..+2) are contiguous in sorted
order, so a target's candidates are a few ranges of sorted positions: 3 ranges in 2D, 13 in 3D
for the forward half of its 5^D block (each unordered pair is tested once, then mirrored). Range
bounds come from a table of cell starts (or a binary search when the occupied cells are sparse,
e.g. a few far-apart robots); candidates are expanded with repeat/arange and tested on their
squared distance (`distance`). No Python loop over nodes, edges or environments (only over the
5^(D-1) rows). Large arenas cannot overflow the int64 keys: empty stretches of cell coordinates
are squeezed first (`cell_grid`). Finally the edges are sorted by (target, source) as unique
int64 keys `dst << bits | src`.

The kNN cell search (`knn`) reuses the sorting and the candidate ranges.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import lru_cache
from typing import NamedTuple

import numpy as np
import torch
from torch import Tensor

from swarmgnn.graphs.cell_grid import CELL_SLACK, check_keys_fit, compress_coords, keys_overflow
from swarmgnn.graphs.checks import check_finite
from swarmgnn.graphs.distance import sq_dist
from swarmgnn.graphs.index_ops import flatnonzero, id_bits, on_numpy, ranges, repeat, sorted_edges

# Cells are r / 2 wide: a target's candidates then cover 3.1 r^2 (2D, forward half) instead of
# 4.5 r^2 with cells of r, 30% fewer distance tests for one more range per target.
CELLS_PER_RADIUS = 2


def torch_cell_pairs(
    pos: Tensor, radius: float, *, loop: bool, want_d2: bool, strict: bool = False, use_numpy: bool = True
) -> tuple[Tensor, Tensor | None]:
    """Radius pairs by the vectorized cell list.

    Args:
        pos: `[B, N, D]` finite positions; radius: r > 0 (inclusive); loop: add i -> i for every
        node; want_d2: also return each edge's squared distance; strict: only pairs with
        squared distance < r^2 (the open disc); use_numpy: integer primitives through numpy on
        the CPU (`index_ops`).
    Returns:
        `(edge_index [2, E], d2 [E] or None)`, sorted by (target, source).
    """
    b, n, d = pos.shape
    v = b * n
    device = pos.device
    flat = pos.reshape(v, d)
    if v == 0:
        return torch.empty(2, 0, dtype=torch.long, device=device), (flat.new_empty(0) if want_d2 else None)
    check_finite(pos)
    cells = sort_into_cells(pos, radius, use_numpy=use_numpy)
    # Each unordered pair is visited once, from the target that comes first in sorted order;
    # the edges are mirrored afterwards.
    lo, hi = candidate_ranges(cells, cells.sorted_key, forward=True)
    src_p, dst_p = close_in_ranges(
        flat.index_select(0, cells.order), None, lo, hi, radius, strict=strict, use_numpy=use_numpy
    )
    a = cells.order.index_select(0, src_p)
    bb = cells.order.index_select(0, dst_p)
    src, dst = [a, bb], [bb, a]
    if loop:
        ids = torch.arange(v, device=device)
        src.append(ids)
        dst.append(ids)
    edge_index = sorted_edges(src, dst, v, use_numpy=use_numpy)
    return edge_index, (sq_dist(flat, edge_index[0], edge_index[1]) if want_d2 else None)


class Cells(NamedTuple):
    """Nodes sorted by (environment, cell, id): `order [V]` (sorted position -> node id),
    `sorted_key [V]` (int64 cell key of each sorted position), the key stride of each dimension,
    and `first_at(q)`: for int64 cell keys q, the first sorted position whose key is >= q."""

    order: Tensor
    sorted_key: Tensor
    strides: tuple[int, ...]
    first_at: Callable[[Tensor], Tensor]


def sort_into_cells(pos: Tensor, radius: float, *, use_numpy: bool) -> Cells:
    """Sorts the `[B, N, D]` nodes by (environment, cell), then node id; cells are a hair wider
    than `radius / CELLS_PER_RADIUS`."""
    b, n, d = pos.shape
    v = b * n
    s = CELLS_PER_RADIUS
    device = pos.device
    low = pos.amin(dim=1, keepdim=True).to(torch.float64)
    # Coordinates start at s in every environment and dimension, and each dimension has room
    # for s more cells on either side, so "cell + offset" never wraps into another row or env.
    width = radius / s * (1.0 + CELL_SLACK)
    coords = torch.floor((pos.to(torch.float64) - low) / width)
    coords = coords.long().add_(s).view(v, d)
    sizes = (coords.amax(dim=0) + s + 1).tolist() if v else [2 * s + 1] * d
    if keys_overflow(b, sizes):
        coords, sizes = compress_coords(coords, spare=s)
        check_keys_fit(b, sizes)
    env_size = math.prod(sizes)
    strides = [math.prod(sizes[k + 1 :]) for k in range(d)]
    key = coords[:, d - 1].clone()
    for k in range(d - 1):
        key.add_(coords[:, k], alpha=strides[k])
    key = key.view(b, n).add_((torch.arange(b, device=device) * env_size).unsqueeze(1)).view(v)
    n_keys = b * env_size
    bits = id_bits(v)
    if on_numpy(pos, use_numpy) and n_keys < 1 << (63 - bits):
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

    return Cells(order, sorted_key, tuple(strides), first_at)


def candidate_ranges(cells: Cells, key: Tensor, *, forward: bool) -> tuple[Tensor, Tensor]:
    """Ranges of sorted positions `[lo, hi)` `[M, R]` that hold every node within one radius of
    the M targets whose cell keys are `key [M]`.

    A target's neighbours lie in the block of cells within `CELLS_PER_RADIUS` (s) of its own,
    in every dimension. The keys are laid out so that the 2s + 1 cells of a row of that block
    (all coordinates but the last fixed) are contiguous in sorted order: one range per row.
    With `forward` (the targets are all V sorted positions, in order) only the rows with a
    larger key than the target's own are taken, and its own row from just after the target:
    every unordered pair is then in exactly one target's ranges.
    """
    s = CELLS_PER_RADIUS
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


def close_in_ranges(
    sorted_pos: Tensor,
    targets: Tensor | None,
    lo: Tensor,
    hi: Tensor,
    radius: float,
    *,
    strict: bool = False,
    use_numpy: bool,
) -> tuple[Tensor, Tensor]:
    """Pairs within `radius` among candidate ranges of sorted positions.

    Args:
        sorted_pos: `[V, D]` positions in cell order. targets: `[M]` sorted positions of the
            targets, or None for all V in order. lo, hi: `[M, R]` candidate ranges [lo, hi).
        strict: squared distance < r^2 instead of <= r^2.
    Returns:
        `(src_p, dst_p)`: sorted positions of the sources and targets of the close pairs.
    """
    device = sorted_pos.device
    counts = (hi - lo).clamp_(min=0)
    per_target = counts.sum(1)
    counts = counts.view(-1)
    total = int(per_target.sum())
    src_p = ranges(lo.view(-1), counts, total, use_numpy=use_numpy)
    ids = torch.arange(lo.shape[0], device=device) if targets is None else targets
    dst_p = repeat(ids, per_target, total, use_numpy=use_numpy)
    d2 = sq_dist(sorted_pos, src_p, dst_p)
    close = flatnonzero(d2 < radius * radius if strict else d2 <= radius * radius, use_numpy=use_numpy)
    return src_p.index_select(0, close), dst_p.index_select(0, close)


@lru_cache(maxsize=8)
def _row_offsets(strides: tuple[int, ...]) -> tuple[int, ...]:
    """Key offsets of the (2s + 1)^(D-1) rows of cells within s of a cell (0 is its own row)."""
    steps = range(-CELLS_PER_RADIUS, CELLS_PER_RADIUS + 1)
    prefixes = _offsets(len(strides) - 1, steps)
    return tuple(sum(o * st for o, st in zip(prefix, strides[:-1], strict=True)) for prefix in prefixes)


def _offsets(d: int, steps: range) -> list[tuple[int, ...]]:
    if d == 0:
        return [()]
    return [(o, *rest) for o in steps for rest in _offsets(d - 1, steps)]
