"""Shortest paths around axis-aligned boxes, batched over environments (task_allocation's experts).

A robot of radius r among boxes is a point among the boxes grown by r: the paths here are those
of the robot's centre on a visibility graph, one per environment, whose nodes are

- the N robots, the T tasks, and
- the 4 corners of every box inflated by `r + margin` (the margin keeps the robot off the box's
  surface), pushed out by a further `CORNER_PUSH` on both axes so that a segment from corner to
  corner along an inflated edge lies just outside the box and counts as clear.

A corner strictly inside another inflated box, or outside the square the robot's centre can reach
(`[-(arena_size - r), arena_size - r]^2`: VMAS clamps the centre there), is unusable: it has no
edges. Two nodes are joined when the straight segment between them does not pass through the
open interior of any inflated box (grazing an edge or a corner is allowed), with its length as
weight. The boxes are grown by a square of `r + margin` (the Minkowski sum with a square, not a
disk), so the paths keep a little more than `margin` off the boxes at their corners. Robots are
sources only: no edge leads into a robot's node, so no path passes through another robot's
position (a free point: it would never be a shortcut) and the robots do not block each other.

A robot (or task) may lie inside an inflated box: VMAS lets robots press against a box, which
puts their centre within `r + margin` of its surface. For the segments from such a node the box
is grown only to just under the node's own clearance (its L-infinity distance to the box), so the
robot can still leave along or away from the face it touches, but not through the box.

All-pairs shortest paths by Floyd-Warshall over `[B, V, V]` with a next-hop table (a loop over
the V nodes, vectorized over the environments). As the robots are sources only, the graph of the
tasks and corners (`V - N` nodes) is solved alone, once per layout (`ShortestPaths` caches it per
environment until its tasks or boxes change), and each robot joins it with one min-plus step over
its own edges: the same distances and next hops as Floyd-Warshall over the whole graph, at the
cost of `[B, N, V]` per step.

A task no usable path reaches from a robot (walled in by boxes and the arena's edge, or behind a
gap narrower than the robot plus the margins, though the robot might squeeze through) has length
`inf` from it: callers treat such a (robot, task) pair as not assignable.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch
from torch import Tensor

CORNER_PUSH = 1e-3  # corners sit this far outside their inflated box, on both axes
CLEAR_TOLERANCE = 1e-6  # a segment passes through a box only if more than this length of it is inside
CLEARANCE_SLACK = 1e-6  # a node inside an inflated box sees that box grown to this less than its clearance
PARALLEL_SCALE = 1e30  # stands in for 1 / |d| on an axis the segment does not move along
CORNER_SIGNS = ((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0))


class RobotTaskPaths(NamedTuple):
    """Shortest paths from every robot to every task, per environment.

    - `length [B, N, T]`: path length (`inf` where the task cannot be reached from the robot);
    - `waypoint [B, N, T, 2]`: the first node after the robot on that path (a corner, or the task
      itself when it is in sight); the robot's own position where the task is unreachable;
    - `next_waypoint [B, N, T, 2]`: the node after `waypoint` (the task again when `waypoint` is
      the task), for a robot that has reached its waypoint; the robot's position where unreachable.
    """

    length: Tensor
    waypoint: Tensor
    next_waypoint: Tensor


class StaticGraph(NamedTuple):
    """The tasks-and-corners part of the visibility graph, solved: `points [B, S, 2]` (the T tasks,
    then the 4 O corners), `usable [B, S]`, `distance [B, S, S]` and `next_hop [B, S, S]` (indices
    into `points`) from `floyd_warshall`."""

    points: Tensor
    usable: Tensor
    distance: Tensor
    next_hop: Tensor


def segment_crosses_box(
    start: Tensor, end: Tensor, centre: Tensor, half: Tensor, tolerance: float = CLEAR_TOLERANCE
) -> Tensor:
    """Whether each segment `start -> end` passes through the open interior of the axis-aligned
    rectangle of `centre` and half extents `half` (>= 0), for tensors `[..., 2]` that broadcast
    together; returns `[...]` bool.

    Slab (Liang-Barsky) clipping: on each axis the segment `start + t (end - start)` is strictly
    inside the slab `|x - centre| < half` for `t` in `(u - w, u + w)`, `u = (centre - start) / d`,
    `w = half / |d|`; it crosses the rectangle where the two intervals and `[0, 1]` overlap. A segment
    parallel to an axis is inside that slab for every `t` or for none. Strict: a segment that only
    touches the boundary (runs along an edge, grazes a corner) does not cross, nor does one with at
    most `tolerance` of its length inside.
    """
    delta = end - start  # the segments' own tensors: small where start and end broadcast over the boxes
    parallel = delta == 0
    inverse = torch.where(parallel, torch.zeros_like(delta), 1.0 / torch.where(parallel, torch.ones_like(delta), delta))
    # On a parallel axis `u = 0` and `w = (half - |centre - start|) * PARALLEL_SCALE`: the interval is
    # everything (inside the slab) or empty (outside it, or on its boundary), without a branch.
    scale = torch.where(parallel, torch.full_like(delta, PARALLEL_SCALE), inverse.abs())
    offset = centre - start
    middle = offset * inverse
    spread = (half - offset.abs() * parallel) * scale
    enter = (middle - spread).amax(dim=-1).clamp_min(0.0)
    leave = (middle + spread).amin(dim=-1).clamp_max(1.0)
    return (leave - enter) * delta.norm(dim=-1) > tolerance


def inflated_corners(boxes: Tensor, half: Tensor, push: float = CORNER_PUSH) -> Tensor:
    """`[B, 4 O, 2]` corners of the boxes at `boxes [B, O, 2]` with half extents `half [B, O, 2]`
    (already inflated), pushed out by `push` on both axes; box k's corners are rows 4k..4k+3."""
    signs = torch.tensor(CORNER_SIGNS, dtype=boxes.dtype, device=boxes.device)  # [4, 2]
    corners = boxes.unsqueeze(2) + signs * (half.unsqueeze(2) + push)  # [B, O, 4, 2]
    return corners.flatten(1, 2)


