"""task_allocation's assignment expert: the assignment against brute force, the shortest paths
around boxes by hand and against Floyd-Warshall over the whole graph, and the expert on the scenario
(more tasks than nearest_task, never two robots on one task)."""

from __future__ import annotations

import itertools
import math

import pytest
import torch

from swarmgnn.core.spaces import ContinuousActions
from swarmgnn.envs import make_task
from swarmgnn.experiment.evaluate import run_episodes
from swarmgnn.experts import EXPERTS, AssignmentExpert
from swarmgnn.experts.assignment import assign
from swarmgnn.experts.paths import (
    CORNER_PUSH,
    ShortestPaths,
    floyd_warshall,
    inflated_corners,
    robot_task_paths,
    segment_crosses_box,
    static_graph,
    visible,
)

R, MARGIN = 0.05, 0.02
H = 0.1 + R + MARGIN + CORNER_PUSH  # a 0.2 x 0.2 box's inflated corner, from its centre, per axis


def _state(robots, tasks, boxes=(), size=(0.2, 0.2), radius=R):
    """A one-environment team_state with every task open."""
    boxes_t = torch.tensor([list(boxes)], dtype=torch.float32).view(1, len(boxes), 2)
    return {
        "pos": torch.tensor([robots], dtype=torch.float32),
        "vel": torch.zeros(1, len(robots), 2),
        "tasks": torch.tensor([tasks], dtype=torch.float32),
        "task_open": torch.ones(1, len(tasks), dtype=torch.bool),
        "boxes": boxes_t,
        "box_size": torch.tensor(size).expand(1, len(boxes), 2).clone(),
        "agent_radius": torch.tensor([radius]),
        "task_radius": torch.tensor([0.05]),
    }


# --- assign --------------------------------------------------------------------------------------


def _brute_force(cost, valid):
    """The least total cost over the injective assignments with as many pairs as possible."""
    n, t = cost.shape
    tasks = [k for k in range(t) if valid[k]]
    size = min(n, len(tasks))
    best = math.inf
    for choice in itertools.product([-1, *tasks], repeat=n):
        picked = [k for k in choice if k >= 0]
        if len(picked) == size and len(set(picked)) == size:
            best = min(best, sum(float(cost[i, k]) for i, k in enumerate(choice) if k >= 0))
    return best, size


def test_assign_is_optimal_against_brute_force():
    gen = torch.Generator().manual_seed(0)
    for _ in range(60):
        n, t = int(torch.randint(1, 4, (1,), generator=gen)), int(torch.randint(1, 6, (1,), generator=gen))
        cost = torch.rand(2, n, t, generator=gen) * 2
        cost[1] = torch.randint(0, 3, (n, t), generator=gen).float()  # many exact ties
        valid = torch.rand(2, t, generator=gen) < 0.7
        out = assign(cost, valid)
        assert out.shape == (2, n) and out.dtype == torch.long
        for e in range(2):
            picked = [int(k) for k in out[e] if k >= 0]
            best, size = _brute_force(cost[e], valid[e])
            assert len(picked) == size and len(set(picked)) == size  # injective, as many pairs as possible
            assert all(valid[e, k] for k in picked)  # closed tasks never assigned
            total = sum(float(cost[e, i, k]) for i, k in enumerate(out[e].tolist()) if k >= 0)
            assert total == pytest.approx(best, abs=1e-5)


def test_assign_skips_unreachable_pairs_and_breaks_ties_the_same_way():
    inf = math.inf
    # Robot 1 reaches nothing; task 0 is only reachable by robot 0, which would rather take task 1.
    cost = torch.tensor([[[5.0, 1.0], [inf, inf], [inf, 2.0]]])
    assert assign(cost, torch.tensor([[True, True]])).tolist() == [[0, -1, 1]]  # two pairs beat one cheap pair
    assert assign(cost, torch.tensor([[False, False]])).tolist() == [[-1, -1, -1]]
    ties = torch.ones(1, 3, 3)
    first = assign(ties, torch.ones(1, 3, dtype=torch.bool))
    assert first.tolist() == [[0, 1, 2]]  # low robots on low tasks
    assert torch.equal(assign(ties, torch.ones(1, 3, dtype=torch.bool)), first)


# --- paths --------------------------------------------------------------------------------------


