"""`DataDistributionEnv`: robots keep up-to-date information about every teammate by exchanging
buffers over an interfering radio (Tolstaya, Butler, Mox, Paulos, Kumar, Ribeiro, "Learning
Connectivity in Distributed Robot Teams"). Pure torch, batched over B environments; no Python loop
over robots or environments in a step.
"""

from __future__ import annotations

import math
from typing import Any

import torch
from torch import Tensor

from swarmgnn.core.env import Observation, StepResult
from swarmgnn.core.spaces import EdgeChoiceActions
from swarmgnn.envs.data_distribution.buffers import (
    HALF_STEP,
    LAST_CONTACT,
    TIMESTAMP,
    VX,
    X,
    age_of_information,
    empty_buffers,
    merge,
    robot_age_of_information,
)
from swarmgnn.envs.data_distribution.graph import BufferGraphBuilder
from swarmgnn.envs.data_distribution.radio import Phase, Radio, transmit
from swarmgnn.envs.data_distribution.replay import Air, Team, stamp_totals
from swarmgnn.envs.data_distribution.slots import target_of_slot

MOBILITY = ("stationary", "random_walk", "flocking")
PROTOCOLS = ("two_way", "push")
REWARDS = ("aoi", "variance")
FLOCKING_SOURCES = ("buffer", "neighbours")
METRICS = ("aoi", "velocity_variance", "delivery_rate", "transmissions")
MOTION_DT = 0.1  # seconds of motion per step (the original's ts_length)
MAX_ACCELERATION = 10.0
AREA_PER_40 = 1000.0  # side (m) of the square of 40 robots; it grows with sqrt(N / 40)