def box_clearance(points: Tensor, boxes: Tensor, half: Tensor) -> Tensor:
    """`[B, P, O]` L-infinity distance from `points [B, P, 2]` to the boxes at `boxes [B, O, 2]`
    with half extents `half [B, O, 2]`: how far the box can grow (by a square) before the point
    is inside it; negative inside the box itself."""
    return ((points.unsqueeze(2) - boxes.unsqueeze(1)).abs() - half.unsqueeze(1)).amax(dim=-1)


def visible(sources: Tensor, targets: Tensor, boxes: Tensor, half: Tensor, inflation: Tensor) -> Tensor:
    """`[B, P, Q]` whether the segment from each of `sources [B, P, 2]` to each of `targets [B, Q, 2]`
    is clear of the boxes: centres `boxes [B, O, 2]`, half extents `half [B, O, 2]` (the real box),
    grown by `inflation [B]` — but for a segment with an endpoint closer than that to a box
    (L-infinity), grown only to just under that endpoint's clearance (see the module docstring)."""
    b, p, q = sources.shape[0], sources.shape[1], targets.shape[1]
    if not boxes.shape[1]:
        return torch.ones(b, p, q, dtype=torch.bool, device=sources.device)
    from_source = box_clearance(sources, boxes, half) - CLEARANCE_SLACK  # [B, P, O]
    from_target = box_clearance(targets, boxes, half) - CLEARANCE_SLACK  # [B, Q, O]
    grow = torch.minimum(from_source.unsqueeze(2), from_target.unsqueeze(1))  # [B, P, Q, O]
    grow = torch.minimum(grow, inflation.view(b, 1, 1, 1)).unsqueeze(-1)  # [B, P, Q, O, 1]
    start, end = sources[:, :, None, None], targets[:, None, :, None]  # [B, P, 1, 1, 2], [B, 1, Q, 1, 2]
    crosses = segment_crosses_box(start, end, boxes[:, None, None], half[:, None, None] + grow)  # [B, P, Q, O]
    return ~crosses.any(dim=-1)


