"""The graph engine: radius (dense and cell list), kNN, full edges, edge features, masks, against
brute-force Python references on random and adversarial layouts."""

import itertools
import os
import subprocess
import sys
import threading
import warnings

import pytest
import torch

from swarmgnn.core.errors import ConfigError
from swarmgnn.graphs import (
    EntityGraphBuilder,
    build_graph,
    drop_edges,
    drop_graph_edges,
    edge_features,
    full_edges,
    knn_edges,
    mask_edges,
    mask_graph_edges,
    radius_edges,
    radius_edges_with_stats,
)
from swarmgnn.graphs.entity import _sensing_pairs
from swarmgnn.graphs.knn import knn_cells
from swarmgnn.graphs.nearest import nearest_per_target
from swarmgnn.graphs.pairs import radius_pairs
from swarmgnn.graphs.radius import RADIUS_METHODS
from swarmgnn.graphs.radius_cells import torch_cell_pairs
from swarmgnn.graphs.radius_compiled import compiled_pairs
from swarmgnn.graphs.radius_dense import dense_pairs


def _sq(pos, e, i, j):
    return sum((float(pos[e, j, c]) - float(pos[e, i, c])) ** 2 for c in range(pos.shape[-1]))


def brute_radius(pos, radius, loop=False):
    """{(src, dst)} global ids, with a Python loop over environments and pairs (float64)."""
    b, n, _ = pos.shape
    return {
        (e * n + j, e * n + i)
        for e in range(b)
        for i in range(n)
        for j in range(n)
        if (loop or i != j) and _sq(pos, e, i, j) <= radius * radius
    }


def brute_knn(pos, k, loop=False):
    b, n, _ = pos.shape
    edges = set()
    for e in range(b):
        for i in range(n):
            cand = sorted((_sq(pos, e, i, j), j) for j in range(n) if loop or j != i)
            edges |= {(e * n + j, e * n + i) for _, j in cand[:k]}
    return edges


def as_set(edge_index):
    pairs = list(map(tuple, edge_index.t().tolist()))
    assert len(pairs) == len(set(pairs)), "duplicate edges"
    return set(pairs)


def assert_sorted(edge_index):
    key = edge_index[1] * (int(edge_index.max()) + 1 if edge_index.numel() else 1) + edge_index[0]
    assert torch.equal(key, key.sort().values), "edges must be sorted by target, then source"


def vectorized_cells(pos, radius, **kwargs):
    """The cell list without the compiled kernel (the code other devices run)."""
    return radius_edges(pos, radius, method="cells_torch", **kwargs)


def torch_only_radius(pos, radius, *, loop=False, max_neighbours=None, dense=False):
    """Radius edges with neither the compiled kernel nor numpy: all torch, as on other devices."""
    backend = dense_pairs if dense else torch_cell_pairs
    edge_index, d2 = backend(pos, radius, loop=loop, want_d2=max_neighbours is not None, use_numpy=False)
    if max_neighbours is not None:
        v = pos.shape[0] * pos.shape[1]
        keep = nearest_per_target(edge_index[1], edge_index[0], d2, max_neighbours, v, use_numpy=False)
        edge_index = edge_index[:, keep]
    return edge_index


def check_radius(pos, radius, loop=False):
    expected = brute_radius(pos, radius, loop)
    results = [radius_edges(pos, radius, loop=loop, method=m) for m in RADIUS_METHODS]
    results.append(torch_only_radius(pos, radius, loop=loop))
    results.append(torch_only_radius(pos, radius, loop=loop, dense=True))
    for edge_index in results:
        assert edge_index.dtype == torch.long and edge_index.shape[0] == 2
        assert as_set(edge_index) == expected
        assert_sorted(edge_index)
    for other in results[1:]:
        assert torch.equal(results[0], other)  # same order too
    return expected


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("b,n", [(1, 60), (3, 25), (5, 1)])
@pytest.mark.parametrize("loop", [False, True])
def test_radius_matches_brute_force_on_random_layouts(dim, b, n, loop):
    g = torch.Generator().manual_seed(dim * 100 + b * 10 + n)
    pos = torch.rand(b, n, dim, generator=g) * 3.0 - 1.0
    edges = check_radius(pos, 0.6, loop)
    if n > 1:
        assert len(edges) > b * n * loop  # the layout does have neighbours


