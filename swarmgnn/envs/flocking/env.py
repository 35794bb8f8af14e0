"""`PointFlockingEnv`: N acceleration-controlled point masses learning to flock (Tolstaya et al., CoRL 2019).

Pure torch, batched over B environments; no loop over robots or environments in a step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import torch
from torch import Tensor

from swarmgnn.core.components import TaskConfig
from swarmgnn.core.config import setting
from swarmgnn.core.env import Observation, StepResult
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.spaces import ContinuousActions
from swarmgnn.envs.flocking.features import (
    AGGREGATIONS,
    OBS_DIM,
    NeighbourSums,
    aggregate,
    is_connected,
    nearest_distances,
    neighbour_sums,
    velocity_variance,
)
from swarmgnn.envs.flocking.graph import FlockingGraphBuilder, comm_edges
from swarmgnn.envs.flocking.reset import RESET_SCALINGS, sample_initial_state
from swarmgnn.graphs.delayed import DelayedAggregation

DTYPES = ("float32", "float64")
REWARDS = ("team", "own")
METRICS = ("cost", "final_velocity_variance", "min_spacing", "mean_spacing", "connected", "collisions")


class PointFlockingEnv:
    """B environments of N point masses in 2D, state `[px, py, vx, vy]` per robot.

    Dynamics (double integrator, as the original code): with `a = accel_scale * clip(action, -1, 1)`,
    `p += v dt + a dt^2 / 2`, `v += a dt`; with `speed_limit` the speed is then capped at `v_max`
    (off by default: `v_max` only bounds the initial velocities).

    Observation `{"x" [B, N, K*6], "pos" [B, N, 2]}`: the robot's local features
    `[dvx, dx/d^4, dx/d^2, dvy, dy/d^4, dy/d^2]` (own minus neighbour's, summed over the
    neighbours strictly within `comm_radius` as gym-flock does, or averaged with
    `features="mean"`) passed through K levels of delayed aggregation (`swarmgnn.graphs.delayed`,
    reset with each episode), and the positions (for the graph builder). With `velocity_feature`
    each level k also carries `v_i - m_k` (K*8 features), the robot's velocity minus `m_k`, the
    delayed aggregation of the velocities (the mean velocity of the robots k hops away, k steps
    old; zero at level 0): the robot's velocity relative to a wider neighbourhood's than the
    summed features give, still blind to a velocity the whole team shares (not in gym-flock; off
    by default). States are float32, or float64 with `dtype="float64"` (gym-flock computes in
    float64). Cost per step: var(vx) + var(vy) over the team. The reward `[B, N]` is minus the
    cost, the same for every robot (`reward="team"`), or each robot's own share of it
    (`reward="own"`): minus its squared deviation from the team's mean velocity,
    `-|v_i - mean_j v_j|^2`, whose mean over the robots is minus the cost. A robot that drifts
    away from the flock keeps paying its own deviation, which the team reward spreads over all N
    robots.

    Metrics at episode ends (`info["metric/<name>"]`): `cost` (sum over steps),
    `final_velocity_variance`, `min_spacing` and `mean_spacing` (nearest-neighbour distances at
    the last step), `connected` (1 if the final communication graph is connected),
    `collisions` (robot pairs closer than `collision_dist`, summed over steps).

    Args:
        num_envs: B. n_agents: N. levels: K of the delayed aggregation.
        comm_radius: r. v_max: bound of the initial velocities. dt: time step.
        accel_scale: acceleration of action 1. max_steps: episode length.
        features: "sum" or "mean" over the neighbours. reset_scaling: "density" (start disc of
            radius sqrt(N / 10)) or "reference" (gym-flock's N^(1/4)); see `reset.py`.
        dtype: "float32" or "float64". reward: "team" or "own" (above). velocity_feature: above.

    The settings arrive checked: `make_task("point_flocking", ...)` parses them through
    `PointFlockingTask`, whose bounds and rules (N >= 3, radius topology) are the env's.
    """

    def __init__(
        self,
        num_envs: int = 1,
        n_agents: int = 100,
        device: str | torch.device = "cpu",
        seed: int = 0,
        max_steps: int = 1000,
        comm_radius: float = 1.0,
        levels: int = 3,
        v_max: float = 3.0,
        dt: float = 0.01,
        accel_scale: float = 10.0,
        speed_limit: bool = False,
        collision_dist: float = 0.1,
        features: str = "sum",
        reset_scaling: str = "density",
        dtype: str = "float32",
        reward: str = "team",
        velocity_feature: bool = False,
    ) -> None:
        self.device = torch.device(device)
        self.num_envs, self.n_agents, self.max_steps = num_envs, n_agents, max_steps
        self.comm_radius, self.v_max, self.dt = float(comm_radius), float(v_max), float(dt)
        self.accel_scale, self.speed_limit, self.collision_dist = float(accel_scale), speed_limit, collision_dist
        self.features, self.reset_scaling, self.reward = features, reset_scaling, reward
        self.velocity_feature = velocity_feature
        self.dtype = {"float32": torch.float32, "float64": torch.float64}[dtype]
        self.action_space = ContinuousActions(2, -1.0, 1.0)
        self.metric_names = METRICS
        features_per_level = OBS_DIM + (2 if velocity_feature else 0)
        self.delay = DelayedAggregation(levels, num_envs, n_agents, features_per_level, self.device, dtype=self.dtype)
        self.graph_builder = FlockingGraphBuilder(node_dim=self.delay.out_dim, comm_radius=self.comm_radius)
        self.generator = torch.Generator(device=self.device).manual_seed(seed)
        self.pos = torch.zeros(num_envs, n_agents, 2, device=self.device, dtype=self.dtype)
        self.vel = torch.zeros_like(self.pos)
        self._edges = torch.zeros(2, 0, dtype=torch.long, device=self.device)
        # Close pairs are counted on the communication graph where it holds them all.
        self._close_dist = collision_dist if collision_dist <= self.comm_radius else 0.0
        self._sums = self._neighbour_sums()
        self._steps = torch.zeros(num_envs, dtype=torch.long, device=self.device)
        self._cost = torch.zeros(num_envs, device=self.device, dtype=self.dtype)
        self._collisions = torch.zeros(num_envs, device=self.device)

    def state(self) -> dict[str, Tensor]:
        """What the experts need: `pos`, `vel` `[B, N, 2]`; `comm_radius`, `accel_scale` `[B]`;
        `comm_edges` `[2, E]`, the communication graph of the current observation (neighbour j -> robot i);
        and the sums over those edges that the observation was built from (`features.neighbour_sums`),
        `comm_dv_sum` `[B, N, 2]` (`sum_j (v_i - v_j)`), `comm_grad_sum` `[B, N, 2]`
        (`sum_j grad_{p_i} U`, the potential's gradient) and `comm_feature_sum` `[B, N, 6]` (the
        local features summed over the neighbours)."""
        full = torch.full((self.num_envs,), 1.0, device=self.device, dtype=self.dtype)
        return {
            "pos": self.pos,
            "vel": self.vel,
            "comm_radius": full * self.comm_radius,
            "accel_scale": full * self.accel_scale,
            "comm_edges": self._edges,
            "comm_dv_sum": self._sums.dv,
            "comm_grad_sum": self._sums.grad,
            "comm_feature_sum": self._sums.features,
        }

    def get_state(self) -> dict[str, Any]:
        """`pos`, `vel` `[B, N, 2]`, the delayed levels (`delay`), the reset generator's state
        (`generator [S] uint8`), the step counters and the running cost and collision sums `[B]`,
        and the communication edges of the last observation (`edges [2, E]`). Copies."""
        return {
            "pos": self.pos.clone(),
            "vel": self.vel.clone(),
            "delay": self.delay.state_dict(),
            "generator": self.generator.get_state(),
            "steps": self._steps.clone(),
            "cost": self._cost.clone(),
            "collisions": self._collisions.clone(),
            "edges": self._edges.clone(),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Continue from `get_state()` of an env of the same spec."""
        if state["pos"].shape != self.pos.shape:
            have, need = tuple(state["pos"].shape[:2]), tuple(self.pos.shape[:2])
            raise ValueError(f"a state of (B, N) = {have}; this env has {need}")
        device = self.device
        self.pos = state["pos"].to(device).clone()
        self.vel = state["vel"].to(device).clone()
        self.delay.load_state_dict(state["delay"])
        self.generator.set_state(state["generator"])
        self._steps = state["steps"].to(device).clone()
        self._cost = state["cost"].to(device).clone()
        self._collisions = state["collisions"].to(device).clone()
        self._edges = state["edges"].to(device).clone()
        self._sums = self._neighbour_sums()

    def reset(self, seed: int | None = None) -> Observation:
        if seed is not None:
            self.generator.manual_seed(seed)
        pos, vel = self._draw(self.num_envs)
        return self.reset_to(pos, vel)

    def reset_to(self, pos: Tensor, vel: Tensor) -> Observation:
        """Start new episodes in all B environments from given positions and velocities `[B, N, 2]`
        (e.g. a recorded start of gym-flock's); the first observation."""
        if pos.shape != self.pos.shape or vel.shape != self.pos.shape:
            raise ConfigError("pos", f"expected [B, N, 2] = {tuple(self.pos.shape)}, got {tuple(pos.shape)}")
        self.pos = pos.to(device=self.device, dtype=self.dtype).clone()
        self.vel = vel.to(device=self.device, dtype=self.dtype).clone()
        self._steps.zero_()
        self._cost.zero_()
        self._collisions.zero_()
        self.delay.reset()
        return self._observe()

    def _draw(self, count: int) -> tuple[Tensor, Tensor]:
        return sample_initial_state(
            count,
            self.n_agents,
            self.v_max,
            self.comm_radius,
            comm_edges,
            self.generator,
            self.device,
            scaling=self.reset_scaling,
            dtype=self.dtype,
        )

    def _neighbour_sums(self) -> NeighbourSums:
        return neighbour_sums(self.pos, self.vel, self._edges, self._close_dist)

    def _observe(self) -> Observation:
        self._edges = comm_edges(self.pos, self.comm_radius)
        self._sums = self._neighbour_sums()
        return {"x": self._relative(self.delay.step(self._local_features(), self._edges)), "pos": self.pos}

    def _local_features(self) -> Tensor:
        """`[B, N, F]` level 0: the neighbour features, then the own velocity with `velocity_feature`."""
        x = aggregate(self._sums, self.features)
        return torch.cat([x, self.vel], dim=-1) if self.velocity_feature else x

    def _relative(self, levels: Tensor) -> Tensor:
        """The observation `[B, N, K*F]` of the delayed levels: with `velocity_feature`, each level's
        aggregated velocity `m_k` replaced by `v_i - m_k`, so no observation holds a velocity in the
        world frame (a policy that saw one could stop every robot at one absolute velocity)."""
        if not self.velocity_feature:
            return levels
        b, n = self.num_envs, self.n_agents
        split = levels.view(b, n, -1, self.delay.features)
        relative = torch.cat([split[..., :OBS_DIM], self.vel.unsqueeze(2) - split[..., OBS_DIM:]], dim=-1)
        return relative.view(b, n, -1)

    def step(self, actions: Tensor) -> StepResult:
        """Step all B environments with `actions [B, N, 2]` in [-1, 1]."""
        accel = actions.to(self.dtype).clamp(-1.0, 1.0) * self.accel_scale
        # gym-flock's order of operations, so float64 trajectories agree with it bit for bit
        self.pos = self.pos + self.vel * self.dt + accel * self.dt * self.dt * 0.5
        self.vel = self.vel + accel * self.dt
        if self.speed_limit:
            speed = self.vel.norm(dim=-1, keepdim=True)
            self.vel = self.vel * (self.v_max / speed.clamp_min(self.v_max))
        cost = velocity_variance(self.vel)
        if self.reward == "own":
            deviation = self.vel - self.vel.mean(dim=1, keepdim=True)
            reward = -(deviation * deviation).sum(-1)
        else:
            reward = (-cost).unsqueeze(1).expand(self.num_envs, self.n_agents)
        self._steps += 1
        self._cost += cost
        obs = self._observe()
        self._collisions += self._count_close_pairs()

        terminated = torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)
        truncated = self._steps >= self.max_steps
        info: dict[str, Tensor] = {"team_reward": -cost}
        final_obs = obs
        if bool(truncated.any()):
            info.update(self._episode_info())
            final_obs = {k: v.clone() for k, v in obs.items()}
            obs = self._reset_done(truncated)
        return StepResult(obs, reward, terminated, truncated, final_obs, info)

    def _count_close_pairs(self) -> Tensor:
        """`[B]` robot pairs with squared distance below collision_dist^2, each once."""
        if self.collision_dist <= self.comm_radius:
            return self._sums.close_pairs
        src, dst = comm_edges(self.pos, self.collision_dist)
        counts = torch.zeros(self.num_envs, dtype=torch.long, device=self.device)
        ordered = src < dst
        return counts.index_add_(0, dst[ordered] // self.n_agents, torch.ones_like(dst[ordered]))

    def _episode_info(self) -> dict[str, Tensor]:
        nearest = nearest_distances(self.pos)
        return {
            "episode_return": -self._cost.clone(),
            "metric/cost": self._cost.clone(),
            "metric/final_velocity_variance": velocity_variance(self.vel),
            "metric/min_spacing": nearest.min(dim=1).values,
            "metric/mean_spacing": nearest.mean(dim=1),
            "metric/connected": is_connected(self._edges, self.num_envs, self.n_agents).float(),
            "metric/collisions": self._collisions.clone(),
        }

    def _reset_done(self, done: Tensor) -> Observation:
        count = int(done.sum())
        pos, vel = self._draw(count)
        self.pos, self.vel = self.pos.clone(), self.vel.clone()
        self.pos[done], self.vel[done] = pos, vel
        self._steps[done] = 0
        self._cost[done] = 0.0
        self._collisions[done] = 0.0
        self._edges = comm_edges(self.pos, self.comm_radius)
        self._sums = self._neighbour_sums()
        return {"x": self._relative(self.delay.restart(done, self._local_features())), "pos": self.pos}


@dataclass
class PointFlockingTask(TaskConfig):
    """`task.options` of `point_flocking`; the communication radius r is the common `comm_range`."""

    name: ClassVar[str] = "point_flocking"
    description: ClassVar[str] = "CoRL'19 point-mass flocking (pure torch): align velocities, delayed K-hop levels"
    action_type: ClassVar[str] = "continuous"
    baselines: ClassVar[tuple[str, ...]] = ("random", "idle", "flocking_central")
    normalizing_expert: ClassVar[str] = "flocking_central"
    spec_defaults: ClassVar[dict[str, Any]] = {"topology": "radius", "comm_range": 1.0, "max_steps": 1000}

    levels: int = setting(3, "K, levels of delayed multi-hop aggregation", ge=1, le=64)
    v_max: float = setting(3.0, "bound of the initial velocities (and of the speed with speed_limit)", gt=0)
    dt: float = setting(0.01, "time step", gt=0)
    accel_scale: float = setting(10.0, "acceleration of action 1", gt=0)
    speed_limit: bool = setting(False, "cap the speed at v_max after every step")
    collision_dist: float = setting(0.1, "robot pairs closer than this count as a collision", ge=0)
    features: str = setting("sum", "neighbour features summed (gym-flock) or averaged", choices=AGGREGATIONS)
    reset_scaling: str = setting(
        "density", "start disc radius sqrt(N/10) (fixed density) or N^(1/4) (gym-flock's)", choices=RESET_SCALINGS
    )
    dtype: str = setting("float32", "float type of the state (float64 replays gym-flock exactly)", choices=DTYPES)
    reward: str = setting(
        "team", "every robot gets minus the team's cost, or minus its own velocity deviation", choices=REWARDS
    )
    velocity_feature: bool = setting(False, "each level also carries the velocity relative to the K-hop mean velocity")

    def check_task(self, spec: Any, path: str) -> None:
        if spec.topology != "radius":
            raise ConfigError(
                f"{path}.topology", f"point_flocking talks within comm_range; allowed: radius, got {spec.topology!r}"
            )
        if spec.landmark_range is not None:
            raise ConfigError(f"{path}.landmark_range", "point_flocking has no landmarks; allowed: null")
        if spec.agent_id_feature:
            raise ConfigError(f"{path}.agent_id_feature", "point_flocking has no robot-index feature; allowed: false")
        if spec.typed_edges:
            raise ConfigError(f"{path}.typed_edges", "point_flocking's robots are of one kind; allowed: false")
        if spec.n_agents < 3:
            raise ConfigError(
                f"{path}.n_agents", f"needs >= 3 robots (each starts with 2 neighbours), got {spec.n_agents}"
            )

    def build(self, spec: Any, device: str, seed: int) -> PointFlockingEnv:
        # This config's fields are the env's keyword arguments of the same names.
        return PointFlockingEnv(**spec.sizes(), device=device, seed=seed, comm_radius=spec.comm_range, **self.to_dict())
