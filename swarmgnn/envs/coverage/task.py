"""`coverage`: the registered task — its options, the map and window pool they describe, the env."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import torch

from swarmgnn.core.components import TaskConfig
from swarmgnn.core.config import setting
from swarmgnn.core.errors import ConfigError
from swarmgnn.envs.coverage.env import PLAN_TARGETS, CoverageEnv
from swarmgnn.envs.coverage.graph import WindowPool
from swarmgnn.envs.coverage.maps import city_roads, load_map, random_obstacles
from swarmgnn.envs.coverage.waypoints import WaypointGraph, lattice_graph, sample_window, waypoint_graph
from swarmgnn.envs.spec import refuse_entity_graph_settings

GENERATED_MAPS = ("random_obstacles", "city_roads", "lattice")


@dataclass
class CoverageTask(TaskConfig):
    """Options of the `coverage` task (see `CoverageEnv`).

    - `map`: a built-in map (`grid_slice10`: the original's real map, 128 x 110 cells of 5 m;
      `grid_slice5`: the same at 2.5 m), a `.npy` or image file (True / dark = occupied), or a
      generated layout: `random_obstacles`, `city_roads`, `lattice` (`map_size` cells, `map_seed`).
    - `perimeter`: waypoints are the free cells within this many cells of an obstacle (null: all
      free cells); the largest connected component is kept.
    - `window`: each episode's window, as a fraction of each axis range (the original: a third);
      1 uses the whole map. Windows hold at least `min_window_nodes` waypoints (their largest
      component). `windows` distinct windows are drawn once, from `map_seed`, and episodes draw
      from them.
    - `poi_fraction`: share of a window's waypoints that start as points of interest.
    - `start_density`: robots start among the `start_density * N` nearest nodes of a random node.
    - `exploration`, `sense_range` (metres), `horizon` (the experts' hops, null: unlimited),
      `plan_targets`: see `CoverageEnv`.
    """

    name: ClassVar[str] = "coverage"
    description: ClassVar[str] = "robots on a waypoint graph of a real map visit points of interest (edge choice)"
    action_type: ClassVar[str] = "edge_choice"
    baselines: ClassVar[tuple[str, ...]] = ("random", "idle", "coverage_greedy")
    normalizing_expert: ClassVar[str] = "coverage_greedy"
    spec_defaults: ClassVar[dict[str, Any]] = {"n_agents": 4, "max_steps": 50}

    map: str = setting("grid_slice10", "built-in map name, .npy / image file, or random_obstacles|city_roads|lattice")
    cell_size: float | None = setting(None, "metres per cell (null: the built-in map's, else 5)", gt=0)
    perimeter: int | None = setting(2, "waypoints: free cells within this many cells of an obstacle (null: all)", ge=0)
    window: float = setting(1 / 3, "episode window as a fraction of each axis (1: the whole map)", gt=0, le=1)
    min_window_nodes: int = setting(200, "fewest waypoints in a window", ge=1)
    windows: int = setting(512, "distinct windows drawn from map_seed", ge=1, le=100_000)
    map_seed: int = setting(0, "seed of the windows and of generated maps", ge=0, le=2**31 - 1)
    map_size: tuple[int, ...] = setting((64, 64), "height, width of a generated map (cells)", ge=4, le=4096)
    obstacle_density: float = setting(0.15, "occupied share of a random_obstacles map", ge=0, lt=1)
    poi_fraction: float = setting(0.5, "share of waypoints that start as points of interest", gt=0, le=1)
    start_density: int = setting(5, "robots start among start_density * N nearest nodes", ge=1)
    exploration: bool = setting(False, "waypoints stay hidden until a robot senses them")
    sense_range: float = setting(20.0, "exploration: metres within which robots sense waypoints", gt=0)
    horizon: int | None = setting(None, "the experts' planning horizon in hops (null: unlimited)", ge=1)
    plan_targets: str = setting("known", "experts plan over known or all unvisited waypoints", choices=PLAN_TARGETS)

    def check(self, path: str) -> None:
        if len(self.map_size) != 2:
            raise ConfigError(f"{path}.map_size", f"needs [height, width], got {list(self.map_size)}")

    def check_task(self, spec: Any, path: str) -> None:
        refuse_entity_graph_settings(spec, path, "coverage (its graph is the waypoint graph)")
        cell = self.resolved_cell_size()
        if self.exploration and self.sense_range < cell:
            raise ConfigError(
                f"{path}.options.sense_range", f"must be >= the cell size {cell} m (robots sense their neighbours)"
            )

    def resolved_cell_size(self) -> float:
        if self.cell_size is not None:
            return float(self.cell_size)
        from swarmgnn.envs.coverage.maps import BUILTIN_MAPS

        return float(BUILTIN_MAPS.get(self.map, 5.0))

    def graph(self) -> WaypointGraph:
        """The map's waypoint graph (largest component)."""
        return _map_graph(
            self.map,
            self.resolved_cell_size(),
            self.perimeter,
            tuple(self.map_size),
            self.obstacle_density,
            self.map_seed,
        )

    def pool(self, device: str | torch.device = "cpu") -> WindowPool:
        graphs = _window_graphs(
            self.map,
            self.resolved_cell_size(),
            self.perimeter,
            tuple(self.map_size),
            self.obstacle_density,
            self.map_seed,
            self.window,
            self.min_window_nodes,
            self.windows,
        )
        return WindowPool.from_graphs(list(graphs), torch.device(device))

    def build(self, spec: Any, device: str, seed: int) -> CoverageEnv:
        return CoverageEnv(
            self.pool(device),
            num_envs=spec.num_envs,
            n_agents=spec.n_agents,
            device=device,
            seed=seed,
            max_steps=spec.max_steps,
            poi_fraction=self.poi_fraction,
            start_density=self.start_density,
            exploration=self.exploration,
            sense_range=self.sense_range,
            horizon=self.horizon,
            plan_targets=self.plan_targets,
        )


@functools.lru_cache(maxsize=8)
def _map_graph(
    source: str, cell: float, perimeter: int | None, size: tuple[int, ...], density: float, seed: int
) -> WaypointGraph:
    height, width = size
    if source == "lattice":
        return lattice_graph(height, width, cell)
    if source == "random_obstacles":
        grid = random_obstacles(height, width, density, seed)
    elif source == "city_roads":
        grid = city_roads(height, width, seed)
    else:
        grid, _ = load_map(source)
    graph = waypoint_graph(np.asarray(grid, dtype=bool), cell, perimeter)
    if graph.num_nodes < 1:
        raise ConfigError("task.options.perimeter", f"map {source!r} has no waypoint with perimeter {perimeter}")
    return graph


@functools.lru_cache(maxsize=8)
def _window_graphs(
    source: str,
    cell: float,
    perimeter: int | None,
    size: tuple[int, ...],
    density: float,
    seed: int,
    fraction: float,
    min_nodes: int,
    count: int,
) -> tuple[WaypointGraph, ...]:
    graph = _map_graph(source, cell, perimeter, size, density, seed)
    if fraction >= 1.0:
        return (graph,)
    if graph.num_nodes < min_nodes:
        raise ConfigError(
            "task.options.min_window_nodes",
            f"the map has {graph.num_nodes} waypoints; allowed: at most that many ({min_nodes} asked)",
        )
    rng = np.random.default_rng(seed)
    return tuple(sample_window(graph, rng, fraction, min_nodes) for _ in range(count))
