"""The mean over each node's in-neighbours in one compiled pass over the edges (numba, CPU).

`delayed.neighbour_mean` calls `neighbour_mean_into` for CPU float32/float64 values; elsewhere
it gathers and scatters in torch. Both add each node's values in edge order starting from 0 (as
`index_add_` does) and divide by the degree once, so they give the same bits.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, boundscheck=False)
def neighbour_mean_into(values: np.ndarray, src: np.ndarray, dst: np.ndarray, out: np.ndarray) -> None:
    """Fills out `[V, C]` with the mean of `values [V, C]` over each node's in-neighbours
    (edges `src [E]` -> `dst [E]`, int64); zeros for nodes without incoming edges."""
    v, c = out.shape
    degree = np.zeros(v, np.int64)
    out[:] = 0
    for e in range(src.size):
        i, j = dst[e], src[e]
        degree[i] += 1
        for k in range(c):
            out[i, k] += values[j, k]
    for i in range(v):
        if degree[i] > 1:
            d = out.dtype.type(degree[i])
            for k in range(c):
                out[i, k] /= d
