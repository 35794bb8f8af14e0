"""The per-edge terms of the flocking task summed in one compiled pass over the edges (numba, CPU).

`features.neighbour_sums` calls `edge_sums` for CPU float32/float64 tensors; elsewhere it runs
the same arithmetic in torch (`features.neighbour_sums_torch`). Every operation is the torch
path's, in the dtype of the positions and in the same order (the constants arrive in that
dtype, so nothing is computed in float64 for float32 positions), and each robot's terms are
added in edge order starting from 0, as `index_add_` does: both paths give the same bits.
"""

from __future__ import annotations

import numba
import numpy as np

# error_model="numpy": a division by zero gives inf/nan as in torch, not a Python exception.
_JIT = {"cache": True, "nogil": True, "boundscheck": False, "error_model": "numpy"}


@numba.njit(**_JIT)
def edge_sums(
    pos: np.ndarray,
    vel: np.ndarray,
    src: np.ndarray,
    dst: np.ndarray,
    n: int,
    two: np.floating,
    close_sq: np.floating,
    features: np.ndarray,
    grad: np.ndarray,
    degree: np.ndarray,
    close_pairs: np.ndarray,
) -> None:
    """Fills the sums over each robot's incoming edges (neighbour j -> robot i).

    Args:
        pos, vel: `[V, 2]`, V = B n; src, dst: `[E]` int64 edge ends; n: robots per environment;
        two: 2 in the dtype of `pos`; close_sq: collision_dist^2 in the dtype of `pos`.
    Fills:
        features `[V, 6]` (`local_features`' six terms), grad `[V, 2]` (`potential_gradient`),
        degree `[V]` (incoming edges), close_pairs `[B]` int64 (edges with j < i and s < close_sq).
    """
    zero = two - two
    features[:] = zero
    grad[:] = zero
    degree[:] = zero
    close_pairs[:] = 0
    for e in range(src.size):
        i, j = dst[e], src[e]
        dx, dy = pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1]
        s = dx * dx + dy * dy
        ss = s * s
        inv4x, inv4y, inv2x, inv2y = dx / ss, dy / ss, dx / s, dy / s
        features[i, 0] += vel[i, 0] - vel[j, 0]
        features[i, 3] += vel[i, 1] - vel[j, 1]
        if s > zero:
            features[i, 1] += inv4x
            features[i, 2] += inv2x
            features[i, 4] += inv4y
            features[i, 5] += inv2y
        grad[i, 0] += -two * inv4x + two * inv2x
        grad[i, 1] += -two * inv4y + two * inv2y
        degree[i] += 1
        if j < i and s < close_sq:
            close_pairs[i // n] += 1
