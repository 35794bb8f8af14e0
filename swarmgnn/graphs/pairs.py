"""Edge sets from positions, for all B environments in one call (no loop over robots or envs)."""

from __future__ import annotations

from functools import lru_cache

import torch
from torch import Tensor

from swarmgnn.graphs.distance import add_square


@lru_cache(maxsize=64)
def _all_pairs(n_src: int, n_dst: int, exclude_diagonal: bool, device: str) -> tuple[Tensor, Tensor]:
    src = torch.arange(n_src, device=device).repeat_interleave(n_dst)
    dst = torch.arange(n_dst, device=device).repeat(n_src)
    if exclude_diagonal:
        keep = src != dst
        src, dst = src[keep], dst[keep]
    return src, dst


def full_pairs(
    batch: int, n_src: int, n_dst: int, exclude_diagonal: bool, device: torch.device
) -> tuple[Tensor, Tensor, Tensor]:
    """Every (source, target) pair in every environment.

    Returns:
        `(env, src, dst)`, each `[B * P]`, with local node ids; P = n_src * n_dst
        (minus the diagonal when `exclude_diagonal`).
    """
    src, dst = _all_pairs(n_src, n_dst, exclude_diagonal, str(device))
    pairs = src.numel()
    env = torch.arange(batch, device=device).repeat_interleave(pairs)
    return env, src.repeat(batch), dst.repeat(batch)


def radius_pairs(
    src_pos: Tensor, dst_pos: Tensor, radius: float, exclude_diagonal: bool
) -> tuple[Tensor, Tensor, Tensor]:
    """(source, target) pairs closer than `radius` (inclusive), per environment.

    Batched dense distances: O(B * N_src * N_dst), right for the small teams of the swarm
    tasks (`radius.radius_edges` has the cell list for large ones). A pair is close when
    `sum((p_src - p_dst)^2) <= radius^2`, the same test as `radius.radius_edges`.

    Args:
        src_pos: `[B, N_src, D]`; dst_pos: `[B, N_dst, D]`.
    Returns:
        `(env, src, dst)`, each `[E]`, with local node ids, sorted by (env, src, dst).
    """
    d2 = None
    for k in range(src_pos.shape[-1]):
        d2 = add_square(d2, src_pos[..., k].unsqueeze(2) - dst_pos[..., k].unsqueeze(1))  # [B, N_src, N_dst]
    close = d2 <= radius * radius
    if exclude_diagonal:
        close.diagonal(dim1=1, dim2=2).fill_(False)
    env, src, dst = close.nonzero(as_tuple=True)
    return env, src, dst
