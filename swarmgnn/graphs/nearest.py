"""Each target's k nearest sources among given edges: the `max_neighbours` cap of radius graphs
and the last step of the kNN cell search."""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from swarmgnn.graphs.index_ops import on_numpy


def nearest_per_target(dst: Tensor, src: Tensor, d2: Tensor, k: int, v: int, *, use_numpy: bool = True) -> Tensor:
    """Marks each target's k nearest sources, ties broken by the lower source id.

    Args:
        dst, src: `[E]` target and source ids below `v`, sorted by (dst, src); d2: `[E]` their
            squared distances (non-negative); use_numpy: sort through numpy on the CPU.
    Returns:
        `[E]` bool, True for the kept edges.
    """
    n_edges = dst.numel()
    deg = torch.bincount(dst, minlength=v)
    if n_edges == 0 or int(deg.max()) <= k:
        return torch.ones(n_edges, dtype=torch.bool, device=dst.device)
    # A stable sort by (dst, d2) keeps the (dst, src) input order among ties: (dst, d2, src).
    if d2.dtype == torch.float32 and v < 2**31:
        # Non-negative float32s order like their bit patterns: pack (dst, d2) into one int64.
        key = (dst << 32) | (d2.view(torch.int32).to(torch.int64) & 0xFFFFFFFF)
        if on_numpy(key, use_numpy):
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
