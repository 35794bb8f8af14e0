"""Coverage maps and waypoint graphs: loading, generators, the README's waypoint counts, windows."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from scipy import ndimage

from swarmgnn.core.errors import ConfigError
from swarmgnn.envs.coverage.maps import BUILTIN_MAPS, city_roads, load_map, random_obstacles
from swarmgnn.envs.coverage.waypoints import (
    WaypointGraph,
    hop_distances,
    lattice_graph,
    sample_window,
    waypoint_graph,
)


def small_grid() -> np.ndarray:
    """6 x 7: a vertical wall at rows 1-3 of column 1, and one occupied cell at (4, 5)."""
    grid = np.zeros((6, 7), dtype=bool)
    grid[1:4, 1] = True
    grid[4, 5] = True
    return grid


def edge_set(graph: WaypointGraph) -> set[tuple[int, int]]:
    """Motion edges as pairs of cells, by brute force over the cells."""
    cells = {tuple(c) for c in graph.cells.tolist()}
    return {
        (a, b)
        for a in cells
        for b in cells
        if abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1  # 4-adjacent
    }


@pytest.fixture(scope="module")
def slice10() -> WaypointGraph:
    grid, cell = load_map("grid_slice10")
    return waypoint_graph(grid, cell, 2)


def test_small_grid_perimeter_1_by_hand() -> None:
    # Within 1 cell: left of the wall (1..3, 0), right of it (1..3, 2), the wall's ends (0, 1), (4, 1),
    # and the four sides of (4, 5): components of 3, 3, and singles; the tie goes to the lowest id (1, 0).
    graph = waypoint_graph(small_grid(), 2.0, 1)
    np.testing.assert_array_equal(graph.cells, [[1, 0], [2, 0], [3, 0]])
    np.testing.assert_array_equal(graph.neighbors, [[-1, 1, -1, -1], [0, 2, -1, -1], [1, -1, -1, -1]])
    np.testing.assert_array_equal(graph.edges(), [[0, 1, 1, 2], [1, 0, 2, 1]])
    np.testing.assert_allclose(graph.pos, [[0.0, 8.0], [0.0, 6.0], [0.0, 4.0]])
    assert graph.num_nodes == 3 and graph.shape == (6, 7) and graph.cell_size == 2.0
    assert graph.cells.dtype == np.int64 and graph.neighbors.dtype == np.int64 and graph.pos.dtype == np.float64


def test_small_grid_all_free_cells_by_hand() -> None:
    graph = waypoint_graph(small_grid(), 1.0, None)
    assert graph.num_nodes == 6 * 7 - 4  # one component: the wall does not cut the grid
    # Row-major ids: row 0 is 0..6, row 1 is 7..12 ((1, 0) = 7, (1, 2) = 8), (2, 2) is 14.
    np.testing.assert_array_equal(graph.cells[[0, 7, 8]], [[0, 0], [1, 0], [1, 2]])
    np.testing.assert_array_equal(graph.neighbors[0], [-1, 7, -1, 1])  # (0, 0)
    np.testing.assert_array_equal(graph.neighbors[1], [-1, -1, 0, 2])  # (0, 1): the wall below
    np.testing.assert_array_equal(graph.neighbors[8], [2, 14, -1, 9])  # (1, 2): the wall to the left
    # 36 horizontal + 35 vertical adjacent pairs in 6 x 7, less 10 touching the wall and 4 touching (4, 5).
    edges = graph.edges()
    assert edges.shape == (2, 2 * 57)
    pairs = {(tuple(graph.cells[s]), tuple(graph.cells[r])) for s, r in edges.T.tolist()}
    assert len(pairs) == edges.shape[1] and pairs == edge_set(graph)
    assert np.all(edges[0][:-1] <= edges[0][1:])  # grouped by sender


def test_neighbors_follow_the_directions() -> None:
    graph = waypoint_graph(small_grid(), 1.0, None)
    has = graph.neighbors >= 0
    step = graph.cells[np.where(has, graph.neighbors, 0)] - graph.cells[:, None, :]
    expected = np.array([[-1, 0], [1, 0], [0, -1], [0, 1]])
    assert np.all(step[has] == np.broadcast_to(expected, step.shape)[has])


def test_readme_counts_on_grid_slice10() -> None:
    grid, cell = load_map("grid_slice10")
    assert grid.shape == (128, 110) and cell == 5.0
    free = ~grid
    distance = ndimage.distance_transform_edt(free)
    for perimeter, before, components, largest in ((2, 1714, 58, 1266), (12, 5855, 54, 5659)):
        mask = free & (distance <= perimeter)
        assert int(mask.sum()) == before
        assert ndimage.label(mask)[1] == components
        graph = waypoint_graph(grid, cell, perimeter)
        assert graph.num_nodes == largest
        assert np.unique(graph.components()).size == 1


def test_largest_component_of_two_pieces() -> None:
    grid = np.ones((5, 9), dtype=bool)
    grid[1, 1:3] = False  # a piece of 2 (ids 0, 1)
    grid[3, 4:8] = False  # a piece of 4 (ids 2..5)
    full = waypoint_graph(grid, 1.0, None)
    assert full.num_nodes == 4  # the component step already ran
    np.testing.assert_array_equal(full.cells, [[3, 4], [3, 5], [3, 6], [3, 7]])
    np.testing.assert_array_equal(full.neighbors, [[-1, -1, -1, 1], [-1, -1, 0, 2], [-1, -1, 1, 3], [-1, -1, 2, -1]])
    # Ties go to the component holding the lowest node id.
    grid[3, 6:8] = True
    tie = waypoint_graph(grid, 1.0, None)
    np.testing.assert_array_equal(tie.cells, [[1, 1], [1, 2]])


def test_subgraph_reindexes() -> None:
    graph = lattice_graph(2, 3, 1.0)  # ids 0 1 2 / 3 4 5
    sub = graph.subgraph(np.array([True, False, True, True, True, True]))
    np.testing.assert_array_equal(sub.cells, [[0, 0], [0, 2], [1, 0], [1, 1], [1, 2]])
    np.testing.assert_array_equal(
        sub.neighbors, [[-1, 2, -1, -1], [-1, 4, -1, -1], [0, -1, -1, 3], [-1, -1, 2, 4], [1, -1, 3, -1]]
    )
    np.testing.assert_allclose(sub.pos, graph.pos[[0, 2, 3, 4, 5]])
    assert sub.shape == (2, 3)
    assert sub.largest_component().num_nodes == 5
    with pytest.raises(ValueError, match="bool"):
        graph.subgraph(np.array([0, 1, 2]))


def test_graph_arrays_are_read_only() -> None:
    graph = lattice_graph(2, 2, 1.0)
    with pytest.raises(ValueError):
        graph.neighbors[0, 0] = 3


def test_lattice_graph_and_hop_distances() -> None:
    graph = lattice_graph(3, 4, 5.0)
    assert graph.num_nodes == 12 and graph.edges().shape == (2, 2 * (3 * 3 + 2 * 4))
    np.testing.assert_allclose(graph.pos[0], [0.0, 10.0])
    np.testing.assert_allclose(graph.pos[11], [15.0, 0.0])
    hops = hop_distances(graph, np.array([0, 11]))
    assert hops.dtype == np.int64 and hops.shape == (2, 12)
    expected = np.abs(graph.cells[:, 0] - graph.cells[[0, 11], None, 0]) + np.abs(
        graph.cells[:, 1] - graph.cells[[0, 11], None, 1]
    )
    np.testing.assert_array_equal(hops, expected)
    index = graph.index_grid()
    assert index.shape == (3, 4) and index[2, 3] == 11


def test_hop_distances_unreachable_is_minus_one() -> None:
    graph = lattice_graph(1, 4, 1.0).subgraph(np.array([True, True, False, True]))
    np.testing.assert_array_equal(hop_distances(graph, np.array([0])), [[0, 1, -1]])


def test_sample_window(slice10: WaypointGraph) -> None:
    first = sample_window(slice10, np.random.default_rng(3), min_nodes=150)
    again = sample_window(slice10, np.random.default_rng(3), min_nodes=150)
    np.testing.assert_array_equal(first.cells, again.cells)
    np.testing.assert_array_equal(first.neighbors, again.neighbors)
    rng = np.random.default_rng(7)
    span = slice10.cells.max(axis=0) - slice10.cells.min(axis=0)
    for _ in range(5):
        window = sample_window(slice10, rng, fraction=1 / 3, min_nodes=150)
        assert window.num_nodes >= 150
        assert np.unique(window.components()).size == 1
        extent = window.cells.max(axis=0) - window.cells.min(axis=0)
        assert np.all(extent <= span / 3 + 1e-9)  # inside one box of a third of the range
        index = slice10.index_grid()[window.cells[:, 0], window.cells[:, 1]]
        assert np.all(index >= 0)  # waypoints of the map
        assert np.all(window.pos == slice10.pos[index])
    whole = sample_window(slice10, np.random.default_rng(0), fraction=1.0)
    assert whole.num_nodes == slice10.num_nodes


def test_sample_window_too_many_nodes(slice10: WaypointGraph) -> None:
    with pytest.raises(ConfigError, match="no window of the map has") as info:
        sample_window(slice10, np.random.default_rng(0), min_nodes=1000, max_tries=50)
    assert info.value.field == "task.options.min_window_nodes"
    with pytest.raises(ConfigError):
        sample_window(slice10, np.random.default_rng(0), fraction=1.0, min_nodes=slice10.num_nodes + 1)


def test_load_builtins() -> None:
    for name, cell in BUILTIN_MAPS.items():
        grid, got = load_map(name)
        assert got == cell and grid.dtype == bool and grid.ndim == 2
    assert load_map("grid_slice5")[0].shape == (256, 221)


def test_load_npy_of_ints(tmp_path: Path) -> None:
    array = np.zeros((4, 5), dtype=np.int32)
    array[1, 2] = 1
    array[3, 0] = 255
    path = tmp_path / "ints.npy"
    np.save(path, array)
    grid, cell = load_map(str(path))
    assert cell is None and grid.dtype == bool
    np.testing.assert_array_equal(grid, array != 0)
    floats = tmp_path / "floats.npy"
    np.save(floats, array.clip(0, 1).astype(np.float32))
    np.testing.assert_array_equal(load_map(str(floats))[0], array != 0)


def test_load_images(tmp_path: Path) -> None:
    gray = np.full((5, 6), 255, dtype=np.uint8)
    gray[2, 3] = 0
    gray[4, 1] = 100  # dark
    gray[0, 0] = 200  # light
    iio.imwrite(tmp_path / "gray.png", gray)
    grid, cell = load_map(str(tmp_path / "gray.png"))
    assert cell is None
    np.testing.assert_array_equal(grid, gray < 128)
    rgba = np.full((5, 6, 4), 255, dtype=np.uint8)
    rgba[1, 1, :3] = [10, 20, 30]
    rgba[3, 4, :3] = [250, 0, 0]  # mean 83: dark
    rgba[..., 3] = 0  # alpha is ignored
    iio.imwrite(tmp_path / "rgba.png", rgba)
    grid, _ = load_map(str(tmp_path / "rgba.png"))
    expected = np.zeros((5, 6), dtype=bool)
    expected[1, 1] = expected[3, 4] = True
    np.testing.assert_array_equal(grid, expected)


def _save(tmp_path: Path, name: str, array: np.ndarray) -> str:
    path = tmp_path / name
    np.save(path, array)
    return str(path)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda d: str(d / "missing.npy"), "neither a builtin map"),
        (lambda d: "no_such_map", "neither a builtin map"),
        (lambda d: _save(d, "empty.npy", np.zeros((0, 5), dtype=bool)), "empty"),
        (lambda d: _save(d, "full.npy", np.ones((3, 4), dtype=bool)), "all cells occupied"),
        (lambda d: _save(d, "half.npy", np.full((3, 4), 0.5)), "other than 0 and 1"),
        (lambda d: _save(d, "nan.npy", np.array([[0.0, np.nan]])), "other than 0 and 1"),
        (lambda d: _save(d, "cube.npy", np.zeros((2, 3, 4), dtype=bool)), "3-D"),
        (lambda d: _save(d, "flat.npy", np.zeros(4, dtype=bool)), "1-D"),
        (lambda d: _save(d, "text.npy", np.array([["a", "b"]])), "dtype"),
        (lambda d: _save(d, "complex.npy", np.zeros((2, 2), dtype=complex)), "dtype"),
        (lambda d: _save(d, "object.npy", np.array([[None, 1]], dtype=object)), "cannot read"),
    ],
)
def test_load_map_refuses(tmp_path: Path, make, message: str) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        load_map(make(tmp_path))
    assert info.value.field == "task.options.map"
    assert "\n" not in str(info.value)


def test_load_map_refuses_broken_files(tmp_path: Path) -> None:
    for name in ("broken.npy", "broken.png"):
        (tmp_path / name).write_bytes(b"not a map at all")
        with pytest.raises(ConfigError, match="cannot read") as info:
            load_map(str(tmp_path / name))
        assert info.value.field == "task.options.map"
    (tmp_path / "map.txt").write_text("0 1\n")
    with pytest.raises(ConfigError, match="unknown suffix"):
        load_map(str(tmp_path / "map.txt"))
    black = np.zeros((4, 4), dtype=np.uint8)
    iio.imwrite(tmp_path / "black.png", black)
    with pytest.raises(ConfigError, match="all cells occupied"):
        load_map(str(tmp_path / "black.png"))


def test_random_obstacles() -> None:
    grid = random_obstacles(60, 80, 0.2, seed=1)
    assert grid.shape == (60, 80) and grid.dtype == bool
    assert 0.2 <= grid.mean() < 0.2 + (10 * 13) / (60 * 80) + 1e-9  # overshoot at most one rectangle
    assert not grid[0].any() and not grid[-1].any() and not grid[:, 0].any() and not grid[:, -1].any()
    np.testing.assert_array_equal(grid, random_obstacles(60, 80, 0.2, seed=1))
    assert not np.array_equal(grid, random_obstacles(60, 80, 0.2, seed=2))
    assert not random_obstacles(10, 10, 0.0, seed=0).any()
    with pytest.raises(ConfigError) as info:
        random_obstacles(3, 3, 0.5, seed=0)
    assert info.value.field == "task.options.obstacle_density"


def test_city_roads() -> None:
    grid = city_roads(100, 120, seed=4)
    assert grid.shape == (100, 120) and grid.dtype == bool
    assert 0.25 < grid.mean() < 0.7
    np.testing.assert_array_equal(grid, city_roads(100, 120, seed=4))
    assert not np.array_equal(grid, city_roads(100, 120, seed=5))
    assert ndimage.label(~grid)[1] == 1  # the roads are one network
    assert not grid[:3].any() and not grid[:, :3].any()  # a road along the border
    near = (~grid) & (ndimage.distance_transform_edt(~grid) <= 2)
    assert waypoint_graph(grid, 5.0, 2).num_nodes == near.sum()  # the waypoints near buildings stay connected
    assert not city_roads(5, 5, seed=0).any()  # too small for a block


def test_generated_size_is_checked() -> None:
    with pytest.raises(ConfigError) as info:
        city_roads(0, 5, seed=0)
    assert info.value.field == "task.options.map_size"


def test_no_waypoints_is_a_config_error() -> None:
    with pytest.raises(ConfigError) as info:
        waypoint_graph(np.zeros((4, 4), dtype=bool), 1.0, 2)  # no obstacle to be near
    assert info.value.field == "task.options.perimeter"
    with pytest.raises(ConfigError):
        waypoint_graph(small_grid(), 1.0, 0)
