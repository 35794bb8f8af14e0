"""`CoverageEnv`: robots on a waypoint graph visit points of interest within a step limit
(Tolstaya, Paulos, Kumar, Ribeiro, "Multi-Robot Coverage and Exploration using Spatial Graph
Neural Networks"). Pure torch, batched over B environments; no Python loop over robots, nodes or
environments in a step.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor

from swarmgnn.core.env import Observation, StepResult
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.spaces import EdgeChoiceActions
from swarmgnn.envs.coverage.claims import resolve_claims
from swarmgnn.envs.coverage.graph import CANDIDATES, CoverageGraphBuilder, WindowPool, candidate_nodes
from swarmgnn.graphs.hops import multi_source_hops

METRICS = ("coverage", "covered", "points", "steps_to_full_coverage", "redundant_visits")
PLAN_TARGETS = ("known", "all")


class CoverageEnv:
    """B environments, each a window of a waypoint graph with N robots on its nodes.

    Episode start (the original's): a window drawn from the pool; the robots on distinct nodes among
    the `start_density * N` nearest (by hops, whole hop rings) to a random node; `poi_fraction` of
    the window's waypoints drawn as points of interest, those under a robot counted visited.
    A step: each robot picks one of its candidates (`EdgeChoiceActions(5)`: slot 0 stays, slots 1..
    are its node's motion edges; a slot past its last candidate stays); conflicts resolve by
    `claims.resolve_claims`. Reward: the points of interest first visited in the step, the same for
    every robot (team-shared) `[B, N]`. Terminated when all are visited; truncated at `max_steps`.

    Exploration (`exploration=True`): a waypoint is known once a robot has been within
    `sense_range` metres of it; only known waypoints are in the observation, with a frontier flag.
    The experts plan over known unvisited waypoints (`plan_targets="known"`, the original's) or all
    of them (`"all"`, omniscient), within `horizon` hops (None: unlimited).

    Metrics at episode ends: `coverage` (fraction of the episode's points of interest visited),
    `covered` and `points` (their counts), `steps_to_full_coverage` (the step all were visited,
    `max_steps` when never), `redundant_visits` (robots arriving on a point of interest that was
    already visited, and extra robots arriving on one together).

    Args:
        pool: the windows (`WindowPool`). num_envs: B. n_agents: N. max_steps: episode length.
        poi_fraction, start_density, exploration, sense_range, horizon, plan_targets: as above.
    """

    def __init__(
        self,
        pool: WindowPool,
        num_envs: int,
        n_agents: int,
        device: str | torch.device = "cpu",
        seed: int = 0,
        max_steps: int = 50,
        poi_fraction: float = 0.5,
        start_density: int = 5,
        exploration: bool = False,
        sense_range: float = 20.0,
        horizon: int | None = None,
        plan_targets: str = "known",
    ) -> None:
        self.device = torch.device(device)
        self.pool = pool
        self.num_envs, self.n_agents, self.max_steps = num_envs, n_agents, max_steps
        smallest = int(pool.sizes.min())
        if n_agents > smallest:
            raise ConfigError("task.n_agents", f"{n_agents} robots on a window of {smallest} waypoints; allowed: <= it")
        self.poi_fraction, self.start_density = float(poi_fraction), int(start_density)
        self.exploration, self.sense_range = exploration, float(sense_range)
        self.horizon = -1 if horizon is None else int(horizon)
        self.plan_targets = PLAN_TARGETS.index(plan_targets)
        self.action_space = EdgeChoiceActions(CANDIDATES)
        self.metric_names = METRICS
        self.graph_builder = CoverageGraphBuilder(pool, max_steps, exploration)
        self.generator = torch.Generator(device=self.device).manual_seed(seed)
        b, m = num_envs, pool.max_nodes
        self.window = torch.zeros(b, dtype=torch.long, device=self.device)
        self.robot_node = torch.zeros(b, n_agents, dtype=torch.long, device=self.device)
        self.unvisited = torch.zeros(b, m, dtype=torch.bool, device=self.device)
        self.known = torch.zeros(b, m, dtype=torch.bool, device=self.device)
        self.poi = torch.zeros(b, m, dtype=torch.bool, device=self.device)
        self._steps = torch.zeros(b, dtype=torch.long, device=self.device)
        self._return = torch.zeros(b, device=self.device)
        self._redundant = torch.zeros(b, device=self.device)
        self._full_at = torch.full((b,), max_steps, dtype=torch.long, device=self.device)

    # --- views -------------------------------------------------------------------------
    def _observe(self) -> Observation:
        return {
            "window": self.window.clone(),
            "unvisited": self.unvisited & self.known,
            "known": self.known.clone(),
            "robot_node": self.robot_node.clone(),
            "step": self._steps.clone(),
        }

    def state(self) -> dict[str, Tensor]:
        """What the experts see (padded per environment, local node ids): `node_pos [B, M, 2]`,
        `node_valid [B, M]`, `neighbors [B, M, 4]`, `robot_node [B, N]`, `pos [B, N, 2]` (the robots'),
        `unvisited [B, M]` (all unvisited points of interest, known or not), `known [B, M]`,
        `candidate_nodes [B, N, 5]`, `step`, `steps_left`, `horizon` (-1: unlimited) and `plan_targets`
        (0: known, 1: all) `[B]`."""
        pool, w = self.pool, self.window
        neighbors = pool.neighbors[w]
        node_pos = pool.pos[w]
        full = torch.ones_like(self._steps)
        return {
            "node_pos": node_pos,
            "node_valid": pool.valid[w],
            "neighbors": neighbors,
            "robot_node": self.robot_node,
            "pos": node_pos.gather(1, self.robot_node.unsqueeze(-1).expand(-1, -1, 2)),
            "unvisited": self.unvisited,
            "known": self.known,
            "candidate_nodes": candidate_nodes(neighbors, self.robot_node),
            "step": self._steps,
            "steps_left": self.max_steps - self._steps,
            "horizon": full * self.horizon,
            "plan_targets": full * self.plan_targets,
        }

    def get_state(self) -> dict[str, Any]:
        """The episode variables `[B, ...]`, counters, running sums and the generator's state (copies)."""
        return {
            "window": self.window.clone(),
            "robot_node": self.robot_node.clone(),
            "unvisited": self.unvisited.clone(),
            "known": self.known.clone(),
            "poi": self.poi.clone(),
            "steps": self._steps.clone(),
            "return": self._return.clone(),
            "redundant": self._redundant.clone(),
            "full_at": self._full_at.clone(),
            "generator": self.generator.get_state(),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Continue from `get_state()` of an env of the same spec."""
        if tuple(state["robot_node"].shape) != tuple(self.robot_node.shape):
            have, need = tuple(state["robot_node"].shape), tuple(self.robot_node.shape)
            raise ValueError(f"a state of (B, N) = {have}; this env has {need}")
        for name in ("window", "robot_node", "unvisited", "known", "poi"):
            setattr(self, name, state[name].to(self.device).clone())
        self._steps = state["steps"].to(self.device).clone()
        self._return = state["return"].to(self.device).clone()
        self._redundant = state["redundant"].to(self.device).clone()
        self._full_at = state["full_at"].to(self.device).clone()
        self.generator.set_state(state["generator"])

    # --- episodes ------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> Observation:
        if seed is not None:
            self.generator.manual_seed(seed)
        self._start(torch.arange(self.num_envs, device=self.device))
        return self._observe()

    def _uniform(self, *shape: int) -> Tensor:
        return torch.rand(shape, generator=self.generator, device=self.device)

    def _start(self, envs: Tensor) -> None:
        """New episodes in environments `envs` `[R]`."""
        pool, r = self.pool, envs.numel()
        n = self.n_agents
        window = (self._uniform(r) * pool.valid.shape[0]).long().clamp_max(pool.valid.shape[0] - 1)
        valid = pool.valid[window]  # [R, M]
        neighbors = pool.neighbors[window]
        sizes = pool.sizes[window]
        # Start region: whole hop rings around a random node until they hold start_density * N nodes.
        root = torch.where(valid, self._uniform(r, valid.shape[1]), -1.0).argmax(1)
        rows = torch.arange(r, device=self.device).unsqueeze(1)
        at_root = torch.zeros_like(valid)
        at_root[rows.squeeze(1), root] = True
        hops = multi_source_hops(neighbors, valid, at_root)  # [R, M]
        need = torch.clamp(sizes, max=self.start_density * n)
        radius = hops.sort(1).values.gather(1, (need - 1).unsqueeze(1))  # the ring that reaches `need` nodes
        region = hops <= radius
        starts = torch.where(region, self._uniform(*region.shape), -1.0).topk(n, dim=1).indices  # distinct
        # Points of interest: a uniform poi_fraction of the window's waypoints.
        want = (self.poi_fraction * sizes.double()).floor().long()
        score = torch.where(valid, self._uniform(*valid.shape), 2.0)
        rank = score.argsort(1).argsort(1)
        poi = rank < want.unsqueeze(1)
        unvisited = poi.clone()
        unvisited[rows, starts] = False
        self.window[envs] = window
        self.robot_node[envs] = starts
        self.poi[envs] = unvisited
        self.unvisited[envs] = unvisited
        self.known[envs] = self._sensed(window, starts, valid) if self.exploration else valid
        self._steps[envs] = 0
        self._return[envs] = 0.0
        self._redundant[envs] = 0.0
        self._full_at[envs] = self.max_steps

    def _sensed(self, window: Tensor, robot_node: Tensor, valid: Tensor) -> Tensor:
        """`[R, M]` waypoints within `sense_range` of a robot."""
        node_pos = self.pool.pos[window]  # [R, M, 2]
        robot_pos = node_pos.gather(1, robot_node.unsqueeze(-1).expand(-1, -1, 2))  # [R, N, 2]
        near = torch.cdist(robot_pos, node_pos) <= self.sense_range + 1e-4  # [R, N, M]
        return near.any(1) & valid

    # --- step ----------------------------------------------------------------------------
    def step(self, actions: Tensor) -> StepResult:
        """Step all B environments with `actions [B, N]`, each robot's candidate slot."""
        neighbors = self.pool.neighbors[self.window]
        cand = candidate_nodes(neighbors, self.robot_node)
        slot = actions.to(self.device).long().clamp(0, CANDIDATES - 1).unsqueeze(-1)
        target = cand.gather(-1, slot).squeeze(-1)
        target = torch.where(target >= 0, target, self.robot_node)
        moved_from = self.robot_node
        self.robot_node = resolve_claims(moved_from, target, self.pool.max_nodes)

        arrived = self.robot_node != moved_from  # [B, N]
        on_poi = self.poi.gather(1, self.robot_node)
        fresh = self.unvisited.gather(1, self.robot_node)
        b = self.num_envs
        newly = torch.zeros_like(self.unvisited)
        newly.scatter_(1, self.robot_node, fresh)
        gained = newly.sum(1).float()  # [B]
        # Redundant: arrivals on a point already visited, and all but one of the arrivals on a new one.
        redundant = (arrived & on_poi & ~fresh).sum(1) + (arrived & fresh).sum(1) - gained.long()
        self.unvisited &= ~newly
        if self.exploration:
            self.known |= self._sensed(self.window, self.robot_node, self.pool.valid[self.window])
        self._steps += 1
        self._return += gained
        self._redundant += redundant.float()
        finished = ~self.unvisited.any(1)
        self._full_at = torch.where(finished & (self._full_at == self.max_steps), self._steps, self._full_at)
        terminated = finished
        truncated = (self._steps >= self.max_steps) & ~terminated
        reward = gained.unsqueeze(1).expand(b, self.n_agents).clone()
        final_obs = self._observe()
        info: dict[str, Tensor] = {"team_reward": gained}
        done = terminated | truncated
        if bool(done.any()):
            info["episode_return"] = self._return.clone()
            points = self.poi.sum(1).float()
            covered = points - (self.unvisited & self.poi).sum(1).float()
            info["metric/coverage"] = covered / points.clamp_min(1.0)
            info["metric/covered"] = covered
            info["metric/points"] = points
            info["metric/steps_to_full_coverage"] = self._full_at.float()
            info["metric/redundant_visits"] = self._redundant.clone()
            self._start(done.nonzero().flatten())
            obs = self._observe()
        else:
            obs = final_obs
        return StepResult(obs, reward, terminated, truncated, final_obs, info)