@pytest.mark.slow
def test_radius_adversarial_layouts():
    g = torch.Generator().manual_seed(0)
    # All robots in one cell.
    check_radius(torch.rand(2, 30, 2, generator=g) * 0.01, 0.5)
    # Exactly on cell borders: a lattice of step r, so neighbours sit at distance exactly r.
    lattice = torch.tensor(list(itertools.product(range(5), range(4))), dtype=torch.float32) * 0.5
    edges = check_radius(lattice.unsqueeze(0), 0.5)
    assert len(edges) == 2 * (4 * 4 + 5 * 3)  # the lattice's horizontal and vertical links
    cube = torch.tensor(list(itertools.product(range(3), repeat=3)), dtype=torch.float32) * 0.25
    check_radius(cube.expand(2, -1, -1).contiguous(), 0.25)
    # Pairs exactly r apart at every offset against the cell borders (all values exact in float32).
    fine = torch.tensor([0.5 * m - k * 2.0**-14 for m in (1, 2, 3) for k in range(32)])  # just below borders
    a = torch.cat([torch.arange(0, 96, dtype=torch.float32) / 128, fine])  # and 0 .. 1.5 r in steps of r / 64
    rows = torch.arange(a.numel(), dtype=torch.float32) * 10.0
    pairs = torch.stack([torch.stack([a, rows], 1), torch.stack([a + 0.5, rows], 1)], 1).reshape(1, -1, 2)
    assert len(check_radius(pairs, 0.5)) == 2 * a.numel()
    # Radius larger than the arena: everyone talks to everyone.
    assert len(check_radius(torch.rand(3, 9, 2, generator=g), 10.0)) == 3 * 9 * 8
    # Duplicate positions: distance 0 is within any radius.
    dup = torch.tensor([[[1.0, 1.0], [1.0, 1.0], [1.0, 1.0], [3.0, 3.0]]])
    assert check_radius(dup, 0.1) == {(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)}
    # Empty result, and nodes far apart (sparse occupancy: binary search instead of a table).
    assert check_radius(torch.rand(2, 20, 3, generator=g), 1e-4) == set()
    far = torch.tensor([[[0.0, 0.0], [0.3, 0.0], [5000.0, 0.0], [5000.0, 0.2]]])
    assert check_radius(far, 0.5) == {(0, 1), (1, 0), (2, 3), (3, 2)}
    # Cell keys that would overflow int64: coordinates are compressed, result unchanged.
    huge = torch.tensor([[[0.0, 0.0, 0.0], [1e12, 1e12, 1e12], [1e12, 1e12, 1e12 + 0.5], [3e12, 0.0, 7e11]]])
    assert check_radius(huge.double(), 1.0) == {(1, 2), (2, 1)}


def test_torch_only_paths_give_the_same_edges():
    """The compiled cell list and numpy shortcuts on the CPU and the pure-torch code (used on
    other devices) agree."""
    g = torch.Generator().manual_seed(7)
    pos = torch.rand(3, 80, 2, generator=g) * 4.0
    pos[1, :20] = 0.5  # duplicates
    pos3 = torch.rand(2, 50, 3, generator=g)
    cases = [  # (compiled or numpy-accelerated, pure torch)
        (radius_edges(pos, 0.5, method="cells_compiled"), torch_only_radius(pos, 0.5)),
        (radius_edges(pos, 0.5, method="cells_torch"), torch_only_radius(pos, 0.5)),
        (radius_edges(pos, 0.5, method="dense", loop=True), torch_only_radius(pos, 0.5, loop=True, dense=True)),
        (
            radius_edges_with_stats(pos, 0.5, max_neighbours=2, method="cells")[0],
            torch_only_radius(pos, 0.5, max_neighbours=2),
        ),
        (radius_edges(pos3, 0.3, method="cells"), torch_only_radius(pos3, 0.3)),
        (knn_edges(pos, 3, method="cells"), knn_cells(pos, 3, loop=False, use_numpy=False)),
        (knn_edges(pos3, 4, method="dense"), knn_cells(pos3, 4, loop=False, use_numpy=False)),
    ]
    for fast, plain in cases:
        assert torch.equal(fast, plain)
    assert as_set(cases[0][0]) == brute_radius(pos, 0.5)
    # float64 positions take the two-sort path of the max_neighbours cap.
    capped64 = radius_edges_with_stats(pos.double(), 0.5, max_neighbours=2, method="cells")[0]
    assert torch.equal(capped64, cases[3][0])
    assert torch.equal(torch_only_radius(pos.double(), 0.5, max_neighbours=2), cases[3][0])


