"""kNN graphs: edges j -> i from each target's k nearest sources in its environment, for B
environments in one call; `edge_index` as in `radius` (ids `b * N + i`, sorted by target, then
source)."""

from __future__ import annotations

import math

import torch
from torch import Tensor

from swarmgnn.core.errors import ConfigError
from swarmgnn.graphs.checks import check_finite, check_pos, method_error
from swarmgnn.graphs.distance import add_square, sq_dist
from swarmgnn.graphs.index_ops import flatnonzero, sorted_edges
from swarmgnn.graphs.nearest import nearest_per_target
from swarmgnn.graphs.radius import use_dense
from swarmgnn.graphs.radius_cells import candidate_ranges, close_in_ranges, sort_into_cells

KNN_METHODS = ("auto", "dense", "cells")


def knn_edges(pos: Tensor, k: int, *, loop: bool = False, method: str = "auto") -> Tensor:
    """Edges j -> i from each target's k nearest sources in its environment (ties broken by
    the lower source id); with `loop` the target itself is a candidate (at distance 0).

    k is clipped to N - 1 (N with `loop`) when the environment is smaller, so every target then
    receives every other node of its environment.

    Args:
        pos: `[B, N, D]`. k: >= 1.
        method: "dense" (`knn_dense`), "cells" (`knn_cells`) or "auto" (`radius.use_dense`).
    Returns:
        `edge_index [2, B * N * k']`, k' the clipped k, sorted by target then source.
    """
    check_pos(pos)
    pos = pos.detach()
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise ConfigError("k", f"must be an integer >= 1, got {k!r}")
    if method not in KNN_METHODS:
        raise method_error(method, KNN_METHODS)
    b, n, _ = pos.shape
    kk = min(k, n if loop else n - 1)
    if kk <= 0 or b * n == 0:
        return torch.empty(2, 0, dtype=torch.long, device=pos.device)
    if method == "dense" or (method == "auto" and use_dense(b, n)):
        return knn_dense(pos, kk, loop=loop)
    return knn_cells(pos, kk, loop=loop)


def knn_dense(pos: Tensor, k: int, *, loop: bool, block: int = 2048) -> Tensor:
    """kNN by all pairs, O(B N^2), taken in blocks of `block` targets to bound memory.

    Args:
        pos: `[B, N, D]`, N >= 1; k: 1 <= k <= N - 1 (N with `loop`).
    Returns:
        `edge_index [2, B N k]`, sorted by target then source.
    """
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
        nearest = torch.sort(d2, dim=-1, stable=True).indices[..., :k]
        parts.append(torch.sort(nearest, dim=-1).values)  # [B, C, k], sources ascending
    src = torch.cat(parts, dim=1) + (torch.arange(b, device=device) * n).view(b, 1, 1)
    dst = torch.arange(b * n, device=device).repeat_interleave(k)
    return torch.stack([src.view(-1), dst])


def knn_cells(pos: Tensor, k: int, *, loop: bool, use_numpy: bool = True) -> Tensor:
    """kNN by vectorized cell lists with a growing radius: a radius that should hold about 2k
    neighbours is tried first, and only the targets that found fewer than k retry with twice
    the radius; O(N k) for evenly spread robots, more where many robots share one cell.

    Args:
        pos: `[B, N, D]` finite, N >= 1; k: 1 <= k <= N - 1 (N with `loop`); use_numpy: integer
            primitives through numpy on the CPU (`index_ops`).
    Returns:
        `edge_index [2, B N k]`, sorted by target then source.
    """
    check_finite(pos)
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
    radius = (2.0 * k * volume / (n * unit_ball)) ** (1.0 / d)
    if not radius > 0 or not math.isfinite(radius):
        radius = 1.0
    pending = None  # node ids still short of k neighbours; None = all
    found_src, found_dst = [], []
    while pending is None or pending.numel():  # a few passes: the radius doubles each time
        cells = sort_into_cells(pos, radius, use_numpy=use_numpy)
        order = cells.order
        rank = torch.empty_like(order)
        rank[order] = torch.arange(v, device=device)
        targets = rank if pending is None else rank.index_select(0, pending)  # sorted positions
        lo, hi = candidate_ranges(cells, cells.sorted_key.index_select(0, targets), forward=False)
        src_p, dst_p = close_in_ranges(flat.index_select(0, order), targets, lo, hi, radius, use_numpy=use_numpy)
        src, dst = order.index_select(0, src_p), order.index_select(0, dst_p)
        if not loop:
            other = flatnonzero(src != dst, use_numpy=use_numpy)
            src, dst = src.index_select(0, other), dst.index_select(0, other)
        src, dst = sorted_edges([src], [dst], v, use_numpy=use_numpy).unbind(0)
        deg = torch.bincount(dst, minlength=v)
        done = deg.index_select(0, dst) >= k
        src, dst = src[done], dst[done]
        keep = nearest_per_target(dst, src, sq_dist(flat, src, dst), k, v, use_numpy=use_numpy)
        found_src.append(src[keep])
        found_dst.append(dst[keep])
        short = deg < k
        if pending is None:
            pending = flatnonzero(short, use_numpy=use_numpy)
        else:
            pending = pending[short.index_select(0, pending)]
        radius *= 2.0
    return sorted_edges(found_src, found_dst, v, use_numpy=use_numpy)
