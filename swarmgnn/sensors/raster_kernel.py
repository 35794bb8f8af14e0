"""The rasterizer's drawing compiled for the CPU (numba): `raster._draw` runs these for CPU scenes.

Why compiled: the vectorized drawing (`raster._draw_vectorized`, used on other devices) keeps a
per-pixel id of the topmost shape, tested over windows of the largest shape of each layer, and
ends with a colour lookup of every pixel; on the CPU those are ~8 passes through temporaries of
M x H x W entries. Here each image is painted in drawing order (painter's algorithm: a later
shape overwrites an earlier one, which is what "the topmost shape" means), and each shape
tests only the pixels of its own bounding box, with a pixel of slack on every side.

The pixel tests are the module docstring's of `raster`, in the scene's dtype, one rounded
operation at a time (no fused multiply-add, as in the torch path): a circle takes pixel
centres with `dy * dy + dx * dx <= r * r`, a box those with `|dx| <= hx and |dy| <= hy`,
where `dx = x - centre_x`, `dy = y - centre_y`. So both paths give the same images, bit for bit.

Shapes: M images, image m of environment `env[m]`; `x` [M, W], `y` [M, H] its pixel centres,
pixels `pitch_x` wide and `pitch_y` high; `out` [M, 3, H, W] (float32 or uint8); a layer's
`centre` [B, K, 2], `radius` [B, K] or `half` [B, K, 2], `visible` [B, K], `colour` [B, K, 3]
in `out`'s dtype. One thread.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_JIT = {"cache": True, "nogil": True, "boundscheck": False}


@numba.njit(inline="always", **_JIT)
def _span(low: float, high: float, first: float, pitch: float, count: int) -> tuple[int, int]:
    """The pixel indices, with one of slack each side, whose centres (`first` + index * `pitch`,
    up to rounding) may lie in [`low`, `high`]; clamped into 0..count - 1 (empty: start > stop)."""
    start = math.floor((low - first) / pitch) - 1.0
    stop = math.ceil((high - first) / pitch) + 1.0
    if not start >= 0.0:  # also NaN (a NaN shape then fails every pixel test)
        start = 0.0
    if not stop <= count - 1.0:
        stop = count - 1.0
    return int(start), int(stop)


@numba.njit(**_JIT)
def fill_background(out: np.ndarray, env: np.ndarray, colour: np.ndarray) -> None:
    """Every pixel of image m in `colour[env[m]]` ([B, 3])."""
    for m in range(out.shape[0]):
        for c in range(3):
            out[m, c, :, :] = colour[env[m], c]


@numba.njit(**_JIT)
def draw_circles(
    out: np.ndarray,
    env: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    centre: np.ndarray,
    pitch_x: float,
    pitch_y: float,
    radius: np.ndarray,
    visible: np.ndarray,
    colour: np.ndarray,
) -> None:
    """Paints each visible circle of environment `env[m]` over image m, in index order."""
    height, width = y.shape[1], x.shape[1]
    for m in range(out.shape[0]):
        b = env[m]
        for k in range(centre.shape[1]):
            if not visible[b, k]:
                continue
            cx, cy, r = centre[b, k, 0], centre[b, k, 1], radius[b, k]
            j0, j1 = _span(cx - r, cx + r, x[m, 0], pitch_x, width)
            i0, i1 = _span(y[m, 0] - (cy + r), y[m, 0] - (cy - r), 0.0, pitch_y, height)
            r2 = r * r
            for i in range(i0, i1 + 1):
                dy = y[m, i] - cy
                dy2 = dy * dy
                for j in range(j0, j1 + 1):
                    dx = x[m, j] - cx
                    if dy2 + dx * dx <= r2:
                        out[m, 0, i, j] = colour[b, k, 0]
                        out[m, 1, i, j] = colour[b, k, 1]
                        out[m, 2, i, j] = colour[b, k, 2]


@numba.njit(**_JIT)
def draw_boxes(
    out: np.ndarray,
    env: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    centre: np.ndarray,
    pitch_x: float,
    pitch_y: float,
    half: np.ndarray,
    visible: np.ndarray,
    colour: np.ndarray,
) -> None:
    """Paints each visible box of environment `env[m]` over image m, in index order."""
    height, width = y.shape[1], x.shape[1]
    for m in range(out.shape[0]):
        b = env[m]
        for k in range(centre.shape[1]):
            if not visible[b, k]:
                continue
            cx, cy, hx, hy = centre[b, k, 0], centre[b, k, 1], half[b, k, 0], half[b, k, 1]
            j0, j1 = _span(cx - hx, cx + hx, x[m, 0], pitch_x, width)
            i0, i1 = _span(y[m, 0] - (cy + hy), y[m, 0] - (cy - hy), 0.0, pitch_y, height)
            for i in range(i0, i1 + 1):
                if not abs(y[m, i] - cy) <= hy:
                    continue
                for j in range(j0, j1 + 1):
                    if abs(x[m, j] - cx) <= hx:
                        out[m, 0, i, j] = colour[b, k, 0]
                        out[m, 1, i, j] = colour[b, k, 1]
                        out[m, 2, i, j] = colour[b, k, 2]