def test_cells_falls_back_to_torch_where_the_compiled_list_cannot_run():
    """The "cells" method takes any dtype and D (vectorized where numba cannot), "cells_compiled"
    says why it cannot run, and kNN has no such method."""
    g = torch.Generator().manual_seed(8)
    for pos in (torch.rand(2, 40, 4, generator=g), (torch.rand(2, 40, 2, generator=g) * 3).to(torch.bfloat16)):
        dense = radius_edges(pos, 0.6, method="dense")
        assert dense.shape[1] > 0
        assert torch.equal(radius_edges(pos, 0.6, method="cells"), dense)
        assert torch.equal(radius_edges(pos, 0.6, method="cells_torch"), dense)
        with pytest.raises(ConfigError, match="cells_compiled"):
            radius_edges(pos, 0.6, method="cells_compiled")
    with pytest.raises(ConfigError, match="method"):
        knn_edges(torch.rand(1, 5, 2), 2, method="cells_torch")


def test_radius_large_random_cells_equal_dense():
    pos = torch.rand(2, 700, 2, generator=torch.Generator().manual_seed(3)) * 12.0
    dense = radius_edges(pos, 0.5, method="dense")
    cells = radius_edges(pos, 0.5, method="cells")
    assert torch.equal(dense, cells) and dense.shape[1] > 1000


@pytest.mark.parametrize("dim,loop,far", [(2, False, False), (3, True, False), (1, False, False), (2, True, True)])
def test_compiled_cell_list_on_threads_equals_dense(dim, loop, far):
    """The compiled search split over threads (blocks of cell order run in parallel) gives the
    one-thread result, which is dense's; clustered robots make the blocks unequal, and a far
    cluster makes occupancy sparse (cells found by binary search)."""
    g = torch.Generator().manual_seed(dim)
    pos = torch.rand(2, 1500, dim, generator=g) * 6.0
    pos[0, :400] *= 0.05  # a crowded corner
    if far:
        pos[1, :700] += 1e4
    pos = pos.double() if dim == 3 else pos
    dense = radius_edges(pos, 0.4, method="dense", loop=loop)
    threads = torch.get_num_threads()
    try:
        for n_threads in (1, 2):
            torch.set_num_threads(n_threads)
            parallel, _ = compiled_pairs(pos, 0.4, loop=loop, want_d2=False, parallel_min_nodes=1)
            assert torch.equal(parallel, dense)
    finally:
        torch.set_num_threads(threads)
    assert dense.shape[1] > 2 * 3000


