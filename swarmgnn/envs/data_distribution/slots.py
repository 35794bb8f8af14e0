"""Candidate slots of the data-distribution task: robot i's slot `s = m * L + level` addresses
robot `(i + m) mod N` at power level `level`; `m = 0` (the own index) is silence, so slot 0 of every
robot is the idle action. The candidate edges of the observation graph come in the same order."""

from __future__ import annotations

import torch
from torch import Tensor


def target_of_slot(slots: Tensor, levels: int) -> Tensor:
    """`[B, N]` addressed robot of slots `[B, N]`, -1 for silence."""
    n = slots.shape[1]
    offset = slots // levels
    own = torch.arange(n, device=slots.device)
    return torch.where(offset == 0, -1, (own + offset) % n)


def slot_of_target(target: Tensor, levels: int, level: int | Tensor = 0) -> Tensor:
    """`[B, N]` slots that address `target [B, N]` (-1 or the own index: silence) at `level`."""
    n = target.shape[1]
    own = torch.arange(n, device=target.device)
    offset = torch.where(target < 0, 0, (target - own) % n)
    return offset * levels + level
