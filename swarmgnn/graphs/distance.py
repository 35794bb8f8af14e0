"""Squared distances with one rounding rule for every graph builder.

A pair j -> i is close iff `sum((p_j - p_i)^2) <= r^2` in the dtype of the positions, each
product and sum rounded on its own (no fused multiply-add), coordinates summed in order. The
dense, vectorized cell-list and compiled backends all use this formula, so they return the same
edges bit for bit.
"""

from __future__ import annotations

import torch
from torch import Tensor


def add_square(d2: Tensor | None, diff: Tensor) -> Tensor:
    """`d2 + diff^2` (`diff^2` when d2 is None), in place in both; the product is rounded before
    the sum, as in the compiled cell list (torch's `addcmul_` fuses them on the CPU)."""
    square = diff.mul_(diff)
    return square if d2 is None else d2.add_(square)


def squared_norm(diff: Tensor) -> Tensor:
    """`sum_k diff[..., k]^2` of differences `[..., D]` -> `[...]`, by the same rule (each product
    rounded, coordinates summed in order); leaves `diff` as it is."""
    d2 = diff[..., 0] * diff[..., 0]
    for k in range(1, diff.shape[-1]):
        d2 = d2 + diff[..., k] * diff[..., k]
    return d2


def pairwise_sq_dist(pos: Tensor) -> Tensor:
    """`[B, N, N]` squared distances of `[B, N, D]` positions, entry [b, i, j] = |p_j - p_i|^2,
    one dimension at a time (no [B, N, N, D] temporary)."""
    d2 = None
    for k in range(pos.shape[-1]):
        c = pos[..., k]
        d2 = add_square(d2, c.unsqueeze(1) - c.unsqueeze(2))  # [b, i, j] += (c_j - c_i)^2
    return d2


def gather_rows(x: Tensor, index: Tensor) -> Tensor:
    """`x[index]` for `[V, D]` rows. A float32 row of two coordinates is gathered as one int64
    (a single pass over the index instead of one per coordinate)."""
    if x.dtype == torch.float32 and x.shape[1] == 2:
        packed = x.contiguous().view(torch.int64).view(-1)
        return packed.index_select(0, index).view(torch.float32).view(-1, 2)
    return x.index_select(0, index)


def sq_dist(flat: Tensor, src: Tensor, dst: Tensor) -> Tensor:
    """`[E]` squared distances |p_src - p_dst|^2 of rows of `flat [V, D]`."""
    src_rows, dst_rows = gather_rows(flat, src), gather_rows(flat, dst)
    d2 = None
    for k in range(flat.shape[1]):
        d2 = add_square(d2, src_rows[:, k] - dst_rows[:, k])
    return d2