def test_segment_test_is_strict_and_matches_dense_sampling():
    centre, half = torch.tensor([0.0, 0.0]), torch.tensor([0.2, 0.1])
    cases = {
        ((-1.0, 0.0), (1.0, 0.0)): True,  # straight through
        ((-1.0, 0.1), (1.0, 0.1)): False,  # along the top edge
        ((-0.4, 0.0), (0.0, 0.2)): False,  # grazing the corner (-0.2, 0.1)
        ((0.2, 0.0), (1.0, 0.0)): False,  # from the right face outward
        ((0.2, 0.0), (-1.0, 0.0)): True,  # from the right face inward
        ((0.0, -1.0), (0.0, 1.0)): True,  # vertical through
        ((0.3, -1.0), (0.3, 1.0)): False,  # vertical beside
        ((0.5, 0.5), (0.9, 0.9)): False,
    }
    for (a, b), crosses in cases.items():
        got = segment_crosses_box(torch.tensor(a), torch.tensor(b), centre, half)
        assert bool(got) == crosses, (a, b)
    # Random segments against a dense sampling of their points (where it is unambiguous).
    gen = torch.Generator().manual_seed(1)
    start, end = torch.rand(500, 2, generator=gen) * 2 - 1, torch.rand(500, 2, generator=gen) * 2 - 1
    got = segment_crosses_box(start, end, centre, half)
    t = torch.linspace(0, 1, 2001).view(1, -1, 1)
    points = start.unsqueeze(1) + t * (end - start).unsqueeze(1)  # [500, 2001, 2]
    depth = (half - points.abs()).amin(dim=-1).amax(dim=-1)  # deepest point inside the box
    clear_cut = depth.abs() > 1e-3
    assert torch.equal(got[clear_cut], depth[clear_cut] > 0)


def test_without_boxes_paths_are_straight_lines():
    gen = torch.Generator().manual_seed(2)
    pos, tasks = torch.rand(3, 4, 2, generator=gen) - 0.5, torch.rand(3, 6, 2, generator=gen) - 0.5
    state = {
        "pos": pos,
        "tasks": tasks,
        "boxes": torch.zeros(3, 0, 2),
        "box_size": torch.zeros(3, 0, 2),
        "agent_radius": torch.full((3,), R),
    }
    paths = robot_task_paths(state)
    assert torch.allclose(paths.length, torch.cdist(pos, tasks), atol=1e-6)
    assert torch.allclose(paths.waypoint, tasks.unsqueeze(1).expand(3, 4, 6, 2))


def test_path_around_one_box_by_hand():
    # Robot and task on either side of a 0.2 x 0.2 box at the origin: around two inflated corners.
    # Task 1 is in sight above the box (the segment at y = 0.3 passes clear of it): straight.
    state = _state(robots=[(-0.5, 0.0), (-0.5, 0.3)], tasks=[(0.5, 0.0), (0.5, 0.3)], boxes=[(0.0, 0.0)])
    paths = robot_task_paths(state, margin=MARGIN)
    around = 2 * math.hypot(0.5 - H, H) + 2 * H
    assert paths.length[0, 0, 0].item() == pytest.approx(around, abs=1e-5)
    assert paths.length[0, 1, 1].item() == pytest.approx(1.0, abs=1e-6)
    assert paths.waypoint[0, 1, 1].tolist() == pytest.approx([0.5, 0.3])
    # The blocked path's first waypoint is one of the box's inflated corners (a left one: the two
    # ways round tie), the next one the right corner on the same side.
    corners = inflated_corners(state["boxes"], torch.full((1, 1, 2), 0.1 + R + MARGIN))[0]
    first, after = paths.waypoint[0, 0, 0], paths.next_waypoint[0, 0, 0]
    assert (corners - first).norm(dim=-1).min().item() < 1e-6
    assert first[0].item() == pytest.approx(-H) and abs(first[1].item()) == pytest.approx(H)
    assert after.tolist() == pytest.approx([H, first[1].item()])


def test_robot_pressed_against_a_box_can_leave_it_but_not_through_it():
    # The robot touches the box's left face: its centre is inside the inflated box.
    state = _state(robots=[(-0.15, 0.0)], tasks=[(-0.5, 0.0), (0.5, 0.0), (-0.15, 0.5)], boxes=[(0.0, 0.0)])
    length = robot_task_paths(state, margin=MARGIN).length[0, 0]
    assert length[0].item() == pytest.approx(0.35, abs=1e-5)  # straight away from the box
    around = math.hypot(H - 0.15, H) + 2 * H + math.hypot(0.5 - H, H)
    assert length[1].item() == pytest.approx(around, abs=1e-5)
    assert length[2].item() == pytest.approx(0.5, abs=1e-5)  # along the face, up


def test_walled_in_task_is_unreachable():
    # The task sits in the arena's corner behind two boxes that touch at a corner: no way in.
    state = _state(robots=[(0.0, 0.0)], tasks=[(0.9, 0.9), (-0.5, 0.5)], boxes=[(0.7, 0.9), (0.9, 0.7)])
    paths = robot_task_paths(state)
    assert math.isinf(paths.length[0, 0, 0].item())
    assert paths.waypoint[0, 0, 0].tolist() == pytest.approx([0.0, 0.0])  # stays where it is
    assert paths.length[0, 0, 1].item() == pytest.approx(math.hypot(0.5, 0.5), abs=1e-6)
    assert assign(paths.length, state["task_open"]).tolist() == [[1]]


