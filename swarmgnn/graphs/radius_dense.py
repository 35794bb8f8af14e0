"""The dense radius backend: all pairs of each environment, O(B N^2) time and memory. The
fastest for small teams (the swarm tasks: 256 x 12, 1024 x 5)."""

from __future__ import annotations

from functools import lru_cache

import torch
from torch import Tensor

from swarmgnn.graphs.distance import pairwise_sq_dist
from swarmgnn.graphs.index_ops import divmod_int, flatnonzero

_PAIR_TABLE_MAX = 1 << 18  # entries; a cached table is at most 4 MiB


def dense_pairs(
    pos: Tensor, radius: float, *, loop: bool, want_d2: bool, strict: bool = False, use_numpy: bool = True
) -> tuple[Tensor, Tensor | None]:
    """Radius pairs by all-pairs distances.

    Args:
        pos: `[B, N, D]` positions; radius: r > 0 (inclusive); loop: add i -> i for every node;
        want_d2: also return each edge's squared distance; strict: only pairs with squared
            distance < r^2 (the open disc); use_numpy: integer primitives through numpy on the
            CPU (`index_ops`).
    Returns:
        `(edge_index [2, E], d2 [E] or None)`, sorted by (target, source).
    """
    b, n, _ = pos.shape
    d2 = pairwise_sq_dist(pos)  # [B, N(target), N(source)]
    close = d2 < radius * radius if strict else d2 <= radius * radius
    if not loop:
        close.diagonal(dim1=1, dim2=2).fill_(False)
    flat = flatnonzero(close.view(-1), use_numpy=use_numpy)  # (b N + i) N + j, ascending: sorted by (target, source)
    if b * n * n <= _PAIR_TABLE_MAX:
        edge_index = _pair_table(b, n, str(pos.device)).index_select(1, flat)
    else:
        dst, src_local = divmod_int(flat, n, use_numpy=use_numpy)
        edge_index = torch.stack([dst - divmod_int(dst, n, use_numpy=use_numpy)[1] + src_local, dst])
    return edge_index, (d2.view(-1).index_select(0, flat) if want_d2 else None)


@lru_cache(maxsize=8)
def _pair_table(b: int, n: int, device: str) -> Tensor:
    """`[2, B N N]`: (source, target) global ids of every entry (b, i, j) of a dense [B, N, N]
    distance matrix, so dense edges are one gather instead of integer divisions."""
    flat = torch.arange(b * n * n, device=device)
    dst = torch.div(flat, n, rounding_mode="floor")
    return torch.stack([dst - dst % n + flat % n, dst])
