"""The coverage task's experts on hand-built states: multi-source hop distances against scipy's BFS,
the greedy expert along shortest paths and within its horizon, the VRP routes of both solvers against
brute force, the cached routes of the unlimited horizon, and the greedy fallback on solver failures."""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest
import torch
from scipy.sparse.csgraph import shortest_path

from swarmgnn.core.spaces import EdgeChoiceActions
from swarmgnn.experts import routing
from swarmgnn.experts.coverage import (
    UNREACHED,
    GreedyCoverageExpert,
    RandomCandidateExpert,
    multi_source_hops,
    slot_toward,
)
from swarmgnn.experts.routing import VRPCoverageExpert, solve_routes
from swarmgnn.graphs.hops import adjacency

SPACE = EdgeChoiceActions(max_candidates=5)
MOVES = ((-1, 0), (1, 0), (0, -1), (0, 1))


def _lattice(rows: int, cols: int, holes: tuple[tuple[int, int], ...] = ()) -> np.ndarray:
    """Free cells `[rows, cols]` (bool) of a lattice with the `holes` taken out."""
    free = np.ones((rows, cols), dtype=bool)
    for cell in holes:
        free[cell] = False
    return free


def _state(
    grids: list[np.ndarray],
    robots: list[list[tuple[int, int]]],
    targets: list[list[tuple[int, int]]] | None = None,
    horizon: int = -1,
    plan_targets: int = 1,
    step: int = 0,
    max_steps: int = 50,
    known: list[list[tuple[int, int]]] | None = None,
) -> dict[str, torch.Tensor]:
    """The coverage state of B = len(grids) environments, padded to the largest node count.

    Nodes are each grid's free cells in row-major order, 4-connected; `robots[e]` the robots' cells;
    `targets[e]` the unvisited cells (None: every free cell without a robot); `known[e]` the known
    cells (None: all).
    """
    b, n = len(grids), len(robots[0])
    ids = []
    for grid in grids:
        index = np.full(grid.shape, -1, dtype=np.int64)
        index[grid] = np.arange(int(grid.sum()))
        ids.append(index)
    m = max(int(grid.sum()) for grid in grids)
    node_pos = torch.zeros(b, m, 2)
    node_valid = torch.zeros(b, m, dtype=torch.bool)
    neighbors = torch.full((b, m, 4), -1, dtype=torch.long)
    unvisited = torch.zeros(b, m, dtype=torch.bool)
    known_mask = torch.zeros(b, m, dtype=torch.bool)
    robot_node = torch.zeros(b, n, dtype=torch.long)
    for e, (grid, index) in enumerate(zip(grids, ids, strict=True)):
        for (r, c), v in np.ndenumerate(index):
            if v < 0:
                continue
            node_pos[e, v] = torch.tensor([float(c), float(r)])
            node_valid[e, v] = True
            for k, (dr, dc) in enumerate(MOVES):
                rr, cc = r + dr, c + dc
                if 0 <= rr < grid.shape[0] and 0 <= cc < grid.shape[1] and index[rr, cc] >= 0:
                    neighbors[e, v, k] = int(index[rr, cc])
        robot_node[e] = torch.tensor([int(index[cell]) for cell in robots[e]])
        if targets is None:
            unvisited[e] = node_valid[e]
            unvisited[e, robot_node[e]] = False
        else:
            unvisited[e, [int(index[cell]) for cell in targets[e]]] = True
        if known is None:
            known_mask[e] = node_valid[e]
        else:
            known_mask[e, [int(index[cell]) for cell in known[e]]] = True
    state = {
        "node_pos": node_pos,
        "node_valid": node_valid,
        "neighbors": neighbors,
        "robot_node": robot_node,
        "unvisited": unvisited,
        "known": known_mask,
        "step": torch.full((b,), step, dtype=torch.long),
        "steps_left": torch.full((b,), max_steps - step, dtype=torch.long),
        "horizon": torch.full((b,), horizon, dtype=torch.long),
        "plan_targets": torch.full((b,), plan_targets, dtype=torch.long),
    }
    state["candidate_nodes"] = _candidates(neighbors, robot_node)
    return state


def _candidates(neighbors: torch.Tensor, robot_node: torch.Tensor) -> torch.Tensor:
    """`candidate_nodes [B, N, 5]`: the robot's node, then its neighbours in order skipping -1."""
    b, n = robot_node.shape
    around = neighbors.gather(1, robot_node.unsqueeze(-1).expand(-1, -1, 4))  # [B, N, 4]
    out = torch.full((b, n, 5), -1, dtype=torch.long)
    out[..., 0] = robot_node
    for e, i in itertools.product(range(b), range(n)):
        valid = around[e, i][around[e, i] >= 0]
        out[e, i, 1 : 1 + len(valid)] = valid
    return out


