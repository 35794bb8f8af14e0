"""Waypoint graphs of the coverage task: the free cells robots move between, 4-connected.

A waypoint is a free cell of an occupancy grid (`[H, W]` bool, True = occupied); robots move along
the motion edges between 4-adjacent waypoints. Node ids are row-major over the grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage, sparse
from scipy.sparse.csgraph import connected_components

from swarmgnn.core.errors import ConfigError
from swarmgnn.graphs.hops import adjacency, hops_from

DIRECTIONS = np.array([[-1, 0], [1, 0], [0, -1], [0, 1]], dtype=np.int64)
"""The motion directions in `(d_row, d_col)`, in the order of `WaypointGraph.neighbors`' columns."""


@dataclass(frozen=True, eq=False)
class WaypointGraph:
    """Waypoints of a grid and their 4-connected motion edges; the arrays are read-only views.

    World coordinates put the grid upright: cell `(row, col)` sits at `x = col * cell_size`,
    `y = (H - 1 - row) * cell_size`. The original loader's offsets and 90-degree rotation are not
    reproduced; only relative positions matter to the task.

    Attributes:
        cells: `[M, 2]` int64, `(row, col)` of each waypoint.
        pos: `[M, 2]` float64, `(x, y)` in metres.
        neighbors: `[M, 4]` int64, the id of the waypoint one step away in each direction of
            `DIRECTIONS` (row - 1, row + 1, col - 1, col + 1), -1 where there is none.
        cell_size: metres per cell.
        shape: `(H, W)` of the source grid.
    """

    cells: np.ndarray
    pos: np.ndarray
    neighbors: np.ndarray
    cell_size: float
    shape: tuple[int, int]

    def __post_init__(self) -> None:
        m = self.cells.shape[0]
        if self.cells.shape != (m, 2) or self.pos.shape != (m, 2) or self.neighbors.shape != (m, 4):
            raise ValueError(
                f"WaypointGraph: cells {self.cells.shape}, pos {self.pos.shape} and neighbors "
                f"{self.neighbors.shape} must be [M, 2], [M, 2], [M, 4]"
            )
        for name in ("cells", "pos", "neighbors"):
            view = getattr(self, name).view()
            view.flags.writeable = False
            object.__setattr__(self, name, view)

    @property
    def num_nodes(self) -> int:
        """M."""
        return int(self.cells.shape[0])

    def edges(self) -> np.ndarray:
        """Every motion edge, both directions: `[2, E]` int64, senders row 0, receivers row 1.

        Ordered by sender, then by direction.
        """
        senders = np.repeat(np.arange(self.num_nodes, dtype=np.int64), DIRECTIONS.shape[0])
        receivers = self.neighbors.reshape(-1)
        present = receivers >= 0
        return np.stack([senders[present], receivers[present]])

    def adjacency(self) -> sparse.csr_matrix:
        """`[M, M]` sparse 0/1 adjacency of the motion edges (symmetric)."""
        return adjacency(self.neighbors, np.ones(self.num_nodes, dtype=bool))

    def index_grid(self) -> np.ndarray:
        """`[H, W]` int64: the waypoint id of each cell, -1 where the cell is no waypoint."""
        index = np.full(self.shape, -1, dtype=np.int64)
        index[self.cells[:, 0], self.cells[:, 1]] = np.arange(self.num_nodes, dtype=np.int64)
        return index

    def subgraph(self, keep: np.ndarray) -> WaypointGraph:
        """The waypoints where `keep` (`[M]` bool) is True, re-indexed in their order; edges to dropped ones go."""
        keep = np.asarray(keep)
        if keep.dtype != bool or keep.shape != (self.num_nodes,):
            raise ValueError(
                f"subgraph: keep must be a bool array of shape ({self.num_nodes},), got {keep.dtype} {keep.shape}"
            )
        new_id = np.full(self.num_nodes, -1, dtype=np.int64)
        new_id[keep] = np.arange(int(keep.sum()), dtype=np.int64)
        old = self.neighbors[keep]
        neighbors = np.where(old >= 0, new_id[old], -1)
        return WaypointGraph(
            cells=self.cells[keep].copy(),
            pos=self.pos[keep].copy(),
            neighbors=neighbors,
            cell_size=self.cell_size,
            shape=self.shape,
        )

    def components(self) -> np.ndarray:
        """`[M]` int64: the 4-connected component of each waypoint (scipy's labels)."""
        if self.num_nodes == 0:
            return np.zeros(0, dtype=np.int64)
        _, labels = connected_components(self.adjacency(), directed=False)
        return labels.astype(np.int64)

    def largest_component(self) -> WaypointGraph:
        """The largest 4-connected component; among equally large ones, the one holding the lowest node id."""
        if self.num_nodes == 0:
            return self
        labels = self.components()
        count = labels.max() + 1
        sizes = np.bincount(labels, minlength=count)
        first = np.full(count, self.num_nodes, dtype=np.int64)
        np.minimum.at(first, labels, np.arange(self.num_nodes, dtype=np.int64))
        largest = np.flatnonzero(sizes == sizes.max())
        chosen = largest[np.argmin(first[largest])]
        if sizes[chosen] == self.num_nodes:
            return self
        return self.subgraph(labels == chosen)