def test_a_gap_only_the_tight_margin_passes_is_used_and_nothing_reachable_means_straight_at_the_task():
    # Task in the arena's corner behind two boxes whose corners are 0.12 apart: a robot (0.1 wide)
    # fits, but not with the margin of 0.02 on either side.
    state = _state(robots=[(0.0, 0.0)], tasks=[(0.9, 0.9)], boxes=[(0.7, 0.9), (1.02, 0.7)])
    assert math.isinf(robot_task_paths(state, margin=MARGIN).length[0, 0, 0].item())
    expert = AssignmentExpert(ContinuousActions(2, -1.0, 1.0))
    assigned, heading, paths = expert.plan(state)
    assert assigned.tolist() == [[0]] and heading.tolist() == [[0]]
    assert math.isfinite(paths.length[0, 0, 0].item())
    assert paths.waypoint[0, 0, 0].tolist() != pytest.approx([0.9, 0.9])  # via a corner of the gap
    # Without the tight margin nothing is reachable: the robot drives straight at the task.
    straight = AssignmentExpert(ContinuousActions(2, -1.0, 1.0), tight_margin=None)
    assert straight.plan(state)[1].tolist() == [[-1]]
    assert (straight.act(state) > 0).all()
    state["task_open"][:] = False
    assert straight.act(state).abs().max().item() == 0.0  # nothing open: brake (standing still)


def test_join_and_cache_equal_floyd_warshall_over_the_whole_graph():
    env = make_task("task_allocation", num_envs=6, n_agents=3, seed=3)
    env.reset(seed=3)
    state = env.state()
    b, n = state["pos"].shape[:2]
    half = state["box_size"] / 2
    inflation = state["agent_radius"] + MARGIN
    graph = static_graph(state["tasks"], state["boxes"], half, inflation, 1.0 - state["agent_radius"])
    # The whole graph, robots first, with no edge into a robot: Floyd-Warshall over [B, V, V].
    points = torch.cat([state["pos"], graph.points], dim=1)
    usable = torch.cat([torch.ones(b, n, dtype=torch.bool), graph.usable], dim=1)
    edge = visible(points, points, state["boxes"], half, inflation) & usable.unsqueeze(1) & usable.unsqueeze(2)
    edge[:, :, :n] = False
    weights = torch.where(edge, torch.cdist(points, points), torch.tensor(math.inf))
    distance, _ = floyd_warshall(weights)
    t = state["tasks"].shape[1]
    expected = distance[:, :n, n : n + t]
    assert torch.allclose(robot_task_paths(state).length, expected, atol=1e-5)
    # The cached static graphs: rebuilt where a layout changed, kept elsewhere.
    cached = ShortestPaths()
    cached(state)
    moved = {k: v.clone() for k, v in state.items()}
    moved["boxes"][2] += 0.03
    moved["pos"] += 0.01
    for got, want in zip(cached(moved), robot_task_paths(moved), strict=True):
        assert torch.equal(got, want)


# --- the expert on the scenario -----------------------------------------------------------------------


def _means(name: str, seed: int) -> tuple[float, float]:
    """Mean tasks completed and completion steps of `name` over 8 episodes of the default task."""
    env = make_task("task_allocation", num_envs=8, n_agents=3, seed=seed, max_steps=200)
    expert = EXPERTS.get(name)(env.action_space, 0)
    values = run_episodes(env, lambda obs, env=env: expert.act(env.state()), seed=seed)
    return tuple(sum(values[f"metric/{key}"]) / 8 for key in ("tasks_completed", "completion_steps"))


def test_assignment_completes_more_tasks_than_nearest_task():
    # 3 robots, 10 tasks, 10 boxes, 200 steps: both finish most episodes; nearest_task leaves tasks
    # where its robots stall against boxes, and takes far longer (duplicated chases, box contacts).
    seeds = range(4)
    assignment = [_means("assignment", s) for s in seeds]
    nearest = [_means("nearest_task", s) for s in seeds]
    done, steps = (sum(values) / len(seeds) for values in zip(*assignment, strict=True))
    nearest_done, nearest_steps = (sum(values) / len(seeds) for values in zip(*nearest, strict=True))
    assert done > nearest_done
    assert done >= 9.9  # of 10
    assert steps < 0.8 * nearest_steps


@pytest.mark.parametrize("n_agents, num_tasks", [(3, 10), (5, 3)])
def test_no_two_robots_share_a_task_on_the_scenario(n_agents, num_tasks):
    env = make_task("task_allocation", num_envs=8, n_agents=n_agents, seed=4, num_tasks=num_tasks, max_steps=60)
    env.reset(seed=4)
    expert = EXPERTS.get("assignment")(env.action_space, 0)
    assert isinstance(expert, AssignmentExpert)
    for _ in range(40):
        state = env.state()
        assigned, heading, _ = expert.plan(state)
        open_ = state["task_open"]
        for e in range(env.num_envs):
            picked = [int(k) for k in assigned[e] if k >= 0]
            assert len(picked) == len(set(picked))
            assert all(open_[e, k] for k in picked)
            # As many robots assigned as can be (every task here is reachable at the start).
            assert len(picked) <= min(n_agents, int(open_[e].sum()))
        assert bool((heading[assigned >= 0] == assigned[assigned >= 0]).all())
        env.step(expert.act(state))
