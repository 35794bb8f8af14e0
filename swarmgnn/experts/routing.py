"""The coverage task's vehicle-routing expert (Tolstaya et al.): open routes from the robots through the
targets within reach, on OR-Tools (the paper's solver) or PyVRP.

Per environment and step the robots are vehicles starting at their own nodes, with open routes (they
end at a dummy depot reached at cost 0 from anywhere); every target is an optional stop with a drop
penalty, every route at most h hops long (a time dimension with transit = hop count, no slack). Each
robot moves one hop along a shortest path toward the first stop of its route (see `VRPCoverageExpert`).
Hop counts come from breadth-first search on the env's motion graph (`scipy.sparse.csgraph`).

The solvers run on the CPU, one call per environment and step: the Python loop over environments is
the solver's, not a hot-path loop over tensors.
"""

from __future__ import annotations

import time

import numpy as np
import pyvrp
import torch
from ortools.constraint_solver import pywrapcp, routing_enums_pb2
from pyvrp.stop import MaxIterations, MaxRuntime
from scipy.sparse import csr_matrix
from torch import Tensor

from swarmgnn.core.spaces import ActionSpace
from swarmgnn.experts.coverage import greedy_slots, slot_toward, target_mask
from swarmgnn.graphs.hops import adjacency, hops_from

DROP_PENALTY = 500  # cost of leaving a target out of every route (gym-flock's penalty_multiplier)
FORBIDDEN = 10**6  # hop cost of an arc no route may take (more than any horizon)
SOLVERS = ("ortools", "pyvrp")
PYVRP_ITERATIONS = 200  # PyVRP's default stopping criterion: 0.05 to 0.08 s per solve on 100 targets, 4 robots
PYVRP_SEED = 0


class SolverFailure(RuntimeError):
    """The routing solver returned no solution (or no feasible one)."""


def _penalty(drop_penalty: int, robots: int, horizon: int) -> int:
    """The drop penalty per target: `drop_penalty`, raised to more than all routes' total length
    (robots * horizon) so that a solution with one more target always costs less."""
    return max(drop_penalty, robots * horizon + 1)


def solve_routes(
    dist: np.ndarray,
    robots: int,
    horizon: int,
    solver: str = "ortools",
    drop_penalty: int = DROP_PENALTY,
    time_limit: float | None = None,
    iterations: int = PYVRP_ITERATIONS,
    runtime: float | None = None,
    seed: int = PYVRP_SEED,
) -> list[list[int]]:
    """Open routes of at most `horizon` hops from `robots` start nodes through optional targets.

    `dist [R + T, R + T]` (int): hop counts between the R robots' nodes (rows 0..R-1, one per robot
    even where robots share a node) and the T targets (rows R..R+T-1); values above `horizon` are arcs
    no route takes. Each route starts at its robot, visits targets and ends anywhere (at a dummy depot
    at cost 0); a target left out costs `drop_penalty` (see `_penalty`); the objective is total hops
    plus the penalties, so the solvers collect as many targets as they can within `horizon` hops per
    robot, then shorten the routes.

    `solver`: "ortools" (routing library: first solution PATH_CHEAPEST_ARC, default local search
    without a metaheuristic, `time_limit` seconds if given) or "pyvrp" (prize-collecting: the prize
    of a target is the penalty; stops after `iterations`, or after `runtime` seconds where given; `seed`).
    Returns per robot its stops in order, as target indices 0..T-1. Raises `SolverFailure` when the
    solver finds no (feasible) solution. Both solvers give the same routes for the same input every
    time, except under a wall-clock limit (`time_limit`, `runtime`).
    """
    if solver not in SOLVERS:
        raise ValueError(f"unknown routing solver {solver!r}; expected one of {SOLVERS}")
    dist = np.minimum(np.asarray(dist, dtype=np.int64), FORBIDDEN)
    if dist.shape[0] == robots:
        return [[] for _ in range(robots)]
    penalty = _penalty(drop_penalty, robots, horizon)
    if solver == "ortools":
        return _solve_ortools(dist, robots, horizon, penalty, time_limit)
    return _solve_pyvrp(dist, robots, horizon, penalty, iterations, runtime, seed)


