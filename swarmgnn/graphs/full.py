"""Full graphs: every ordered pair of nodes within each environment."""

from __future__ import annotations

from functools import lru_cache

import torch
from torch import Tensor


def full_edges(batch: int, n: int, *, loop: bool = False, device: torch.device | str = "cpu") -> Tensor:
    """Every ordered pair of nodes within each of `batch` environments of `n` nodes:
    `edge_index [2, B * n * (n - 1)]` (or `[2, B * n * n]` with `loop`) over ids `b * n + i`,
    sorted by target then source. Cached per size: do not modify."""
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