def _advance(state: dict[str, torch.Tensor], slots: torch.Tensor) -> dict[str, torch.Tensor]:
    """The state after every robot moved to its chosen candidate (no conflicts), visiting its node."""
    state = dict(state)
    robot_node = state["candidate_nodes"].gather(2, slots.unsqueeze(-1)).squeeze(-1)
    unvisited = state["unvisited"].clone()
    unvisited.scatter_(1, robot_node, False)
    state["robot_node"], state["unvisited"] = robot_node, unvisited
    state["candidate_nodes"] = _candidates(state["neighbors"], robot_node)
    state["step"], state["steps_left"] = state["step"] + 1, state["steps_left"] - 1
    return state


def _scipy_hops(state: dict[str, torch.Tensor], e: int, sources: np.ndarray) -> np.ndarray:
    """Hop distance `[M]` of env e's nodes to the nearest of `sources` (inf: unreached), by scipy."""
    graph = adjacency(state["neighbors"][e].numpy(), state["node_valid"][e].numpy())
    return shortest_path(graph, directed=False, unweighted=True, indices=sources).min(axis=0)


def test_multi_source_hops_matches_scipy_bfs() -> None:
    rng = np.random.default_rng(0)
    for _ in range(5):
        grids = [rng.random((rng.integers(3, 9), rng.integers(3, 9))) > 0.3 for _ in range(3)]
        grids = [grid if grid.sum() >= 2 else _lattice(2, 2) for grid in grids]
        state = _state(grids, [[tuple(np.argwhere(grid)[0])] for grid in grids])
        valid = state["node_valid"]
        sources = (torch.from_numpy(rng.random(valid.shape)) < 0.15) & valid
        sources[:, 0] |= True  # at least one source per environment (node 0 is valid)
        for max_hops in (None, 0, 1, 3):
            hops = multi_source_hops(state["neighbors"], valid, sources, max_hops)
            for e in range(len(grids)):
                expected = _scipy_hops(state, e, np.flatnonzero(sources[e].numpy()))
                if max_hops is not None:
                    expected = np.where(expected <= max_hops, expected, np.inf)
                expected = np.where(np.isfinite(expected), expected, UNREACHED).astype(np.int64)
                m = int(valid[e].sum())
                assert hops[e, :m].tolist() == expected[:m].tolist()
                assert (hops[e, m:] == UNREACHED).all()


def test_slot_toward() -> None:
    state = _state([_lattice(1, 7), _lattice(1, 7)], [[(0, 0), (0, 3)], [(0, 6), (0, 6)]])
    next_node = torch.tensor([[1, 2], [5, 0]])
    # robot (0, 0): candidates [0, 1]; (0, 3): [3, 2, 4]; (0, 6): [6, 5]; node 0 is no candidate of node 6
    assert slot_toward(state, next_node).tolist() == [[1, 1], [1, 0]]
    assert slot_toward(state, torch.full((2, 2), -1)).tolist() == [[0, 0], [0, 0]]


def test_greedy_moves_along_shortest_paths() -> None:
    holey = _lattice(5, 5, holes=((1, 1), (1, 2), (1, 3), (2, 3), (3, 3)))
    targets = [[(2, 2), (4, 4)], [(0, 6), (0, 3)]]
    state = _state([holey, _lattice(1, 7)], [[(0, 0), (4, 0)], [(0, 0), (0, 0)]], targets)
    expert = GreedyCoverageExpert(SPACE, seed=0)
    for _ in range(12):
        if not state["unvisited"].any():
            break
        left = [np.flatnonzero(state["unvisited"][e].numpy()) for e in range(2)]
        before = [_scipy_hops(state, e, left[e]) if len(left[e]) else None for e in range(2)]
        slots = expert.act(state)
        after = _advance(state, slots)
        for e, i in itertools.product(range(2), range(2)):
            if before[e] is None:
                continue
            assert before[e][after["robot_node"][e, i]] == before[e][state["robot_node"][e, i]] - 1
        state = after
    assert not state["unvisited"].any()


def test_greedy_respects_horizon_with_seeded_random_fallback() -> None:
    path = _lattice(1, 7)
    state = _state([path, path], [[(0, 0), (0, 3)], [(0, 0), (0, 3)]], [[(0, 6)], [(0, 6)]], horizon=3)
    slots = GreedyCoverageExpert(SPACE, seed=0).act(state)
    assert slots[:, 1].tolist() == [2, 2]  # node 3 is 3 hops from node 6: toward node 4 (slot 2)
    draws = [GreedyCoverageExpert(SPACE, seed=7).act(state)[:, 0] for _ in range(2)]
    assert torch.equal(draws[0], draws[1])  # node 0 is 6 hops away: random, the same per seed
    expert = GreedyCoverageExpert(SPACE, seed=1)
    seen = torch.stack([expert.act(state)[:, 0] for _ in range(64)])
    assert set(seen.unique().tolist()) == {0, 1}  # both valid slots of node 0, nothing else
    state["horizon"][:] = 6
    assert GreedyCoverageExpert(SPACE, seed=0).act(state).tolist() == [[1, 2], [1, 2]]
    state["horizon"][:] = -1
    assert GreedyCoverageExpert(SPACE, seed=0).act(state).tolist() == [[1, 2], [1, 2]]


