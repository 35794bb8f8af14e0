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


def reaches(gain: Tensor, power_mw: Tensor, noise_mw: float, threshold: float) -> Tensor:
    """`[B, N, N]` bool: robot i's signal passes the SINR test at robot j (`[b, i, j]`).

    Args:
        gain: `[B, N, N]` channel gains, diagonal 0. power_mw: `[B, N]` transmit power, 0 for silent robots.
    """
    signal = gain * power_mw.double().unsqueeze(-1)  # [B, i, j]: i's power received at j
    total = signal.sum(dim=1, keepdim=True)  # everything j hears
    interference = noise_mw + (total - signal).clamp_min(0.0)
    return (signal >= threshold * interference) & (signal > 0)


@dataclass
class Phase:
    """The outcome of one transmission phase `[B, N]`: `sender[j]` the robot whose message robot j
    received (-1: none), `direct[j]` whether j was that message's addressee (else it eavesdropped),
    `delivered[i]` whether robot i's addressed message arrived."""

    sender: Tensor
    direct: Tensor
    delivered: Tensor


def transmit(
    gain: Tensor,
    power_mw: Tensor,
    target: Tensor,
    radio: Radio,
    eavesdropping: bool = True,
    half_duplex: bool = False,
) -> Phase:
    """One phase: robots with `target[i] >= 0` send to it at `power_mw[i]`; who receives what.

    Robots that are not addressed and are silent in this phase receive what passes the SINR test at
    them (eavesdropping). With `half_duplex`, a transmitting robot receives nothing. With
    `min_sinr_db > 0` at most one signal passes the test at a robot (two cannot each exceed the
    other), so every robot has at most one sender.

    Args:
        gain: `[B, N, N]`. power_mw: `[B, N]` (ignored where silent). target: `[B, N]` long, -1 silent.
    """
    b, n = target.shape
    sending = target >= 0
    power = torch.where(sending, power_mw.double(), torch.zeros((), dtype=torch.float64, device=gain.device))
    ok = reaches(gain, power, radio.noise_mw, radio.threshold)  # [B, i, j]
    addressed = torch.zeros(b, n, n + 1, dtype=torch.bool, device=gain.device)
    addressed.scatter_(2, torch.where(sending, target, n).unsqueeze(-1), True)
    addressed = addressed[..., :n]
    direct = ok & addressed
    if half_duplex:
        direct &= ~sending.unsqueeze(1)
    received = direct
    if eavesdropping:
        received = direct | (ok & ~addressed & ~sending.unsqueeze(1))
    got = received.any(dim=1)  # [B, j]
    sender = torch.where(got, received.to(torch.uint8).argmax(dim=1), -1)
    got_direct = direct.any(dim=1)
    delivered = direct.any(dim=2)  # [B, i]
    return Phase(sender=sender, direct=got_direct, delivered=delivered)