def _solve_ortools(
    dist: np.ndarray, robots: int, horizon: int, penalty: int, time_limit: float | None
) -> list[list[int]]:
    """`solve_routes` on OR-Tools: nodes 0..R-1 the robots' starts, R..R+T-1 the targets, R+T the end."""
    r, n = robots, dist.shape[0]
    end = n
    matrix = np.full((n + 1, n + 1), FORBIDDEN, dtype=np.int64)
    matrix[:, r:n] = np.concatenate([dist[:, r:], np.full((1, n - r), FORBIDDEN)], axis=0)
    matrix[:, end] = 0
    np.fill_diagonal(matrix, 0)
    manager = pywrapcp.RoutingIndexManager(n + 1, r, list(range(r)), [end] * r)
    routing = pywrapcp.RoutingModel(manager)
    transit = routing.RegisterTransitMatrix(matrix.tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    routing.AddDimension(transit, 0, horizon, True, "hops")
    for node in range(r, n):
        routing.AddDisjunction([manager.NodeToIndex(node)], penalty)
    parameters = pywrapcp.DefaultRoutingSearchParameters()
    parameters.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    if time_limit is not None:
        parameters.time_limit.FromMilliseconds(int(1000 * time_limit))
    solution = routing.SolveWithParameters(parameters)
    if solution is None:
        raise SolverFailure("OR-Tools found no solution")
    routes = []
    for vehicle in range(r):
        index = solution.Value(routing.NextVar(routing.Start(vehicle)))
        route = []
        while not routing.IsEnd(index):
            route.append(manager.IndexToNode(index) - r)
            index = solution.Value(routing.NextVar(index))
        routes.append(route)
    return routes


def _solve_pyvrp(
    dist: np.ndarray, robots: int, horizon: int, prize: int, iterations: int, runtime: float | None, seed: int
) -> list[list[int]]:
    """`solve_routes` on PyVRP: locations (and depots) 0..R-1 the robots' starts, R the shared end
    depot; locations R+1..R+T the targets (clients 0..T-1). One vehicle type per robot."""
    r, n = robots, dist.shape[0]
    t = n - r
    end = r
    size = n + 1
    distance = np.full((size, size), FORBIDDEN, dtype=np.int64)
    distance[:r, r + 1 :] = dist[:r, r:]
    distance[r + 1 :, r + 1 :] = dist[r:, r:]
    distance[:, end] = 0
    distance[end, :] = FORBIDDEN
    np.fill_diagonal(distance, 0)
    data = pyvrp.ProblemData(
        locations=[pyvrp.Location(x=0.0, y=0.0) for _ in range(size)],
        clients=[pyvrp.Client(location=r + 1 + k, prize=prize, required=False) for k in range(t)],
        depots=[pyvrp.Depot(location=k) for k in range(r + 1)],
        vehicle_types=[pyvrp.VehicleType(1, start_depot=k, end_depot=end, max_distance=horizon) for k in range(r)],
        distance_matrices=[distance],
        duration_matrices=[np.zeros_like(distance)],
    )
    stop = MaxRuntime(runtime) if runtime is not None else MaxIterations(iterations)
    result = pyvrp.solve(data, stop, seed=seed, collect_stats=False, display=False)
    if not result.is_feasible():
        raise SolverFailure("PyVRP found no feasible solution")
    routes: list[list[int]] = [[] for _ in range(r)]
    for route in result.best.routes():
        routes[route.vehicle_type()] = [activity.idx for activity in route if activity.is_client()]
    return routes


def next_hops(graph: csr_matrix, neighbors: np.ndarray, robot_node: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """Each robot's next node `[N]` on a shortest path toward its stop: the lowest-id neighbour one hop
    closer to it; the robot's own node where it is on its stop; -1 where it has no stop (`stops` -1) or
    cannot reach it. `neighbors [M, D]` (-1 padded), `robot_node [N]`, `stops [N]`."""
    out = np.full(len(robot_node), -1, dtype=np.int64)
    has = np.flatnonzero(stops >= 0)
    if len(has) == 0:
        return out
    m = neighbors.shape[0]
    to_stop = hops_from(graph, stops[has])  # [H, M]
    here = robot_node[has]
    here_distance = to_stop[np.arange(len(has)), here]  # [H]
    around = neighbors[here]  # [H, D]
    around_distance = np.where(around >= 0, np.take_along_axis(to_stop, np.maximum(around, 0), axis=1), np.inf)
    closer = around_distance == (here_distance - 1)[:, None]
    step = np.where(closer, around, m).min(axis=1)
    step = np.where(step < m, step, -1)
    step = np.where(here_distance == 0, here, step)
    out[has] = np.where(np.isfinite(here_distance), step, -1)
    return out


class VRPCoverageExpert:
    """The vehicle-routing expert: robots follow open routes through the targets within reach.

    Per environment and step: the targets (unvisited and known nodes, or every unvisited node where
    `plan_targets` is 1) within h = min(horizon, steps_left) hops of some robot (h = steps_left where
    the horizon is -1) are the optional stops of `solve_routes` on the hop counts between the robots'
    nodes and those targets. Leaving out the targets farther than h from every robot is exact: a route
    reaching one would be longer than h. Each robot moves one hop along a shortest path toward the
    first stop of its route (ties: the lowest neighbour id); a robot with an empty route moves as
    `GreedyCoverageExpert` does (a random valid slot, from `generator`, where no target is in its
    horizon).

    With a horizon of -1 (K = infinity) the routes are solved once per episode (at step 0, at the first
    call for an environment, or when its step went back) and cached per environment in
    `cached_routes`; each step the stops already visited (by any robot) are dropped, and a robot whose
    route is empty moves greedily. Otherwise the routes are re-solved every step.

    A solver failure (no solution, or an exception) makes that environment move greedily for that step
    (nothing is cached). `solves` counts the solver calls, `failures` those that failed, and
    `solve_seconds` sums their wall time.

    `solver`: "ortools" or "pyvrp"; `drop_penalty`, `time_limit` (OR-Tools), `iterations`, `runtime`
    and `solver_seed` (PyVRP): `solve_routes`'s.
    """

    def __init__(
        self,
        action_space: ActionSpace,
        seed: int = 0,
        solver: str = "ortools",
        drop_penalty: int = DROP_PENALTY,
        time_limit: float | None = None,
        iterations: int = PYVRP_ITERATIONS,
        runtime: float | None = None,
        solver_seed: int = PYVRP_SEED,
    ) -> None:
        if solver not in SOLVERS:
            raise ValueError(f"unknown routing solver {solver!r}; expected one of {SOLVERS}")
        self.action_space = action_space
        self.generator = torch.Generator().manual_seed(seed)
        self.solver = solver
        self.drop_penalty = drop_penalty
        self.time_limit = time_limit
        self.iterations = iterations
        self.runtime = runtime
        self.solver_seed = solver_seed
        self.solves = 0
        self.failures = 0
        self.solve_seconds = 0.0
        self.cached_routes: dict[int, list[list[int]]] = {}
        self._cached_step: dict[int, int] = {}
        self._batch_size: int | None = None

    def act(self, state: dict[str, Tensor]) -> Tensor:
        """Candidate slots `[B, N]` (int64)."""
        fallback = greedy_slots(state, self.generator)
        b = fallback.shape[0]
        if b != self._batch_size:
            self.cached_routes, self._cached_step, self._batch_size = {}, {}, b
        neighbors = state["neighbors"].cpu().numpy()
        node_valid = state["node_valid"].cpu().numpy()
        robot_node = state["robot_node"].cpu().numpy()
        unvisited = state["unvisited"].cpu().numpy()
        targets = target_mask(state).cpu().numpy()
        step = state["step"].cpu().numpy()
        steps_left = state["steps_left"].cpu().numpy()
        horizon = state["horizon"].cpu().numpy()
        next_node = np.full(robot_node.shape, -1, dtype=np.int64)
        for e in range(b):
            graph = adjacency(neighbors[e], node_valid[e])
            reach = int(steps_left[e]) if horizon[e] < 0 else int(min(horizon[e], steps_left[e]))
            if horizon[e] < 0:
                routes = self._cached(e, int(step[e]), unvisited[e])
                if routes is None:
                    routes = self._solve(graph, robot_node[e], np.flatnonzero(targets[e]), reach)
                    if routes is not None:
                        self.cached_routes[e], self._cached_step[e] = routes, int(step[e])
            else:
                self.cached_routes.pop(e, None)
                routes = self._solve(graph, robot_node[e], np.flatnonzero(targets[e]), reach)
            if routes is None:
                continue
            stops = np.array([route[0] if route else -1 for route in routes], dtype=np.int64)
            next_node[e] = next_hops(graph, neighbors[e], robot_node[e], stops)
        planned = torch.from_numpy(next_node).to(fallback.device)
        return torch.where(planned >= 0, slot_toward(state, planned), fallback)

    def _cached(self, e: int, step: int, unvisited: np.ndarray) -> list[list[int]] | None:
        """Environment e's cached routes with the visited stops dropped, or None where it needs a solve."""
        if e not in self.cached_routes or step == 0 or step < self._cached_step[e]:
            return None
        routes = [[node for node in route if unvisited[node]] for route in self.cached_routes[e]]
        self.cached_routes[e], self._cached_step[e] = routes, step
        return routes

    def _solve(
        self, graph: csr_matrix, robot_node: np.ndarray, targets: np.ndarray, reach: int
    ) -> list[list[int]] | None:
        """Routes (node ids per robot) through the `targets` within `reach` hops of some robot; empty
        routes where none is; None where the solver failed."""
        robots = len(robot_node)
        from_robots = hops_from(graph, robot_node)  # [N, M]
        targets = targets[(from_robots[:, targets] <= reach).any(axis=0)]
        if len(targets) == 0 or reach <= 0:
            return [[] for _ in range(robots)]
        from_targets = hops_from(graph, targets)  # [T, M]
        points = np.concatenate([robot_node, targets])
        hops = np.concatenate([from_robots[:, points], from_targets[:, points]], axis=0)
        dist = np.where(np.isfinite(hops), np.minimum(hops, FORBIDDEN), FORBIDDEN).astype(np.int64)
        start = time.perf_counter()
        self.solves += 1
        try:
            local = solve_routes(
                dist,
                robots,
                reach,
                self.solver,
                drop_penalty=self.drop_penalty,
                time_limit=self.time_limit,
                iterations=self.iterations,
                runtime=self.runtime,
                seed=self.solver_seed,
            )
        except Exception:
            self.failures += 1
            return None
        finally:
            self.solve_seconds += time.perf_counter() - start
        return [[int(targets[k]) for k in route] for route in local]


def vrp_ortools(action_space: ActionSpace, seed: int) -> VRPCoverageExpert:
    """Factory of the registry: the VRP expert on OR-Tools with the reference settings."""
    return VRPCoverageExpert(action_space, seed=seed, solver="ortools")


def vrp_pyvrp(action_space: ActionSpace, seed: int) -> VRPCoverageExpert:
    """Factory of the registry: the VRP expert on PyVRP, `PYVRP_ITERATIONS` iterations per solve."""
    return VRPCoverageExpert(action_space, seed=seed, solver="pyvrp")