def waypoint_graph(grid: np.ndarray, cell_size: float, perimeter: int | None) -> WaypointGraph:
    """Waypoints of a grid: free cells near obstacles (or all free cells), then the largest component.

    A free cell is a waypoint when the Euclidean distance, in cells, from its centre to the centre of the
    nearest occupied cell is <= `perimeter` (`scipy.ndimage.distance_transform_edt`; cells outside the
    grid count as free). With `perimeter` None every free cell is a waypoint. Of these, the largest
    4-connected component is kept (ties: the one with the lowest node id). On `grid_slice10` this gives
    1,266 waypoints for perimeter 2 (1,714 before the component step, 58 components) and 5,659 for
    perimeter 12 (5,855 before, 54 components).

    Args:
        grid: `[H, W]` bool, True = occupied.
        cell_size: metres per cell (> 0).
        perimeter: the distance bound in cells (>= 0; 0 selects nothing), or None.
    Returns:
        The `WaypointGraph`, nodes row-major over the grid.
    Raises:
        ValueError: for a grid that is not 2-D bool, or a bad `cell_size` / `perimeter`.
        ConfigError: field `task.options.perimeter`, when no free cell lies within `perimeter` of an obstacle;
            `task.options.map`, when `perimeter` is None and the grid has no free cell.
    """
    grid = np.asarray(grid)
    if grid.ndim != 2 or grid.dtype != bool:
        raise ValueError(f"waypoint_graph: grid must be a 2-D bool array, got {grid.dtype} {grid.shape}")
    if not cell_size > 0:
        raise ValueError(f"waypoint_graph: cell_size must be > 0, got {cell_size}")
    if perimeter is not None and perimeter < 0:
        raise ValueError(f"waypoint_graph: perimeter must be >= 0 or None, got {perimeter}")
    free = ~grid
    if perimeter is None:
        mask = free
    elif grid.any():
        mask = free & (ndimage.distance_transform_edt(free) <= perimeter)
    else:
        mask = np.zeros_like(free)
    if not mask.any():
        if perimeter is None:
            raise ConfigError("task.options.map", "the map has no free cell")
        raise ConfigError("task.options.perimeter", f"no free cell lies within {perimeter} cells of an obstacle")
    return _graph_of_mask(mask, float(cell_size)).largest_component()


def lattice_graph(height: int, width: int, cell_size: float) -> WaypointGraph:
    """The full `height x width` lattice: every cell of an empty grid is a waypoint."""
    return waypoint_graph(np.zeros((height, width), dtype=bool), cell_size, None)