class DataDistributionEnv:
    """B environments of N robots that each want fresh information about all teammates.

    Episode start: positions uniform in a square of side `1000 sqrt(N / 40)` m, redrawn until the
    `connect_range` disc graph is connected; velocities uniform in `[-max_speed, max_speed]^2`
    (mobile and flocking robots). Each robot's buffer (`buffers.py`) knows only itself.

    A step (`protocol="two_way"`, one time unit): robots move (`mobility`), then every robot either
    addresses one teammate or stays silent (`EdgeChoiceActions(N * L)`, `slots.py`: slot 0 is
    silence, action 0 of every robot is the idle team). Phase 1 (half a time unit): the
    addressed messages and what silent robots overhear (`eavesdropping`) arrive where the SINR test
    passes (`radio.transmit`) and are merged into the receivers' buffers. Phase 2: every robot that
    received an addressed message answers its sender at the same power, with its own SINR test among
    the answers. `protocol="push"`: phase 1 only, half a time unit per step (the original's
    random-flooding baseline).

    Cost per step: the age of information (`aoi`) or, with `reward="variance"`, the velocity variance
    `sum_c var_i(v_ic)`; reward `-cost * dt / duration` for every robot `[B, N]` (team-shared), so an
    episode's return is minus the time-mean cost. Truncated at `max_steps`; never terminated.
    With `credit_range` r, robot i's reward is instead minus the mean, over the robots k within r of
    i (i included), of k's own part of the cost (k's buffer AoI, or `|v_k - mean v|^2`), times
    `dt / duration`: a local reward whose team mean is the team reward when r covers the team, and
    that still charges a robot for the interference it causes its neighbours. r = 0: its own part.
    With `difference_reward`, robot i's reward is the AoI its own action removed in the step, the
    summed timestamps of the step taken minus those of the same step with i silent
    (`replay.stamp_totals`), over N^2 entries, times `dt / duration`: 0 for a silent robot, below 0
    for one whose signal only spoils others' receptions.

    Metrics at episode ends: `aoi` (time-mean AoI), `velocity_variance` (time-mean), `delivery_rate`
    (addressed messages delivered / sent, phase 1), `transmissions` (messages sent per robot per step).

    Args:
        num_envs: B. n_agents: N. max_steps: steps per episode (500 two-way steps: the original's
            500 time units). power: transmit power, a fraction of full power (full: `min_sinr_db` at
            `radio.full_power_range`). power_levels: fractions to choose among per step (None: only
            `power`). mobility: stationary, random_walk (Gaussian accelerations, bounce at the walls)
            or flocking (each robot aligns with the velocities in its buffer, no walls).
            flocking_source: "buffer" (the velocities the robot's buffer holds) or "neighbours" (the
            true velocities of the robots within `connect_range`: the reference of perfect
            communication). max_speed: m/s. connect_range: m. credit_range: m, or None for the
            team-shared reward. difference_reward: the reward above instead of the team's.
            candidate_range: m, or None: the teammates robot i may address (`BufferGraphBuilder`).
    """

    # Trained policies are evaluated by sampling: the mode of a communication policy is silence.
    sampled_policy = True

    def __init__(
        self,
        num_envs: int,
        n_agents: int,
        device: str | torch.device = "cpu",
        seed: int = 0,
        max_steps: int = 500,
        radio: Radio | None = None,
        power: float = 1.0,
        power_levels: tuple[float, ...] | None = None,
        protocol: str = "two_way",
        eavesdropping: bool = True,
        half_duplex: bool = False,
        mobility: str = "stationary",
        max_speed: float = 3.0,
        connect_range: float = 250.0,
        reward: str = "aoi",
        flocking_source: str = "buffer",
        credit_range: float | None = None,
        difference_reward: bool = False,
        candidate_range: float | None = None,
    ) -> None:
        if n_agents < 2:
            raise ValueError("data distribution needs at least 2 robots")
        self.device = torch.device(device)
        self.num_envs, self.n_agents, self.max_steps = num_envs, n_agents, max_steps
        self.radio = radio or Radio()
        levels = tuple(power_levels) if power_levels else (float(power),)
        self.power_levels = levels
        self._level_fractions = torch.tensor(levels, device=self.device)
        self._level_mw = torch.tensor([self.radio.power_mw(f) for f in levels], dtype=torch.float64, device=self.device)
        self.protocol, self.eavesdropping, self.half_duplex = protocol, eavesdropping, half_duplex
        self.mobility, self.max_speed, self.connect_range = mobility, float(max_speed), float(connect_range)
        self.reward_kind, self.flocking_source = reward, flocking_source
        self.credit_range = None if credit_range is None else float(credit_range)
        self.difference_reward = difference_reward
        self._air = Air(self.radio.noise_mw, self.radio.threshold, protocol == "two_way", eavesdropping, half_duplex)
        self.half_side = 0.5 * AREA_PER_40 * math.sqrt(n_agents / 40.0)
        self._half_sides = torch.full((num_envs,), self.half_side, device=self.device)
        self.dt = 2 * HALF_STEP if protocol == "two_way" else HALF_STEP
        self.duration = max_steps * self.dt
        self.action_space = EdgeChoiceActions(n_agents * len(levels))
        self.metric_names = METRICS
        self.graph_builder = BufferGraphBuilder(levels, candidate_range)
        self.generator = torch.Generator(device=self.device).manual_seed(seed)
        b, n = num_envs, n_agents
        self.pos = torch.zeros(b, n, 2, device=self.device)
        self.vel = torch.zeros(b, n, 2, device=self.device)
        self.buffer = empty_buffers(self.pos, self.vel)
        self.gain = torch.zeros(b, n, n, dtype=torch.float64, device=self.device)
        self.time = torch.zeros(b, device=self.device)
        self._steps = torch.zeros(b, dtype=torch.long, device=self.device)
        self._sums = torch.zeros(b, 5, device=self.device)  # return, aoi*dt, variance*dt, sent, delivered
        self.last_target = torch.full((b, n), -1, dtype=torch.long, device=self.device)
        self.last_phases: list[Phase] = []

    def _local_cost(self) -> Tensor:
        """`[B, N]` robot i's cost under `credit_range`: the mean of the robots' own parts of the cost
        over i's neighbourhood (the robots within `credit_range` of i, i included)."""
        if self.reward_kind == "aoi":
            own = robot_age_of_information(self.buffer, self.time)
        else:
            own = (self.vel - self.vel.mean(dim=1, keepdim=True)).pow(2).sum(-1)
        # Differences, not torch.cdist: its matrix-product path leaves the diagonal off zero for N > 25.
        gap = (self.pos.unsqueeze(2) - self.pos.unsqueeze(1)).pow(2).sum(-1)
        near = (gap <= self.credit_range**2).to(own.dtype)  # [B, N, N], diagonal 1
        return (near @ own.unsqueeze(-1)).squeeze(-1) / near.sum(-1)

    def _transmit(self, power: Tensor, target: Tensor) -> Phase:
        """One phase on this env's radio and protocol: `power`, `target` `[B, N]` (-1 silent)."""
        air = self._air
        return transmit(self.gain, power, target, air.noise_mw, air.threshold, air.eavesdropping, air.half_duplex)

    def _difference_credit(self, target: Tensor, power: Tensor) -> Tensor:
        """`[B, N]` (float64) the AoI robot i's action removes in the step about to be sent (`target`,
        `power` `[B, N]`; own entries already stamped): the step's summed timestamps minus those of
        the same step with i silent, over the N^2 entries."""
        n = self.n_agents
        stamps = self.buffer[..., TIMESTAMP].double()
        team = Team(stamps=stamps, time=self.time.double(), gain=self.gain, target=target, power=power)
        candidates = torch.stack([target, torch.full_like(target, -1)], dim=2)
        totals = stamp_totals(team, candidates, power, self._air)
        return (totals[..., 0] - totals[..., 1]) / n**2

    # --- views -------------------------------------------------------------------------
    def _observe(self) -> Observation:
        return {
            "buffer": self.buffer.clone(),
            "pos": self.pos.clone(),
            "vel": self.vel.clone(),
            "time": self.time.clone(),
        }

    def state(self) -> dict[str, Tensor]:
        """What the baselines see: `pos`, `vel` `[B, N, 2]`, `buffer [B, N, N, 7]`, `time [B]`, `step [B]`,
        `power_levels [L]` (fractions), `half_side` `[B]` (the square's half side, m), and the radio
        for the centralized experts: `gain [B, N, N]` (float64), `level_mw [L]` (float64),
        `noise_mw` and `sinr_threshold` (0-d, float64: N0 in mW and the linear gamma), and the
        protocol: `two_way`, `eavesdropping`, `half_duplex` (0-d bool)."""
        return {
            "pos": self.pos,
            "vel": self.vel,
            "buffer": self.buffer,
            "time": self.time,
            "step": self._steps,
            "power_levels": self._level_fractions,
            "half_side": self._half_sides,
            "gain": self.gain,
            "level_mw": self._level_mw,
            "noise_mw": torch.tensor(self.radio.noise_mw, dtype=torch.float64),
            "sinr_threshold": torch.tensor(self.radio.threshold, dtype=torch.float64),
            "two_way": torch.tensor(self.protocol == "two_way"),
            "eavesdropping": torch.tensor(self.eavesdropping),
            "half_duplex": torch.tensor(self.half_duplex),
        }

    def get_state(self) -> dict[str, Any]:
        """Positions, velocities, buffers, clocks, running sums and the generator's state (copies)."""
        return {
            "pos": self.pos.clone(),
            "vel": self.vel.clone(),
            "buffer": self.buffer.clone(),
            "time": self.time.clone(),
            "steps": self._steps.clone(),
            "sums": self._sums.clone(),
            "generator": self.generator.get_state(),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Continue from `get_state()` of an env of the same spec."""
        if tuple(state["pos"].shape) != tuple(self.pos.shape):
            have, need = tuple(state["pos"].shape[:2]), tuple(self.pos.shape[:2])
            raise ValueError(f"a state of (B, N) = {have}; this env has {need}")
        self.pos = state["pos"].to(self.device).clone()
        self.vel = state["vel"].to(self.device).clone()
        self.buffer = state["buffer"].to(self.device).clone()
        self.time = state["time"].to(self.device).clone()
        self._steps = state["steps"].to(self.device).clone()
        self._sums = state["sums"].to(self.device).clone()
        self.generator.set_state(state["generator"])
        self.gain = self.radio.gain(self.pos)

    # --- episodes ------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> Observation:
        if seed is not None:
            self.generator.manual_seed(seed)
        self._start(torch.arange(self.num_envs, device=self.device))
        return self._observe()

    def _uniform(self, *shape: int) -> Tensor:
        return torch.rand(shape, generator=self.generator, device=self.device)

    def _connected(self, pos: Tensor) -> Tensor:
        """`[R]` whether the `connect_range` disc graph of positions `[R, N, 2]` is connected
        (a breadth-first search from robot 0 over the dense adjacency; loops over hops)."""
        adj = (torch.cdist(pos, pos) <= self.connect_range).float()
        reached = torch.zeros(pos.shape[:2], device=pos.device)
        reached[:, 0] = 1.0
        while True:
            grown = (torch.bmm(reached.unsqueeze(1), adj).squeeze(1) > 0).float()
            if torch.equal(grown, reached):
                return reached.bool().all(dim=1)
            reached = grown

    def _start(self, envs: Tensor) -> None:
        """New episodes in environments `envs` `[R]`."""
        n, r = self.n_agents, envs.numel()
        pos = torch.empty(r, n, 2, device=self.device)
        todo = torch.arange(r, device=self.device)
        while todo.numel():
            pos[todo] = (2 * self._uniform(todo.numel(), n, 2) - 1) * self.half_side
            todo = todo[~self._connected(pos[todo])]
        vel = torch.zeros(r, n, 2, device=self.device)
        if self.mobility != "stationary":
            vel = (2 * self._uniform(r, n, 2) - 1) * self.max_speed
        self.pos[envs], self.vel[envs] = pos, vel
        self.buffer[envs] = empty_buffers(pos, vel)
        self.gain[envs] = self.radio.gain(pos)
        self.time[envs] = 0.0
        self._steps[envs] = 0
        self._sums[envs] = 0.0

    # --- motion --------------------------------------------------------------------------
    def _move(self) -> None:
        """One motion step of 0.1 s (the original's `move_agents`): position from the old velocity,
        then the velocity from the acceleration, clipped to `max_speed`."""
        new_pos = self.pos + self.vel * MOTION_DT
        if self.mobility == "flocking" and self.flocking_source == "neighbours":
            near = (torch.cdist(self.pos, self.pos) <= self.connect_range).float()  # [B, i, j], i itself too
            accel = torch.bmm(near, self.vel) / near.sum(2, keepdim=True) - self.vel
        elif self.mobility == "flocking":
            # Align with the velocities in the own buffer; zero components count as unknown.
            known = self.buffer[..., VX : VX + 2]  # [B, i, e, 2]
            seen = known != 0
            diff = torch.where(seen, known - self.vel.unsqueeze(2), torch.zeros_like(known))
            accel = diff.sum(2) / seen.sum(2).clamp_min(1)
        else:
            accel = torch.randn(self.vel.shape, generator=self.generator, device=self.device) * (MAX_ACCELERATION / 3)
        accel = accel.clamp(-MAX_ACCELERATION, MAX_ACCELERATION)
        self.vel = (self.vel + MOTION_DT * accel).clamp(-self.max_speed, self.max_speed)
        if self.mobility == "flocking":
            self.pos = new_pos
        else:
            self.pos = new_pos.clamp(-self.half_side, self.half_side)
            self.vel = torch.where(self.pos == new_pos, self.vel, -self.vel)  # bounce off the walls
        n = self.n_agents
        eye = torch.arange(n, device=self.device)
        self.buffer[:, eye, eye, X : X + 2] = self.pos
        self.buffer[:, eye, eye, VX : VX + 2] = self.vel
        self.gain = self.radio.gain(self.pos)

    # --- step ----------------------------------------------------------------------------
    def _tick(self) -> None:
        """Half a time unit passes; every robot's own entry is stamped with the new time."""
        self.time += HALF_STEP
        eye = torch.arange(self.n_agents, device=self.device)
        self.buffer[:, eye, eye, TIMESTAMP] = self.time.unsqueeze(1)

    def decode(self, actions: Tensor) -> tuple[Tensor, Tensor]:
        """`(target [B, N] long, -1 silent; power_mw [B, N])` of candidate slots `[B, N]` (`slots.py`)."""
        levels = len(self.power_levels)
        slots = actions.to(self.device).long().clamp(0, self.n_agents * levels - 1)
        return target_of_slot(slots, levels), self._level_mw[slots % levels]

    def step(self, actions: Tensor) -> StepResult:
        """Step all B environments with `actions [B, N]` (candidate slots, see the class docstring)."""
        if self.mobility != "stationary":
            self._move()
        target, power = self.decode(actions)
        self._tick()
        b, n = target.shape
        envs = torch.arange(b, device=self.device).unsqueeze(1)
        addressee = torch.where(target >= 0, target, torch.arange(n, device=self.device))
        self.buffer[envs, torch.arange(n, device=self.device), addressee, LAST_CONTACT] = self.time.unsqueeze(1)
        credit = self._difference_credit(target, power) if self.difference_reward else None
        push = self._transmit(power, target)
        self.buffer = merge(self.buffer, push.sender)
        phases = [push]
        if self.protocol == "two_way":
            answer_to = torch.where(push.direct, push.sender, -1)
            answer_power = power.gather(1, push.sender.clamp_min(0))
            self._tick()
            reply = self._transmit(answer_power, answer_to)
            self.buffer = merge(self.buffer, reply.sender)
            phases.append(reply)
        self.last_target, self.last_phases = target, phases

        aoi = age_of_information(self.buffer, self.time)
        variance = self.vel.var(dim=1, unbiased=False).sum(-1)
        cost = aoi if self.reward_kind == "aoi" else variance
        team = -cost * (self.dt / self.duration)
        sent = (target >= 0).sum(1).float()
        delivered = push.delivered.sum(1).float()
        self._sums += torch.stack([team, aoi * self.dt, variance * self.dt, sent, delivered], dim=1)
        self._steps += 1
        terminated = torch.zeros(b, dtype=torch.bool, device=self.device)
        truncated = self._steps >= self.max_steps
        if credit is not None:
            reward = (credit * (self.dt / self.duration)).to(team.dtype)
        elif self.credit_range is None:
            reward = team.unsqueeze(1).expand(b, n).clone()
        else:
            reward = -self._local_cost() * (self.dt / self.duration)
        final_obs = self._observe()
        info: dict[str, Tensor] = {"team_reward": team, "aoi": aoi}
        if bool(truncated.any()):
            elapsed = (self._steps.float() * self.dt).clamp_min(self.dt)
            info["episode_return"] = self._sums[:, 0].clone()
            info["metric/aoi"] = self._sums[:, 1] / elapsed
            info["metric/velocity_variance"] = self._sums[:, 2] / elapsed
            info["metric/delivery_rate"] = self._sums[:, 4] / self._sums[:, 3].clamp_min(1.0)
            info["metric/transmissions"] = self._sums[:, 3] / (self._steps.float() * n)
            self._start(truncated.nonzero().flatten())
            obs = self._observe()
        else:
            obs = final_obs
        return StepResult(obs, reward, terminated, truncated, final_obs, info)
