"""Argument checks shared by the graph builders; each raises `ConfigError` naming the field."""

from __future__ import annotations

import math

import numpy as np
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
    """Cell lists need finite positions (a NaN or inf has no cell). CPU tensors of numpy's float
    types are checked by numpy, about 10x faster than torch there."""
    if pos.device.type == "cpu" and pos.dtype in (torch.float16, torch.float32, torch.float64):
        finite = bool(np.isfinite(pos.detach().numpy()).all())
    else:
        finite = bool(torch.isfinite(pos).all())
    if not finite:
        raise ConfigError("pos", "positions must be finite for the cell list")


def method_error(method: str, allowed: tuple[str, ...]) -> ConfigError:
    """The error for a `method` that is not one of `allowed`."""
    return ConfigError("method", f"unknown method {method!r}; allowed: {', '.join(allowed)}")