def floyd_warshall(weights: Tensor) -> tuple[Tensor, Tensor]:
    """All-pairs shortest paths of the graphs `weights [B, V, V]` (`inf`: no edge; non-negative,
    directed: row i, column j is the edge i -> j).

    Returns `distance [B, V, V]` (`inf` where unreachable) and `next_hop [B, V, V]` (long): the
    node after i on a shortest path from i to j (j itself for an edge taken directly, i for i = j,
    -1 where unreachable). A path is replaced only by a strictly shorter one, through the
    intermediate nodes in index order, so ties are broken the same way every time.
    """
    b, v, _ = weights.shape
    distance = weights.clone()
    distance.diagonal(dim1=1, dim2=2).fill_(0.0)
    nodes = torch.arange(v, device=weights.device).view(1, 1, v).expand(b, v, v)
    next_hop = torch.where(distance.isfinite(), nodes, torch.full_like(nodes, -1))
    for k in range(v):  # a loop over the graph's nodes, not over environments
        through = distance[:, :, k : k + 1] + distance[:, k : k + 1, :]  # [B, V, V]
        shorter = through < distance
        distance = torch.where(shorter, through, distance)
        next_hop = torch.where(shorter, next_hop[:, :, k : k + 1].expand(b, v, v), next_hop)
    return distance, next_hop


def static_graph(tasks: Tensor, boxes: Tensor, half: Tensor, inflation: Tensor, reach: Tensor) -> StaticGraph:
    """The solved graph of the tasks `[B, T, 2]` and the corners of the boxes `[B, O, 2]` (half
    extents `half [B, O, 2]`) inflated by `inflation [B]`, for robot centres within
    `[-reach, reach]^2` (`reach [B]`)."""
    b, t = tasks.shape[:2]
    corners = inflated_corners(boxes, half + inflation.view(b, 1, 1))  # [B, 4 O, 2]
    # A corner is usable outside every other inflated box (it is outside its own by CORNER_PUSH)
    # and where a robot's centre can be.
    inside = (box_clearance(corners, boxes, half) < inflation.view(b, 1, 1)).any(dim=-1)  # [B, 4 O]
    in_arena = (corners.abs() <= reach.view(b, 1, 1)).all(dim=-1)
    usable = torch.cat([torch.ones(b, t, dtype=torch.bool, device=tasks.device), ~inside & in_arena], dim=1)
    points = torch.cat([tasks, corners], dim=1)  # [B, S, 2]
    edge = visible(points, points, boxes, half, inflation) & usable.unsqueeze(2) & usable.unsqueeze(1)
    length = torch.cdist(points, points)
    distance, next_hop = floyd_warshall(torch.where(edge, length, torch.full_like(length, math.inf)))
    return StaticGraph(points, usable, distance, next_hop)


def join_robots(
    pos: Tensor, graph: StaticGraph, boxes: Tensor, half: Tensor, inflation: Tensor, t: int
) -> RobotTaskPaths:
    """The robots at `pos [B, N, 2]` joined to the solved `graph` of the tasks (its first `t`
    nodes) and corners: each robot's path to a task is its best edge to a node of the graph plus
    that node's shortest path to the task (the direct edge to the task among them)."""
    b, n, _ = pos.shape
    points = graph.points
    s = points.shape[1]
    edge = visible(pos, points, boxes, half, inflation) & graph.usable.unsqueeze(1)  # [B, N, S]
    first_leg = torch.where(edge, torch.cdist(pos, points), torch.full((b, n, s), math.inf, device=pos.device))
    total = first_leg.unsqueeze(-1) + graph.distance[:, :, :t].unsqueeze(1)  # [B, N, S, T]
    length, first = total.min(dim=2)  # [B, N, T]: the first minimum, so ties go to the lowest node
    reachable = length.isfinite()
    task_nodes = torch.arange(t, device=pos.device)
    second = graph.next_hop.flatten(1).gather(1, (first * s + task_nodes).flatten(1)).view(b, n, t)

    def at(index: Tensor) -> Tensor:
        where = points.gather(1, index.clamp_min(0).flatten(1).unsqueeze(-1).expand(-1, -1, 2)).view(b, n, t, 2)
        return torch.where(reachable.unsqueeze(-1), where, pos.unsqueeze(2).expand(b, n, t, 2))

    return RobotTaskPaths(length, at(first), at(second))


