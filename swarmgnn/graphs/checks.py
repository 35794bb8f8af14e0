"""Argument checks shared by the graph builders; each raises `ConfigError` naming the field."""

from __future__ import annotations

import math

import torch
from torch import Tensor

from swarmgnn.core.errors import ConfigError


def check_pos(pos: Tensor) -> None:
    """`pos` must be a float tensor `[B, N, D]`."""
    if pos.dim() != 3 or not pos.is_floating_point():
        raise ConfigError("pos", f"expected a float tensor [B, N, D], got {tuple(pos.shape)} {pos.dtype}")


def check_radius(radius: float | None, field: str) -> None:
    """A radius must be a number > 0 (not None, not NaN)."""
    if radius is None or not (radius > 0) or math.isnan(radius):
        raise ConfigError(field, f"must be > 0, got {radius}")


def check_finite(pos: Tensor) -> None:
    """Cell lists need finite positions (a NaN or inf has no cell)."""
    if not bool(torch.isfinite(pos).all()):
        raise ConfigError("pos", "positions must be finite for the cell list")


def method_error(method: str, allowed: tuple[str, ...]) -> ConfigError:
    """The error for a `method` that is not one of `allowed`."""
    return ConfigError("method", f"unknown method {method!r}; allowed: {', '.join(allowed)}")