def _graph_of_mask(mask: np.ndarray, cell_size: float) -> WaypointGraph:
    """Every True cell of `mask` `[H, W]` is a waypoint (row-major ids); 4-adjacent ones are joined."""
    height, width = mask.shape
    rows, cols = np.nonzero(mask)
    cells = np.stack([rows, cols], axis=1).astype(np.int64)
    index = np.full((height, width), -1, dtype=np.int64)
    index[rows, cols] = np.arange(cells.shape[0], dtype=np.int64)
    target = cells[:, None, :] + DIRECTIONS[None, :, :]
    inside = (target[..., 0] >= 0) & (target[..., 0] < height) & (target[..., 1] >= 0) & (target[..., 1] < width)
    row = np.clip(target[..., 0], 0, height - 1)
    col = np.clip(target[..., 1], 0, width - 1)
    neighbors = np.where(inside, index[row, col], -1)
    pos = np.stack([cols * cell_size, (height - 1 - rows) * cell_size], axis=1).astype(np.float64)
    return WaypointGraph(cells=cells, pos=pos, neighbors=neighbors, cell_size=cell_size, shape=(height, width))


def sample_window(
    graph: WaypointGraph,
    rng: np.random.Generator,
    fraction: float = 1 / 3,
    min_nodes: int = 200,
    max_tries: int = 1000,
) -> WaypointGraph:
    """A random window of the map: the largest component of the waypoints inside a random box.

    The box is axis-aligned in cell coordinates; along each axis its side is `fraction` of the range
    (max - min) of the waypoints' cells, and its start is uniform so the box lies within that range
    (bounds inclusive). A window with fewer than `min_nodes` nodes is drawn again. With `fraction` 1
    the box is the whole range: the result is `graph.largest_component()` and `rng` is not used.

    Args:
        graph: the map's waypoint graph.
        rng: draws the box positions (two uniforms per try).
        fraction: the box side over the range, in (0, 1].
        min_nodes: the least number of nodes a window may have (>= 1).
        max_tries: boxes drawn before giving up (>= 1).
    Returns:
        The window's `WaypointGraph` (connected, >= `min_nodes` nodes).
    Raises:
        ValueError: for `fraction`, `min_nodes` or `max_tries` out of range.
        ConfigError: field `task.options.min_window_nodes`, when no try reaches `min_nodes`.
    """
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"sample_window: fraction must be in (0, 1], got {fraction}")
    if min_nodes < 1 or max_tries < 1:
        raise ValueError(f"sample_window: min_nodes and max_tries must be >= 1, got {min_nodes}, {max_tries}")
    if fraction == 1.0:
        whole = graph.largest_component()
        if whole.num_nodes < min_nodes:
            raise ConfigError("task.options.min_window_nodes", _no_window(min_nodes, 1, fraction))
        return whole
    if graph.num_nodes == 0:
        raise ConfigError("task.options.min_window_nodes", _no_window(min_nodes, 1, fraction))
    cells = graph.cells.astype(np.float64)
    low = cells.min(axis=0)
    span = cells.max(axis=0) - low
    side = fraction * span
    for _ in range(max_tries):
        start = low + rng.uniform(0.0, 1.0, size=2) * (span - side)
        inside = np.all((cells >= start) & (cells <= start + side), axis=1)
        if inside.sum() < min_nodes:
            continue
        window = graph.subgraph(inside).largest_component()
        if window.num_nodes >= min_nodes:
            return window
    raise ConfigError("task.options.min_window_nodes", _no_window(min_nodes, max_tries, fraction))


def _no_window(min_nodes: int, tries: int, fraction: float) -> str:
    return (
        f"no window of the map has {min_nodes} connected waypoints ({tries} boxes tried, each "
        f"{fraction:.3g} of the map's extent per axis); lower min_window_nodes or enlarge the window"
    )


def hop_distances(graph: WaypointGraph, sources: np.ndarray) -> np.ndarray:
    """Hop counts along motion edges from each source to every waypoint.

    Args:
        graph: the waypoint graph (M nodes).
        sources: `[S]` int node ids.
    Returns:
        `[S, M]` int64, -1 where unreachable.
    """
    sources = np.atleast_1d(np.asarray(sources, dtype=np.int64))
    if sources.ndim != 1 or (sources.size and (sources.min() < 0 or sources.max() >= graph.num_nodes)):
        raise ValueError(f"hop_distances: sources must be a 1-D array of ids in [0, {graph.num_nodes})")
    if sources.size == 0 or graph.num_nodes == 0:
        return np.zeros((sources.size, graph.num_nodes), dtype=np.int64)
    dist = hops_from(graph.adjacency(), sources)
    return np.where(np.isfinite(dist), dist, -1).astype(np.int64)
