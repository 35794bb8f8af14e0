"""The radio of the data-distribution task: free-space path loss, transmit power, and the SINR test
of one transmission phase, batched over B environments and N robots.

Units: distances in metres, powers in dBm (mW in the linear forms), gains unitless. Free-space
path loss `PL(d) = 10 a log10 d + 20 log10 f - 147.55` dB with `a` the path-loss exponent and `f`
in Hz; the channel gain is `10^(-PL/10)`. A transmission i -> j succeeds when
`g_ij P_i / (N0 + sum_{k != i, k != j} g_kj P_k) >= gamma`: a robot's own transmission does not
block its reception (g_jj = 0), as in the original (Learning-Connectivity's `calculate_sinr`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor


@dataclass(frozen=True)
class Radio:
    """The radio constants. `full_power_range`: metres at which full power gives exactly `min_sinr_db`
    over the noise alone (250 m: about 39 dBm at 2.4 GHz, -50 dBm noise)."""

    frequency_ghz: float = 2.4
    noise_dbm: float = -50.0
    path_loss_exponent: float = 2.0
    min_sinr_db: float = 1.0
    full_power_range: float = 250.0

    def path_loss_db(self, distance: Tensor | float) -> Tensor:
        d = torch.as_tensor(distance, dtype=torch.float64)
        return 10.0 * self.path_loss_exponent * torch.log10(d) + 20.0 * math.log10(self.frequency_ghz * 1e9) - 147.55

    @property
    def full_power_dbm(self) -> float:
        """Transmit power (dBm) whose SNR at `full_power_range` is `min_sinr_db`."""
        return float(self.path_loss_db(self.full_power_range)) + self.min_sinr_db + self.noise_dbm

    @property
    def noise_mw(self) -> float:
        return 10.0 ** (self.noise_dbm / 10.0)

    @property
    def threshold(self) -> float:
        """gamma, the linear SINR a reception needs."""
        return 10.0 ** (self.min_sinr_db / 10.0)

    def power_mw(self, fraction: float) -> float:
        """`fraction` of full power, in mW."""
        return fraction * 10.0 ** (self.full_power_dbm / 10.0)

    def gain(self, pos: Tensor) -> Tensor:
        """Channel gains `[B, N, N]` (float64) of positions `[B, N, 2]`; the diagonal is 0."""
        p = pos.double()
        dist = torch.cdist(p, p)
        n = pos.shape[1]
        eye = torch.eye(n, dtype=torch.bool, device=pos.device)
        dist = dist.masked_fill(eye, float("inf"))
        return torch.pow(10.0, -self.path_loss_db(dist) / 10.0)


def signal_share(threshold: float) -> float:
    """The share of all the power a receiver hears that the wanted signal must reach:
    `s >= gamma (N0 + T - s)` is `s >= gamma / (1 + gamma) (N0 + T)` with T all the power heard."""
    return threshold / (1.0 + threshold)


def reaches(gain: Tensor, power_mw: Tensor, noise_mw: float, threshold: float) -> Tensor:
    """`[..., N, N]` bool: robot i's signal passes the SINR test at robot j (`[..., i, j]`).

    `s_ij >= gamma (N0 + T_j - s_ij)` with `T_j` all the power j hears is tested as
    `s_ij >= gamma / (1 + gamma) (N0 + T_j)`: the same inequality, one comparison against a
    per-receiver bound instead of a subtraction per pair.

    Args:
        gain: `[..., N, N]` channel gains, diagonal 0 (broadcast against `power_mw`'s leading dims).
        power_mw: `[..., N]` transmit power, 0 for silent robots.
    """
    signal = gain * power_mw.double().unsqueeze(-1)  # [..., i, j]: i's power received at j
    bound = signal_share(threshold) * (noise_mw + signal.sum(dim=-2, keepdim=True))  # [..., 1, j]
    return signal >= bound


@dataclass
class Phase:
    """The outcome of one transmission phase `[..., N]`: `sender[j]` the robot whose message robot j
    received (-1: none), `direct[j]` whether j was that message's addressee (else it eavesdropped),
    `delivered[i]` whether robot i's addressed message arrived."""

    sender: Tensor
    direct: Tensor
    delivered: Tensor


def transmit(
    gain: Tensor,
    power_mw: Tensor,
    target: Tensor,
    noise_mw: float,
    threshold: float,
    eavesdropping: bool = True,
    half_duplex: bool = False,
) -> Phase:
    """One phase: robots with `target[i] >= 0` send to it at `power_mw[i]`; who receives what.

    A robot receives the signal that passes the SINR test at it when it is that signal's addressee,
    or when it is silent in this phase (eavesdropping). With `half_duplex`, a transmitting robot
    receives nothing. With `min_sinr_db > 0` at most one signal passes the test at a robot (two
    cannot each exceed the other), so the phase needs only, per robot, whether a signal passes
    and whose.

    Args:
        gain: `[..., N, N]` (broadcast against the other arguments' leading dims). power_mw: `[..., N]`
            (ignored where silent). target: `[..., N]` long, -1 silent.
        noise_mw: N0 (`Radio.noise_mw`). threshold: the linear gamma (`Radio.threshold`), above 1.
    """
    check_one_sender_per_receiver(threshold)
    sending = target >= 0
    power = torch.where(sending, power_mw.double(), torch.zeros((), dtype=torch.float64, device=gain.device))
    ok = reaches(gain, power, noise_mw, threshold)  # [..., i, j]
    heard = ok.any(dim=-2)  # [..., j]
    loudest = ok.to(torch.uint8).argmax(dim=-2)  # [..., j]: the one sender that passes at j
    return receive(heard, loudest, target, eavesdropping, half_duplex)


def check_one_sender_per_receiver(threshold: float) -> None:
    """Raise unless the linear SINR threshold is above 1 (0 dB), so a signal that passes is the only one."""
    if threshold <= 1.0:
        raise ValueError(f"the SINR threshold must be above 0 dB (one sender per receiver), got {threshold} (linear)")


def receive(heard: Tensor, loudest: Tensor, target: Tensor, eavesdropping: bool, half_duplex: bool) -> Phase:
    """A phase's outcome from its SINR tests: `heard [..., j]` whether a signal passes at robot j,
    `loudest [..., j]` whose (any index where none does), `target [..., N]` whom each robot
    addresses (-1 silent); eavesdropping and half duplex as in `transmit`."""
    own = torch.arange(target.shape[-1], device=target.device)
    sending = target >= 0
    addressed = heard & (target.gather(-1, loudest) == own)
    silent = ~sending
    got = addressed & silent if half_duplex else addressed
    if eavesdropping:
        got = got | (heard & silent)
    sender = torch.where(got, loudest, -1)
    direct = got & addressed
    delivered = sending & torch.where(direct, sender, -1).gather(-1, target.clamp_min(0)).eq(own)
    return Phase(sender=sender, direct=direct, delivered=delivered)