def test_compiled_cell_list_reuses_its_workspace_safely():
    """Scratch arrays are kept between calls: a small call after a large one (stale entries
    beyond its sizes), another dtype and D, and two Python threads at once all stay exact."""
    g = torch.Generator().manual_seed(11)
    layouts = [
        (torch.rand(1, 6000, 2, generator=g) * 25.0, 0.5),
        (torch.rand(3, 40, 2, generator=g) * 2.0, 0.5),
        (torch.rand(2, 300, 3, generator=g).double() * 2.0, 0.3),
        (torch.rand(1, 5000, 2, generator=g) * 0.5, 0.02),  # denser than the first
    ]
    expected = [radius_edges(p, r, method="dense") for p, r in layouts]
    for (p, r), want in zip(layouts, expected, strict=True):
        assert torch.equal(radius_edges(p, r, method="cells"), want)
    results: dict[int, list[torch.Tensor]] = {}

    def build(worker: int) -> None:
        results[worker] = [radius_edges(p, r, method="cells") for p, r in layouts * 3]

    threads = [threading.Thread(target=build, args=(w,)) for w in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for got in results.values():
        assert all(torch.equal(a, b) for a, b in zip(got, expected * 3, strict=True))


def test_compiled_cell_list_large_result_equals_vectorized():
    """Results from 4 MiB on come in a mapping of their own (2 MiB pages): still an ordinary,
    contiguous, writable tensor with the vectorized cell list's edges."""
    n = 50_000
    pos = torch.rand(1, n, 2, generator=torch.Generator().manual_seed(5)) * (n * 3.1416 / 6) ** 0.5
    edges = radius_edges(pos, 1.0, method="cells")
    assert edges.shape[1] * 16 >= 4 * 1024**2 and edges.is_contiguous() and edges.dtype == torch.long
    assert torch.equal(edges, vectorized_cells(pos, 1.0))
    edges[0, 0] = -1  # writable
    del edges


@pytest.mark.slow
def test_compiled_cell_list_keeps_torchs_thread_count():
    """numba's OpenMP pool shares torch's runtime; starting it (a fresh process, so it starts
    here) sets the runtime to NUMBA_NUM_THREADS, and torch's own setting must come back."""
    code = (
        "import torch\n"
        "from swarmgnn.graphs import radius_edges\n"
        "torch.set_num_threads(2)\n"
        "torch.get_num_threads()\n"
        "radius_edges(torch.rand(1, 5000, 2) * 40, 1.0, method='cells')\n"
        "print(torch.get_num_threads())\n"
    )
    env = {**os.environ, "NUMBA_NUM_THREADS": "3"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    assert out.stdout.strip() == "2"


@pytest.mark.slow
def test_compiled_cell_list_on_one_thread_works_in_a_forked_child():
    """After the parent ran the parallel build, a forked child on one thread (as torch needs
    there too) builds graphs: the one-thread build never touches OpenMP, whose pool would abort
    the child."""
    code = (
        "import os, torch\n"
        "from swarmgnn.graphs import radius_edges\n"
        "torch.set_num_threads(2)\n"
        "pos = torch.rand(1, 6000, 2) * 40\n"
        "parent = radius_edges(pos, 1.0, method='cells')\n"
        "pid = os.fork()\n"
        "if pid == 0:\n"
        "    torch.set_num_threads(1)\n"
        "    os._exit(0 if torch.equal(radius_edges(pos, 1.0, method='cells'), parent) else 3)\n"
        "print(os.waitpid(pid, 0)[1])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.strip() == "0"


def test_empty_and_single_node_inputs():
    assert radius_edges(torch.zeros(1, 1, 2), 1.0).shape == (2, 0)
    assert radius_edges(torch.zeros(1, 1, 2), 1.0, loop=True).tolist() == [[0], [0]]
    assert radius_edges(torch.zeros(0, 4, 2), 1.0, method="cells").shape == (2, 0)
    assert knn_edges(torch.zeros(2, 1, 2), 3).shape == (2, 0)
    assert full_edges(2, 1).shape == (2, 0)


def test_max_neighbours_keeps_nearest_and_is_not_silent():
    pos = torch.rand(2, 40, 2, generator=torch.Generator().manual_seed(4))
    full, dropped0 = radius_edges_with_stats(pos, 0.4)
    assert dropped0 == 0
    for method in ("dense", "cells"):
        capped, dropped = radius_edges_with_stats(pos, 0.4, max_neighbours=3, method=method)
        within = brute_radius(pos, 0.4)
        expected = {e for e in brute_knn(pos, 3) if e in within}
        assert as_set(capped) == expected
        assert dropped == full.shape[1] - capped.shape[1] > 0
        assert_sorted(capped)
        with pytest.warns(UserWarning, match="dropped"):
            radius_edges(pos, 0.4, max_neighbours=3, method=method)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        radius_edges(pos, 0.4, max_neighbours=1000)  # nothing dropped: no warning


@pytest.mark.parametrize("method", ["dense", "cells"])
@pytest.mark.parametrize("dim,loop", [(2, False), (3, False), (2, True)])
def test_knn_matches_brute_force(method, dim, loop):
    g = torch.Generator().manual_seed(dim)
    pos = torch.rand(3, 30, dim, generator=g)
    pos[0, :10] *= 0.01  # a tight clump next to sparse robots: several radius passes
    edge_index = knn_edges(pos, 4, loop=loop, method=method)
    assert edge_index.shape == (2, 3 * 30 * 4)
    assert as_set(edge_index) == brute_knn(pos, 4, loop)
    assert_sorted(edge_index)


def test_knn_ties_and_clipping():
    # Ties: three sources at the same distance from node 0; the lower ids win.
    pos = torch.tensor([[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [5.0, 5.0]]])
    for method in ("dense", "cells"):
        e = knn_edges(pos, 2, method=method)
        assert sorted(int(s) for s, d in e.t().tolist() if d == 0) == [1, 2]
    # k larger than the team: clipped to N - 1 (everyone else).
    small = torch.rand(2, 3, 2)
    assert as_set(knn_edges(small, 10)) == as_set(full_edges(2, 3))


def test_full_edges():
    e = full_edges(2, 3)
    assert e.shape == (2, 12)
    assert as_set(e) == {(j + 3 * b, i + 3 * b) for b in range(2) for i in range(3) for j in range(3) if i != j}
    assert_sorted(e)
    assert full_edges(2, 3, loop=True).shape == (2, 18)


def test_edge_features_hand_values():
    pos = torch.tensor([[0.0, 0.0], [3.0, 4.0]])
    vel = torch.tensor([[1.0, 1.0], [0.0, 2.0]])
    ei = torch.tensor([[1, 0], [0, 1]])
    f = edge_features(pos, ei)
    assert torch.allclose(f, torch.tensor([[3.0, 4.0, 5.0], [-3.0, -4.0, 5.0]]))
    fv = edge_features(pos, ei, vel)
    assert torch.allclose(fv[:, 3:], torch.tensor([[-1.0, 1.0], [1.0, -1.0]]))


def test_build_graph_layout_and_errors():
    g = torch.Generator().manual_seed(5)
    x, pos, vel = torch.randn(3, 6, 4, generator=g), torch.rand(3, 6, 3, generator=g), torch.randn(3, 6, 3)
    for topology, kw in (("full", {}), ("radius", {"radius": 0.5}), ("knn", {"k": 2})):
        graph = build_graph(x, pos, topology, vel=vel, **kw)
        assert graph.x.shape == (18, 4) and graph.pos.shape == (18, 3)
        assert graph.edge_attr.shape == (graph.num_edges, 7)
        assert graph.batch.tolist() == [b for b in range(3) for _ in range(6)]
        assert graph.node_type.tolist() == [0] * 18
        assert graph.agent_index.tolist() == [[b * 6 + i for i in range(6)] for b in range(3)]
        assert bool((graph.batch[graph.edge_index[0]] == graph.batch[graph.edge_index[1]]).all())
    assert build_graph(x, pos, "knn", k=2).num_edges == 3 * 6 * 2
    bad = [
        ({"topology": "grid"}, "topology"),
        ({"topology": "radius"}, "radius"),
        ({"topology": "radius", "radius": 0.0}, "radius"),
        ({"topology": "radius", "radius": -1.0}, "radius"),
        ({"topology": "radius", "radius": 1.0, "max_neighbours": 0}, "max_neighbours"),
        ({"topology": "knn", "k": 0}, "k"),
        ({"topology": "knn"}, "k"),
    ]
    for kwargs, field in bad:
        with pytest.raises(ConfigError) as err:
            build_graph(x, pos, **kwargs)
        assert err.value.field == field and "\n" not in str(err.value)
    with pytest.raises(ConfigError, match="method"):
        radius_edges(pos, 1.0, method="kdtree")
    with pytest.raises(ConfigError, match="pos"):
        radius_edges(torch.rand(6, 2), 1.0)


def test_masks():
    ei = full_edges(4, 30)  # 3480 edges
    attr = torch.arange(ei.shape[1], dtype=torch.float32).unsqueeze(1)
    assert torch.equal(drop_edges(ei, 0.0, edge_attr=attr)[0], ei)
    assert drop_edges(ei, 1.0)[0].shape == (2, 0)
    kept, kept_attr = drop_edges(ei, 0.3, torch.Generator().manual_seed(0), attr)
    rate = 1 - kept.shape[1] / ei.shape[1]
    assert abs(rate - 0.3) < 0.04
    assert torch.equal(ei[:, kept_attr.squeeze(1).long()], kept)  # features follow their edges
    again, _ = drop_edges(ei, 0.3, torch.Generator().manual_seed(0))
    assert torch.equal(kept, again)
    other, _ = drop_edges(ei, 0.3, torch.Generator().manual_seed(1))
    assert not torch.equal(kept, other)
    mask = torch.zeros(ei.shape[1], dtype=torch.bool)
    mask[::7] = True
    assert torch.equal(mask_edges(ei, mask)[0], ei[:, ::7])
    with pytest.raises(ConfigError):
        drop_edges(ei, 1.5)
    with pytest.raises(ConfigError):
        mask_edges(ei, mask[:-1])
    graph = build_graph(torch.zeros(2, 5, 1), torch.rand(2, 5, 2), "full")
    dropped = drop_graph_edges(graph, 0.5, torch.Generator().manual_seed(0))
    assert dropped.num_edges < graph.num_edges and dropped.edge_attr.shape[0] == dropped.num_edges
    assert dropped.x is graph.x and graph.num_edges == 40  # the original is unchanged
    only = mask_graph_edges(graph, graph.edge_index[1] == 0)
    assert only.edge_index[1].tolist() == [0] * 4


def test_entity_builder_knn_cap_and_large_sensing():
    g = torch.Generator().manual_seed(6)
    b, n, n_l = 2, 9, 3
    obs = {
        "agent_x": torch.randn(b, n, 2, generator=g),
        "agent_pos": torch.rand(b, n, 2, generator=g),
        "landmark_x": torch.randn(b, n_l, 1, generator=g),
        "landmark_pos": torch.rand(b, n_l, 2, generator=g),
    }
    per_env = n + n_l
    graph = EntityGraphBuilder(2, 1, topology="knn", k=3)(obs)
    robot_edges = {
        (s // per_env * n + s % per_env, d // per_env * n + d % per_env)
        for s, d in graph.edge_index.t().tolist()
        if s % per_env < n
    }
    assert robot_edges == brute_knn(obs["agent_pos"], 3)
    assert int((graph.edge_index[0] % per_env >= n).sum()) == b * n * n_l  # every landmark, every robot
    with pytest.warns(UserWarning, match="dropped"):
        EntityGraphBuilder(2, 1, topology="radius", comm_range=2.0, max_neighbours=2)(obs)
    with pytest.raises(ConfigError, match="task.k"):
        EntityGraphBuilder(2, topology="knn", k=0)
    # Many robots and landmarks: the cell-list sensing path equals the dense one.
    robots, marks = torch.rand(3, 400, 2, generator=g) * 8, torch.rand(3, 300, 2, generator=g) * 8
    got = torch.stack(_sensing_pairs(marks, robots, 0.4))
    want = torch.stack(radius_pairs(marks, robots, 0.4, exclude_diagonal=False))
    assert {tuple(c) for c in got.t().tolist()} == {tuple(c) for c in want.t().tolist()} and want.shape[1] > 100