def test_greedy_plans_over_known_targets_unless_omniscient() -> None:
    path = _lattice(1, 7)
    known = [[(0, c) for c in range(5)]] * 2
    state = _state([path, path], [[(0, 3)], [(0, 3)]], [[(0, 0), (0, 6)], [(0, 0), (0, 6)]], known=known)
    state["plan_targets"] = torch.tensor([0, 1])
    state["unvisited"][1, 0] = False  # env 1: only node 6 (unknown) is left
    assert GreedyCoverageExpert(SPACE, seed=0).act(state).tolist() == [[1], [2]]


def test_random_candidates_are_uniform_over_valid_slots() -> None:
    state = _state([_lattice(3, 3), _lattice(3, 3)], [[(0, 0), (1, 1)], [(0, 1), (2, 2)]])
    expert = RandomCandidateExpert(SPACE, seed=0)
    seen = torch.stack([expert.act(state) for _ in range(400)])  # [400, B, N]
    counts = (state["candidate_nodes"] >= 0).sum(-1)
    for e, i in itertools.product(range(2), range(2)):
        values, hits = seen[:, e, i].unique(return_counts=True)
        assert values.tolist() == list(range(int(counts[e, i])))
        assert hits.min() > 400 / counts[e, i] / 2


def _route_length(dist: np.ndarray, robot: int, route: list[int], robots: int) -> int:
    points = [robot] + [robots + t for t in route]
    return int(sum(dist[a, b] for a, b in zip(points[:-1], points[1:], strict=True)))


def _brute_force_targets(dist: np.ndarray, robots: int, horizon: int) -> int:
    """The most targets R robots can visit with routes of at most `horizon` hops each."""
    t = dist.shape[0] - robots
    reachable = []  # per robot, the subsets of targets one route of <= horizon hops visits
    for r in range(robots):
        subsets = set()
        for size in range(t + 1):
            for order in itertools.permutations(range(t), size):
                if _route_length(dist, r, list(order), robots) <= horizon:
                    subsets.add(frozenset(order))
        reachable.append(subsets)
    best = 0
    for choice in itertools.product(*reachable):
        if sum(len(s) for s in choice) == len(frozenset().union(*choice)):
            best = max(best, sum(len(s) for s in choice))
    return best


@pytest.mark.parametrize("solver", ["ortools", "pyvrp"])
def test_solve_routes_matches_brute_force(solver: str) -> None:
    rng = np.random.default_rng(1)
    holey = _lattice(5, 5, holes=((1, 1), (1, 2), (2, 1), (3, 3)))
    cells = [tuple(c) for c in np.argwhere(holey)]
    state = _state([holey], [[cells[0], cells[1]]])
    graph = adjacency(state["neighbors"][0].numpy(), state["node_valid"][0].numpy())
    full = shortest_path(graph, directed=False, unweighted=True).astype(np.int64)
    for trial in range(40):
        points = rng.choice(len(cells), size=2 + int(rng.integers(1, 6)), replace=False)
        if trial % 4 == 0:
            points[1] = points[0]  # both robots on one node
        dist = full[np.ix_(points, points)]
        horizon = int(rng.integers(1, 8))
        routes = solve_routes(dist, 2, horizon, solver)
        visited = [t for route in routes for t in route]
        assert len(visited) == len(set(visited)), trial
        assert all(_route_length(dist, r, route, 2) <= horizon for r, route in enumerate(routes)), trial
        assert len(visited) == _brute_force_targets(dist, 2, horizon), (trial, routes)


@pytest.mark.parametrize("solver", ["ortools", "pyvrp"])
def test_vrp_expert_heads_for_the_first_stop(solver: str) -> None:
    path = _lattice(1, 9)
    # env 0: robots at 0 and 8, targets 3 and 5 (h = 4: each robot takes the near one)
    # env 1: both robots at node 4, targets 1 and 7 (h = 3): one goes each way
    state = _state([path, path], [[(0, 0), (0, 8)], [(0, 4), (0, 4)]], [[(0, 3), (0, 5)], [(0, 1), (0, 7)]], 4)
    state["horizon"][1] = 3
    expert = VRPCoverageExpert(SPACE, seed=0, solver=solver)
    slots = expert.act(state)
    assert slots[0].tolist() == [1, 1]
    nodes = state["candidate_nodes"].gather(2, slots.unsqueeze(-1)).squeeze(-1)
    assert sorted(nodes[1].tolist()) == [3, 5]
    assert expert.solves == 2 and expert.failures == 0 and expert.solve_seconds > 0