class ShortestPaths:
    """Robot-to-task shortest paths around task_allocation's boxes (see the module docstring),
    with the tasks-and-corners graph of each environment kept until its layout changes.

    `margin`: clearance from the boxes beyond the robot's radius; `arena_size`: the arena is
    `[-arena_size, arena_size]^2` (`team_state()` does not carry it; the scenario's default is 1),
    used unless the state has an `arena_size [B]` of its own.
    """

    def __init__(self, margin: float = 0.02, arena_size: float = 1.0) -> None:
        self.margin = margin
        self.arena_size = arena_size
        self._layout: tuple[Tensor, ...] | None = None
        self._graph: StaticGraph | None = None

    def __call__(self, state: dict[str, Tensor]) -> RobotTaskPaths:
        """Paths for task_allocation's `state` (`team_state()`: `pos [B, N, 2]`, `tasks [B, T, 2]`,
        `boxes [B, O, 2]`, `box_size [B, O, 2]`, `agent_radius [B]`). Closed tasks get paths like
        the others (the caller masks them). Returns `RobotTaskPaths` (`[B, N, T]`, `[B, N, T, 2]`)."""
        pos, tasks, boxes = state["pos"], state["tasks"], state["boxes"]
        b = pos.shape[0]
        radius = state["agent_radius"].to(pos.dtype)
        half = state["box_size"].to(pos.dtype) / 2
        inflation = radius + self.margin
        arena = state["arena_size"].to(pos.dtype) if "arena_size" in state else torch.full_like(radius, self.arena_size)
        graph = self._static(tasks, boxes, half, inflation, arena - radius)
        return join_robots(pos, graph, boxes, half, inflation.view(b), tasks.shape[1])

    def _static(self, tasks: Tensor, boxes: Tensor, half: Tensor, inflation: Tensor, reach: Tensor) -> StaticGraph:
        """The solved static graphs `[B, ...]`, rebuilt for the environments whose tasks, boxes,
        sizes or radius differ from the last call's (all of them when the shapes differ)."""
        layout = (tasks, boxes, half, inflation, reach)
        old = self._layout
        if (
            old is None
            or self._graph is None
            or any(a.shape != c.shape or a.device != c.device for a, c in zip(layout, old, strict=True))
        ):
            self._graph = static_graph(*layout)
        else:
            changed = torch.zeros(tasks.shape[0], dtype=torch.bool, device=tasks.device)
            for new, was in zip(layout, old, strict=True):
                changed |= (new != was).reshape(len(new), -1).any(dim=1)
            if bool(changed.any()):
                rows = changed.nonzero().squeeze(1)
                fresh = static_graph(*(x[rows] for x in layout))
                graph = StaticGraph(*(kept.clone() for kept in self._graph))
                for kept, value in zip(graph, fresh, strict=True):
                    kept[rows] = value
                self._graph = graph
        self._layout = tuple(x.clone() for x in layout)
        return self._graph


def robot_task_paths(state: dict[str, Tensor], margin: float = 0.02, arena_size: float = 1.0) -> RobotTaskPaths:
    """`ShortestPaths(margin, arena_size)(state)` without a cache: robot-to-task path lengths
    `[B, N, T]` and first and second waypoints `[B, N, T, 2]` around the boxes of `state`."""
    return ShortestPaths(margin, arena_size)(state)
