"""Property-based tests: every radius backend and every kNN method against a numpy all-pairs
reference on random layouts (B, N, D in {1, 2, 3}, float32 and float64, coincident points,
points on a lattice at exactly the radius, far outliers, huge coordinates), with and without
self-loops and the `max_neighbours` cap. Each result must equal the reference exactly: the same
edges in the same order (by target, then source)."""

from __future__ import annotations

import math

import numpy as np
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from swarmgnn.graphs import knn_edges, radius_edges_with_stats
from swarmgnn.graphs.knn import KNN_METHODS, knn_cells
from swarmgnn.graphs.nearest import nearest_per_target
from swarmgnn.graphs.radius import RADIUS_METHODS
from swarmgnn.graphs.radius_cells import torch_cell_pairs
from swarmgnn.graphs.radius_compiled import compiled_pairs
from swarmgnn.graphs.radius_dense import dense_pairs

# Deterministic (the same examples on every run) and without a local example database.
PROPERTIES = settings(
    deadline=None,
    database=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


def coordinates(width: int) -> st.SearchStrategy[float]:
    """Floats in [-4, 4]: any, ones with a full 24-bit mantissa (their squares round, also in
    float32), and multiples of 1/2 (coincident points, pairs at exactly a lattice radius)."""
    return st.one_of(
        st.floats(-4.0, 4.0, width=width),
        st.integers(-(2**23), 2**23).map(lambda k: k * 2.0**-21),
        st.integers(-8, 8).map(lambda k: 0.5 * k),
    )


@st.composite
def layouts(
    draw: st.DrawFn,
    max_n: int = 24,
    dims: tuple[int, ...] = (1, 2, 3),
    dtypes: tuple[type, ...] = (np.float32, np.float64),
) -> torch.Tensor:
    """`[B, N, D]` positions, B in 1..3, N in 0..max_n, D in `dims`, a dtype of `dtypes`; in a
    quarter of the layouts a coordinate or two are far out (sparse cells) or huge (squeezed cell
    keys)."""
    b = draw(st.integers(1, 3))
    n = draw(st.integers(0, max_n))
    d = draw(st.sampled_from(dims))
    dtype = draw(st.sampled_from(dtypes))
    pos = draw(arrays(dtype, (b, n, d), elements=coordinates(32 if dtype == np.float32 else 64)))
    if n and draw(st.integers(0, 3)) == 0:
        for _ in range(draw(st.integers(1, 2))):
            at = (draw(st.integers(0, b - 1)), draw(st.integers(0, n - 1)), draw(st.integers(0, d - 1)))
            pos[at] = draw(st.sampled_from([-3000.0, 3000.0, 1e12]))
    return torch.from_numpy(pos)


radii = st.one_of(st.floats(1e-3, 12.0), st.integers(1, 6).map(lambda k: 0.5 * k))
caps = st.one_of(st.none(), st.integers(1, 5))


def draw_radius(data: st.DataObject, pos: torch.Tensor) -> float:
    """A radius from `radii`, or the distance of a random pair of one environment, give or take
    an ulp: the rounding of that pair's squared distance then decides whether it is an edge."""
    b, n, _ = pos.shape
    if n >= 2 and data.draw(st.booleans()):
        e, i, j = data.draw(st.integers(0, b - 1)), data.draw(st.integers(0, n - 1)), data.draw(st.integers(0, n - 1))
        r = math.sqrt(float(sq_dists(pos.numpy())[e, i, j]))
        if r > 0:
            return float(np.nextafter(r, data.draw(st.sampled_from([0.0, r, math.inf]))))
    return data.draw(radii)


def sq_dists(pos: np.ndarray) -> np.ndarray:
    """`[B, N, N]`, entry [b, i, j] = |p_j - p_i|^2 in the dtype of `pos`, coordinates summed in
    order, each product and sum rounded on its own."""
    diff = pos[:, None, :, :] - pos[:, :, None, :]
    d2 = diff[..., 0] * diff[..., 0]
    for k in range(1, pos.shape[-1]):
        d2 = d2 + diff[..., k] * diff[..., k]
    return d2


def brute_radius(pos: torch.Tensor, radius: float, loop: bool, cap: int | None) -> tuple[torch.Tensor, int]:
    """`(edge_index [2, E], dropped)` from all pairs, with a Python loop over targets for the cap."""
    p = pos.numpy()
    b, n, _ = p.shape
    d2 = sq_dists(p)
    close = d2 <= p.dtype.type(radius * radius)
    if not loop:
        close[:, np.arange(n), np.arange(n)] = False
    env, i, j = np.nonzero(close)  # lexicographic: sorted by (target, source)
    dst, src = env * n + i, env * n + j
    dropped = 0
    if cap is not None:
        keep = np.zeros(dst.size, bool)
        for t in np.unique(dst):
            rows = np.flatnonzero(dst == t)
            dist = d2[env[rows], i[rows], j[rows]]
            nearest = rows[np.lexsort((src[rows], dist))[:cap]]  # by distance, then source id
            keep[nearest] = True
        dropped = int(dst.size - keep.sum())
        src, dst = src[keep], dst[keep]
    return torch.from_numpy(np.stack([src, dst]).astype(np.int64)), dropped


def brute_knn(pos: torch.Tensor, k: int, loop: bool) -> torch.Tensor:
    """`edge_index [2, B N k']` from all pairs, k' = min(k, N - 1) (N with `loop`)."""
    p = pos.numpy()
    b, n, _ = p.shape
    kk = min(k, n if loop else n - 1)
    src, dst = [], []
    d2 = sq_dists(p)
    for e in range(b):
        for i in range(n):
            cand = np.array([j for j in range(n) if loop or j != i], dtype=np.int64)
            nearest = cand[np.lexsort((cand, d2[e, i, cand]))[:kk]] if kk > 0 else cand[:0]
            src.extend(e * n + np.sort(nearest))
            dst.extend([e * n + i] * len(nearest))
    return torch.tensor([src, dst], dtype=torch.int64).view(2, -1)


def torch_only(backend, pos: torch.Tensor, radius: float, loop: bool, cap: int | None) -> tuple[torch.Tensor, int]:
    """A vectorized backend and the cap with numpy off: all torch, as on other devices."""
    edge_index, d2 = backend(pos, radius, loop=loop, want_d2=cap is not None, use_numpy=False)
    if cap is None:
        return edge_index, 0
    keep = nearest_per_target(edge_index[1], edge_index[0], d2, cap, pos.shape[0] * pos.shape[1], use_numpy=False)
    return edge_index[:, keep], int(keep.numel() - keep.sum())


def assert_same(got: tuple[torch.Tensor, int], want: tuple[torch.Tensor, int], name: str) -> None:
    edges, dropped = got
    assert edges.dtype == torch.long and edges.shape[0] == 2, name
    assert torch.equal(edges, want[0]), f"{name}: edges differ from the brute-force reference"
    assert dropped == want[1], f"{name}: dropped {dropped}, reference {want[1]}"


@settings(PROPERTIES, max_examples=120)
@given(data=st.data(), pos=layouts(), loop=st.booleans(), cap=caps)
def test_radius_backends_equal_brute_force(data, pos, loop, cap):
    radius = draw_radius(data, pos)
    want = brute_radius(pos, radius, loop, cap)
    for method in RADIUS_METHODS:
        got = radius_edges_with_stats(pos, radius, loop=loop, max_neighbours=cap, method=method)
        assert_same(got, want, method)
    assert_same(torch_only(dense_pairs, pos, radius, loop, cap), want, "dense, torch only")
    assert_same(torch_only(torch_cell_pairs, pos, radius, loop, cap), want, "cells_torch, torch only")


# The parallel kernels are compiled per D and dtype (about 10 s each the first time); these are
# the variants the thread tests of test_graph_engine.py compile as well.
_PARALLEL_VARIANTS = st.sampled_from([(1, np.float32), (2, np.float32), (3, np.float64)])


@settings(PROPERTIES, max_examples=40)
@given(data=st.data(), loop=st.booleans())
def test_compiled_parallel_steps_equal_brute_force(data, loop):
    """The parallel build (blocks of cell order on two threads), forced on small inputs."""
    d, dtype = data.draw(_PARALLEL_VARIANTS)
    pos = data.draw(layouts(max_n=60, dims=(d,), dtypes=(dtype,)))
    radius = draw_radius(data, pos)
    want = brute_radius(pos, radius, loop, None)
    threads = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        got, _ = compiled_pairs(pos, radius, loop=loop, want_d2=False, parallel_min_nodes=1)
    finally:
        torch.set_num_threads(threads)
    assert_same((got, 0), want, "cells_compiled, parallel")


@settings(PROPERTIES, max_examples=100)
@given(pos=layouts(), k=st.integers(1, 6), loop=st.booleans())
def test_knn_methods_equal_brute_force(pos, k, loop):
    want = brute_knn(pos, k, loop)
    for method in KNN_METHODS:
        assert_same((knn_edges(pos, k, loop=loop, method=method), 0), (want, 0), f"knn {method}")
    b, n, _ = pos.shape
    kk = min(k, n if loop else n - 1)
    if kk > 0:
        assert_same((knn_cells(pos, kk, loop=loop, use_numpy=False), 0), (want, 0), "knn cells, torch only")