@pytest.mark.parametrize("solver", ["ortools", "pyvrp"])
def test_vrp_expert_cached_routes_are_followed(solver: str) -> None:
    holey = _lattice(5, 5, holes=((1, 1), (1, 2), (1, 3), (3, 1), (3, 2), (3, 3)))
    start = _state([holey, _lattice(1, 9)], [[(0, 0), (4, 4)], [(0, 4), (0, 4)]], max_steps=30)
    expert = VRPCoverageExpert(SPACE, seed=0, solver=solver)
    state, slots = start, expert.act(start)
    assert expert.solves == 2
    for _ in range(40):
        if not state["unvisited"].any():
            break
        routes = {e: [list(route) for route in expert.cached_routes[e]] for e in range(2)}
        state = _advance(state, slots)
        slots = expert.act(state)
        assert expert.solves == 2  # never re-solved within the episode
        for e, i in itertools.product(range(2), range(2)):
            left = [v for v in routes[e][i] if state["unvisited"][e, v]]
            assert expert.cached_routes[e][i] == left
            if left:  # one hop closer to the first stop left
                target = np.array([left[0]])
                hops = _scipy_hops(state, e, target)
                nxt = int(state["candidate_nodes"][e, i, slots[e, i]])
                assert hops[nxt] == hops[int(state["robot_node"][e, i])] - 1
    assert not state["unvisited"].any()
    expert.act(start)  # a new episode (step 0): solved again
    assert expert.solves == 4


def test_vrp_solver_failure_falls_back_to_greedy(monkeypatch: pytest.MonkeyPatch) -> None:
    def fail(*args: object, **kwargs: object) -> list[list[int]]:
        raise routing.SolverFailure("injected")

    monkeypatch.setattr(routing, "solve_routes", fail)
    state = _state([_lattice(4, 4), _lattice(1, 9)], [[(0, 0), (3, 3)], [(0, 0), (0, 8)]], horizon=5)
    expert = VRPCoverageExpert(SPACE, seed=3)
    assert torch.equal(expert.act(state), GreedyCoverageExpert(SPACE, seed=3).act(state))
    assert (expert.solves, expert.failures) == (2, 2)
    state["horizon"][:] = -1
    expert.act(state)
    expert.act(state)
    assert (expert.solves, expert.failures) == (6, 6) and not expert.cached_routes  # nothing cached: retried


def test_vrp_solve_times_on_a_20x20_lattice() -> None:
    """Prints the time per solve and the targets collected by both solvers: 4 robots and 100 targets
    at random cells of a 20 x 20 lattice, 3 instances, after one warm-up solve each."""
    rng = np.random.default_rng(0)
    cells = [(r, c) for r in range(20) for c in range(20)]
    instances = []
    for _ in range(3):
        picks = rng.choice(len(cells), size=104, replace=False)
        state = _state([_lattice(20, 20)], [[cells[k] for k in picks[:4]]], [[cells[k] for k in picks[4:]]])
        graph = adjacency(state["neighbors"][0].numpy(), state["node_valid"][0].numpy())
        nodes = np.concatenate([state["robot_node"][0].numpy(), np.flatnonzero(state["unvisited"][0].numpy())])
        instances.append(shortest_path(graph, directed=False, unweighted=True, indices=nodes)[:, nodes].astype(int))
    for solver in ("ortools", "pyvrp"):
        solve_routes(instances[0], 4, 19, solver)
    for horizon in (19, 50):
        for solver in ("ortools", "pyvrp"):
            start = time.perf_counter()
            collected = []
            for dist in instances:
                routes = solve_routes(dist, 4, horizon, solver)
                assert all(_route_length(dist, r, route, 4) <= horizon for r, route in enumerate(routes))
                collected.append(sum(len(route) for route in routes))
            seconds = (time.perf_counter() - start) / len(instances)
            print(f"h={horizon} {solver}: {1000 * seconds:.0f} ms per solve, targets of 100 collected: {collected}")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_experts_on_cuda_match_cpu() -> None:
    holey = _lattice(5, 5, holes=((1, 1), (1, 2), (1, 3)))
    state = _state([holey, _lattice(1, 9)], [[(0, 0), (4, 4)], [(0, 4), (0, 0)]], [[(2, 2)], [(0, 8)]], horizon=3)
    on_cuda = {key: value.cuda() for key, value in state.items()}
    for make in (GreedyCoverageExpert, RandomCandidateExpert, VRPCoverageExpert):
        actions = make(SPACE, 5).act(on_cuda)
        assert actions.device.type == "cuda"
        assert torch.equal(actions.cpu(), make(SPACE, 5).act(state))
