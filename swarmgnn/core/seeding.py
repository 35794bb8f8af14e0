"""Seeding and RNG state capture, so a run can be repeated and resumed."""

from __future__ import annotations

import random

import numpy as np
import torch


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % (2**32))
    torch.manual_seed(seed)


def rng_state() -> dict[str, object]:
    """Torch's CPU RNG state (a tensor; loads with `weights_only=True`). swarmgnn draws its
    own randomness from torch only; each VMAS env keeps its reset RNG inside its adapter."""
    return {"torch": torch.get_rng_state()}


def set_rng_state(state: dict[str, object]) -> None:
    torch.set_rng_state(state["torch"])  # type: ignore[arg-type]
