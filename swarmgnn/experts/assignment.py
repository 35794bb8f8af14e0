"""task_allocation's assignment expert: an optimal robot-to-open-task assignment by path length
around the boxes, re-solved every step.

Each step, per environment: the cost of robot n doing open task t is the length of its shortest
path around the inflated boxes (`swarmgnn.experts.paths`); a minimum-total-cost assignment gives
each robot at most one open task and each open task at most one robot (as many pairs as there
are robots or open tasks reachable, whichever is fewer). A robot left without a task (more robots
than open tasks) heads for its nearest open task by path length; with no task open, it brakes
where it is (see `AssignmentExpert` for tasks no path reaches). Every robot drives at the first
waypoint of its path (the next one once it is within `reach` of it, so it does not stop at the
corners), with `GoalSeekingExpert.push_toward`.

Re-solving every step is stable: a robot moving along its shortest path shortens its own cost by
its step and any other path by at most that, so the assignment stays optimal while the robots
follow it (ideally: VMAS contacts and braking aside); exact ties are broken the same way every
time (see `assign`).
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment
from torch import Tensor

from swarmgnn.core.spaces import ActionSpace
from swarmgnn.experts.baselines import GoalSeekingExpert
from swarmgnn.experts.paths import RobotTaskPaths, ShortestPaths

TIE_BREAK = 1e-9  # per-pair perturbation scale (float64), far under float32 resolution of the costs


def assign(cost: Tensor, valid: Tensor) -> Tensor:
    """An optimal assignment of robots to tasks per environment: task index `[B, N]` (long) per
    robot, -1 for none.

    `cost [B, N, T]`: the cost of robot n doing task t (`inf` or nan: it cannot); `valid [B, T]`:
    the tasks that may be assigned (the open ones). Each robot gets at most one task and each task
    at most one robot; the assignment has as many pairs as it can (the largest matching over the
    finite costs of valid tasks) and, among those, the least total cost. Invalid pairs get a large
    finite cost (larger than any sum of the valid ones) so the rectangular solver works on a full
    matrix; a robot that ends up on one of them gets -1.

    Ties: among assignments of equal total cost (to float32 precision), the solver sees the costs
    in float64 plus `TIE_BREAK * (t + 1) * (N - n)` per pair, a fixed rule favouring low task
    indices for low robot indices, so equal costs resolve the same way every time.
    """
    b, n, t = cost.shape
    out = np.full((b, n), -1, dtype=np.int64)
    if t and n:
        costs = cost.detach().to("cpu", torch.float64).numpy()
        ok = np.isfinite(costs) & valid.detach().cpu().numpy()[:, None, :]
        finite = np.where(ok, costs, 0.0)
        big = 2.0 * (np.abs(finite).sum(axis=(1, 2)) + 1.0)  # [B]: more than any assignment of valid pairs
        robots, tasks = np.arange(n), np.arange(t)
        ties = TIE_BREAK * (tasks[None, :] + 1.0) * (n - robots[:, None])  # [N, T]
        matrices = np.where(ok, finite, big[:, None, None]) + ties
        # One solve per environment: neither torch nor scipy has a batched Hungarian / LAP solver, and
        # each problem is tiny (N x T), so the loop costs microseconds per environment.
        for e in np.flatnonzero(ok.any(axis=(1, 2))):
            rows, cols = linear_sum_assignment(matrices[e])
            keep = ok[e, rows, cols]
            out[e, rows[keep]] = cols[keep]
    return torch.from_numpy(out).to(cost.device)


class AssignmentExpert(GoalSeekingExpert):
    """Optimal assignment of robots to open tasks by path length around the boxes, re-solved every
    step (see the module docstring).

    `deadband`, `lookahead`, `gain`: goal-seeking's, for `push_toward` (grid pushes, or forces with
    continuous actions); `margin`: clearance kept from the boxes beyond the robot's radius;
    `tight_margin`: the smaller clearance tried for the open tasks a robot cannot reach with
    `margin` (behind a gap the full margin closes; None: never); `arena_size`: the scenario's (the
    state does not carry it); `reach`: a robot this close to its waypoint heads for the next one (at
    least `deadband * sqrt(2)`, where goal-seeking's braking leaves a robot at worst).

    A robot that can reach no open task even with `tight_margin` (the task is walled in by boxes
    and the arena's edge, as far as square-inflated boxes tell) drives straight at its nearest open
    task as `nearest_task` does, leaving it to the physics to slide it along the boxes.
    """

    def __init__(
        self,
        action_space: ActionSpace,
        deadband: float = 0.01,
        lookahead: float = 0.1,
        gain: float = 10.0,
        margin: float = 0.02,
        tight_margin: float | None = 0.0,
        arena_size: float = 1.0,
        reach: float = 0.05,
    ) -> None:
        super().__init__(action_space, deadband=deadband, lookahead=lookahead, gain=gain)
        self.paths = ShortestPaths(margin=margin, arena_size=arena_size)
        self.tight_paths = None if tight_margin is None else ShortestPaths(margin=tight_margin, arena_size=arena_size)
        self.reach = reach

    def robot_task_paths(self, state: dict[str, Tensor]) -> RobotTaskPaths:
        """Paths `[B, N, T]` with `margin`, and with `tight_margin` for the (robot, open task) pairs
        `margin` leaves unreachable (computed only for the environments that have such a pair)."""
        paths = self.paths(state)
        stuck = ~paths.length.isfinite() & state["task_open"].unsqueeze(1)  # [B, N, T]
        if self.tight_paths is None or not bool(stuck.any()):
            return paths
        rows = stuck.flatten(1).any(dim=1).nonzero().squeeze(1)  # only the environments that need it
        tight = self.tight_paths({key: value[rows] for key, value in state.items()})
        use = stuck[rows] & tight.length.isfinite()  # [b', N, T]
        merged = []
        for new, old in zip(tight, paths, strict=True):
            value = old.clone()
            value[rows] = torch.where(use.view(*use.shape, *([1] * (new.dim() - 3))), new, old[rows])
            merged.append(value)
        return RobotTaskPaths(*merged)

    def plan(self, state: dict[str, Tensor]) -> tuple[Tensor, Tensor, RobotTaskPaths]:
        """This step's plan for `state` (task_allocation's `team_state()`): the assigned open task
        `[B, N]` (-1 for none: no two robots share one), the task each robot heads for along its
        path `[B, N]` (the assigned one, else its nearest open one by path length, -1 where it can
        reach none) and the paths (`RobotTaskPaths`, `[B, N, T]`)."""
        paths = self.robot_task_paths(state)
        task_open = state["task_open"]
        assigned = assign(paths.length, task_open)
        open_length = paths.length.masked_fill(~task_open.unsqueeze(1), float("inf"))
        nearest_length, nearest = open_length.min(dim=-1)  # [B, N]
        nearest = torch.where(nearest_length.isfinite(), nearest, torch.full_like(nearest, -1))
        heading = torch.where(assigned >= 0, assigned, nearest)
        return assigned, heading, paths

    def act(self, state: dict[str, Tensor]) -> Tensor:
        """Actions (as `push_toward` gives them) driving every robot along its path; a robot with
        no reachable open task straight at its nearest one; with none open, braking."""
        _, heading, paths = self.plan(state)
        pos, tasks, task_open = state["pos"], state["tasks"], state["task_open"]
        index = heading.clamp_min(0).view(*heading.shape, 1, 1).expand(-1, -1, 1, 2)  # [B, N, 1, 2]
        waypoint = paths.waypoint.gather(2, index).squeeze(2)  # [B, N, 2]
        after = paths.next_waypoint.gather(2, index).squeeze(2)
        near = (waypoint - pos).norm(dim=-1, keepdim=True) <= self.reach
        target = torch.where(near, after, waypoint)
        straight = torch.cdist(pos, tasks).masked_fill(~task_open.unsqueeze(1), float("inf")).argmin(dim=-1)
        fallback = tasks.gather(1, straight.unsqueeze(-1).expand(-1, -1, 2))  # [B, N, 2]
        fallback = torch.where(task_open.any(dim=-1).view(-1, 1, 1), fallback, pos)  # none open: brake
        target = torch.where((heading >= 0).unsqueeze(-1), target, fallback)
        return self.push_toward(target, state)
