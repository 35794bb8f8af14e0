"""A dense numpy reference of ONE data-distribution environment, stepped the way the original
computes it (Tolstaya et al., "Learning Connectivity in Distributed Robot Teams", the
`MultiAgentEnv` of Learning-Connectivity's `aoi_envs/MultiAgent.py`), for stationary robots.

It keeps the original's layout and its per-robot Python loops, so that it serves both as the
reference a test replays against the batched `DataDistributionEnv.step` and as the baseline of
`swarmgnn bench data_distribution`:

- the state: positions `x [N, 2]`, the buffers `network_buffer [N, N, 7]` (robot i's entry of robot j:
  timestamp, parent, x, y, vx, vy, last contact) and the clock `timestep`;
- a step: half a time unit passes (own timestamps move with the clock), each robot's last-contact
  field of its addressee is stamped (its own entry when silent), then the push phase: an `[N, N]`
  matrix of transmit powers in dBm (`-inf`: no transmission), its SINR in dB on `[N, N]` matrices
  (`calculate_sinr`), who received what (addressees, and silent robots that overhear); the buffers
  are merged robot by robot (`update_buffers`: a loop over senders). With `two_way`, another half
  time unit passes and every robot that received an addressed message answers its sender at the
  sender's power, with its own SINR test and eavesdroppers;
- a merge: a receiver takes from the sender's buffer as it was before the phase every entry with a
  newer timestamp (fields 0 to 5, the parent field as the sender has it), then sets the parent of its
  entry of the sender to itself;
- the age of information: the mean over all N x N entries of `timestep - timestamp`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

TIMESTEP = 0.5  # time units of one transmission phase
N_FEATURES = 7  # timestamp, parent, x, y, vx, vy, last contact


class ReferenceAoIEnv:
    """One environment of N stationary robots exchanging buffers over an interfering radio.

    Args:
        n_agents: N.
        power_mw: the transmit power, mW (`Radio.power_mw(fraction)`), or the L power levels a robot
            chooses among at each step (`step(targets, levels)`).
        noise_mw: the receiver noise, mW.
        threshold: the linear SINR a reception needs (`Radio.threshold`); compared in dB.
        eavesdropping: silent, unaddressed robots receive what passes the SINR test at them.
        two_way: push then response (one time unit a step); False: push only (half a unit).
        frequency_ghz, path_loss_exponent: the free-space path loss.
    """

    def __init__(
        self,
        n_agents: int,
        power_mw: float | Sequence[float],
        noise_mw: float,
        threshold: float,
        eavesdropping: bool = True,
        two_way: bool = True,
        frequency_ghz: float = 2.4,
        path_loss_exponent: float = 2.0,
    ) -> None:
        self.n_agents = n_agents
        self.power_levels = 10.0 * np.log10(np.atleast_1d(np.asarray(power_mw, dtype=np.float64)))  # [L] dBm
        self.noise_mw = noise_mw
        self.min_sinr_db = 10.0 * np.log10(threshold)
        self.eavesdropping = eavesdropping
        self.two_way = two_way
        self.frequency_ghz = frequency_ghz
        self.path_loss_exponent = path_loss_exponent

        self.x = np.zeros((n_agents, 2))
        self.network_buffer = np.zeros((n_agents, n_agents, N_FEATURES))
        self.network_buffer[:, :, 1] = -1.0
        self.old_buffer = np.zeros_like(self.network_buffer)
        self.timestep = 0.0

        # What the last step did: per sender the receivers of its addressed message (push, response),
        # and the [sender, receiver] eavesdropping matrices (None without eavesdropping).
        self.successful_transmissions: list[np.ndarray] = []
        self.successful_responses: list[np.ndarray] | None = None
        self.eavesdroppers: np.ndarray | None = None
        self.eavesdroppers_response: np.ndarray | None = None

    # --- state ------------------------------------------------------------------------------
    def set_state(self, pos: np.ndarray, buffer: np.ndarray, time: float) -> None:
        """Continue from positions `pos [N, 2]`, buffers `buffer [N, N, 7]` and the clock `time`."""
        n = self.n_agents
        if pos.shape != (n, 2) or buffer.shape != (n, n, N_FEATURES):
            raise ValueError(f"a state of {pos.shape} positions, {buffer.shape} buffers; this env has N = {n}")
        self.x = np.array(pos, dtype=np.float64)
        self.network_buffer = np.array(buffer, dtype=np.float64)
        self.old_buffer = self.network_buffer.copy()
        self.timestep = float(time)

    @classmethod
    def from_env(cls, env: Any, index: int = 0) -> ReferenceAoIEnv:
        """The reference of environment `index` of a stationary, full-duplex `DataDistributionEnv`: its
        radio, power levels, protocol and eavesdropping, and its state now (`pos`, `buffer`, `time`)."""
        if env.mobility != "stationary" or env.half_duplex:
            raise ValueError("the reference steps stationary robots, full duplex")
        radio = env.radio
        ref = cls(
            env.n_agents,
            power_mw=[radio.power_mw(f) for f in env.power_levels],
            noise_mw=radio.noise_mw,
            threshold=radio.threshold,
            eavesdropping=env.eavesdropping,
            two_way=env.protocol == "two_way",
            frequency_ghz=radio.frequency_ghz,
            path_loss_exponent=radio.path_loss_exponent,
        )
        ref.copy_state(env, index)
        return ref

    def copy_state(self, env: Any, index: int = 0) -> None:
        """Take the state of environment `index` of `env` (`pos [B, N, 2]`, `buffer [B, N, N, 7]`, `time [B]`)."""
        self.set_state(
            env.pos[index].detach().cpu().double().numpy(),
            env.buffer[index].detach().cpu().double().numpy(),
            float(env.time[index]),
        )

    # --- radio ------------------------------------------------------------------------------
    def compute_distances(self) -> np.ndarray:
        """`[N, N]` distances, `inf` on the diagonal (a robot has no channel to itself)."""
        diff = self.x.reshape(self.n_agents, 1, 2) - self.x.reshape(1, self.n_agents, 2)
        dist = np.linalg.norm(diff, axis=2)
        np.fill_diagonal(dist, np.inf)
        return dist

    def calculate_sinr(self, tx_adj_mat_dbm: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """The SINR test of one phase.

        Args:
            tx_adj_mat_dbm: `[N, N]` power in dBm of sender i's message to receiver j, `-inf` where
                i does not address j (a row of `-inf`: i is silent).
        Returns:
            `[N, N]` the entries of `tx_adj_mat_dbm` whose SINR passes (`-inf` elsewhere), and the
            `[N, N]` 0/1 eavesdroppers (i's signal passes at a silent j that i does not address), or
            None without eavesdropping.
        """
        path_loss_db = (
            10.0 * self.path_loss_exponent * np.log10(self.compute_distances())
            + 20.0 * np.log10(self.frequency_ghz * 1e9)
            - 147.55
        )
        channel_gain = np.power(0.1, path_loss_db / 10.0)
        power_mw = np.max(10.0 ** (tx_adj_mat_dbm / 10.0), axis=1, keepdims=True)  # [N, 1] per sender
        received = channel_gain * power_mw  # [i, j]
        interference = self.noise_mw + np.sum(received, axis=0, keepdims=True) - received
        with np.errstate(divide="ignore"):
            sinr_db = 10.0 * np.log10(received / interference)
        passes = sinr_db >= self.min_sinr_db
        successful = np.where(passes, tx_adj_mat_dbm, -np.inf)
        eavesdroppers = None
        if self.eavesdropping:
            silent_receiver = power_mw.T == 0.0  # [1, N]
            unaddressed = tx_adj_mat_dbm == -np.inf
            eavesdroppers = (passes & silent_receiver & unaddressed).astype(np.int64)
        return successful, eavesdroppers

    def interference(
        self, attempted: np.ndarray, tx_power: np.ndarray
    ) -> tuple[list[np.ndarray], list[np.ndarray] | None]:
        """Who receives the addressed messages of the push phase and, with `two_way`, of the response.

        Args:
            attempted: `[N]` the addressee of each robot (its own index: silent).
            tx_power: `[N]` each robot's power level (an index into `power_levels`).
        Returns:
            per sender i, the receivers of its addressed push message (at most one), and the same for
            the responses (None for push only). Sets `eavesdroppers` and `eavesdroppers_response`.
        """
        n = self.n_agents
        tx_adj_mat = np.full((n, n), -np.inf)
        tx_adj_mat[np.arange(n), attempted] = self.power_levels[tx_power]
        np.fill_diagonal(tx_adj_mat, -np.inf)
        successful, self.eavesdroppers = self.calculate_sinr(tx_adj_mat)
        tx_idx = [np.nonzero(row != -np.inf)[0] for row in successful]
        if not self.two_way:
            return tx_idx, None
        # Every robot that received an addressed message answers its sender at the sender's power.
        resp_adj_mat = np.where(successful != -np.inf, tx_adj_mat, -np.inf).T
        responses, self.eavesdroppers_response = self.calculate_sinr(resp_adj_mat)
        resp_idx = [np.nonzero(row != -np.inf)[0] for row in responses]
        return tx_idx, resp_idx

    # --- buffers ----------------------------------------------------------------------------
    def update_receiver_buffers(self, sender: int, receivers: np.ndarray) -> None:
        """Robots `receivers` take every entry of `sender`'s pre-phase buffer that is newer than
        theirs (fields 0 to 5), then make themselves the parent of their entry of `sender`."""
        if len(receivers) == 0:
            return
        theirs = self.network_buffer[receivers, :, 0:6]  # [R, N, 6]
        offered = self.old_buffer[sender, :, 0:6]  # [N, 6]
        newer = self.old_buffer[sender, :, 0] > self.network_buffer[receivers, :, 0]  # [R, N]
        self.network_buffer[receivers, :, 0:6] = np.where(newer[:, :, np.newaxis], offered[np.newaxis], theirs)
        self.network_buffer[receivers, sender, 1] = receivers

    def update_buffers(self, receivers_of: list[np.ndarray], eavesdroppers: np.ndarray | None) -> None:
        """One phase's merge: senders in index order, the addressed receivers, then the eavesdroppers.

        Args:
            receivers_of: per sender the receivers of its addressed message.
            eavesdroppers: `[N, N]` 0/1 `[sender, receiver]`, or None.
        """
        self.old_buffer[:] = self.network_buffer
        for i in range(self.n_agents):
            self.update_receiver_buffers(i, receivers_of[i])
        if eavesdroppers is not None:
            for i in range(self.n_agents):
                self.update_receiver_buffers(i, np.nonzero(eavesdroppers[i] == 1)[0])

    def tick(self) -> None:
        """Half a time unit passes; every robot's own timestamp moves with the clock."""
        self.timestep += TIMESTEP
        self.network_buffer[:, :, 0] += np.eye(self.n_agents) * TIMESTEP

    # --- step -------------------------------------------------------------------------------
    def step(self, targets: np.ndarray, levels: np.ndarray | None = None) -> float:
        """One step: `targets [N]` the robot each robot addresses (its own index, or -1: silent),
        `levels [N]` the power level of each (None: level 0). Returns the age of information after it."""
        n = self.n_agents
        targets = np.asarray(targets, dtype=np.int64)
        tx_power = np.zeros(n, dtype=np.int64) if levels is None else np.asarray(levels, dtype=np.int64)
        attempted = np.where(targets < 0, np.arange(n), targets)
        # A level of at most 0 dBm (1 mW) is the original's "no transmission" level.
        attempted = np.where(self.power_levels[tx_power] > 0.0, attempted, np.arange(n))
        self.tick()
        self.network_buffer[np.arange(n), attempted, 6] = self.timestep
        tx_idx, resp_idx = self.interference(attempted, tx_power)
        self.successful_transmissions, self.successful_responses = tx_idx, resp_idx
        self.update_buffers(tx_idx, self.eavesdroppers)
        if self.two_way and resp_idx is not None:
            self.tick()
            self.update_buffers(resp_idx, self.eavesdroppers_response)
        return self.age_of_information()

    def age_of_information(self) -> float:
        """The mean over robots i and entries j of `timestep - timestamp_ij`."""
        return float(np.mean(self.timestep - self.network_buffer[:, :, 0]))
