"""A batched rasterizer for `Scene`s: robot-centred crops for image observations, full views for videos.

Images are world-aligned RGB, float32 in [0, 1] (or uint8 in 0..255: `dtype=torch.uint8`, the
colours rounded), `[..., 3, H, W]`. Row 0 is the top of the
view (the largest y) and rows go down in world y; column 0 is the left (the smallest x). Pixel
(i, j) of a view whose top-left corner is (x0, y1) and whose pixels are `sx` wide and `sy` high
has its centre at

    x = x0 + (j + 0.5) * sx,        y = y1 - (i + 0.5) * sy,

computed in the scene's dtype in that order, and a pixel shows the topmost visible shape whose
test (`Circles`, `Boxes`) its centre passes, else the background.

The M images (B x N crops, or B views) are drawn with no Python loop over robots or
environments, by one of two drawings that give the same images bit for bit (`backend`):

- **compiled** (`raster_kernel`, numba; the default on the CPU for float32 and float64 scenes):
  each image is painted in drawing order, each visible shape testing only the pixels of its own
  bounding box (plus a pixel of slack), and a later shape overwrites an earlier one. One thread.
- **torch** (vectorized, any device): for each layer the (image, shape) pairs whose bounding
  boxes reach an image are found first, and each pair is tested on the pixels of a window over
  its shape's bounding box only. Images are drawn in chunks of `max(1, max_elements // (H * W))`
  images (`max_elements` = `MAX_ELEMENTS` = 2^20 by default: 256 crops of 64 x 64), and each
  chunk's pairs of a layer are tested in passes of `max(1, max_elements // window pixels)`
  pairs, so no temporary holds more than `max(max_elements, H * W)` pixel entries (4 MiB per
  float32 temporary by default) however many shapes overlap. Per pixel a chunk keeps the id of
  the topmost shape found so far (int16; the largest id wins: `scatter_reduce_` with `amax`),
  then looks the colours up into the result `[M, 3, H, W]`, the one allocation proportional
  to M. On the CPU it is several times slower than the compiled painter
  (docs/results/bench_render.md).
"""

from __future__ import annotations

import torch
from torch import Tensor

from swarmgnn.core.errors import ConfigError
from swarmgnn.sensors import raster_kernel
from swarmgnn.sensors.scene import Circles, Layer, Scene

MAX_ELEMENTS = 1 << 20
BACKENDS = ("auto", "compiled", "torch")


def _shape_extent(layer: Layer, dtype: torch.dtype) -> Tensor:
    """[B, K, 2]: the half width and half height of each shape's bounding box; -1 for an
    invisible shape, so that no image overlaps it."""
    half = layer.radius[:, :, None].expand(-1, -1, 2) if isinstance(layer, Circles) else layer.half_size
    return torch.where(layer.visible[:, :, None], half.to(dtype), -1.0)


def _overlapping(layer: Layer, env: Tensor, x: Tensor, y: Tensor, pitch: tuple[float, float]) -> tuple[Tensor, Tensor]:
    """The (image, shape) pairs whose bounding boxes reach within one pixel (`pitch`: its width
    and height) of the image's pixel centres: (image [P], shape [P]) long, sorted by image, then
    shape. Every pixel centre inside a visible shape is in a pair's image; only pairs are tested
    per pixel."""
    dtype = x.dtype
    centre = layer.centre[env].to(dtype)  # [M, K, 2]
    half = _shape_extent(layer, dtype)[env]  # [M, K, 2]
    low = torch.stack([x[:, 0], y[:, -1]], dim=1)  # [M, 2]: the lowest pixel centres
    high = torch.stack([x[:, -1], y[:, 0]], dim=1)
    # One pixel of slack, so that rounding in these bounds drops no pixel the exact test takes.
    slack = torch.tensor(pitch, dtype=dtype, device=x.device)
    reach = half + slack
    near = (half >= 0) & (centre - reach <= high[:, None, :]) & (centre + reach >= low[:, None, :])
    pairs = near.all(dim=2).nonzero()
    return pairs[:, 0], pairs[:, 1]


def _windows(
    layer: Layer, env: Tensor, x: Tensor, y: Tensor, image: Tensor, shape: Tensor, pitch: tuple[float, float]
) -> tuple[Tensor, Tensor]:
    """The pixels each pair tests: rows `[P, h]` and columns `[P, w]` of image `image[p]`, a window
    over shape `shape[p]`'s bounding box with a pixel of slack on every side (indices clamped into
    the image; a clamped index repeats a pixel, which changes nothing). One window size per call,
    the largest the pairs need; the whole image where that reaches its size."""
    height, width = y.shape[1], x.shape[1]
    dtype = x.dtype
    scene_env = env[image]
    centre = layer.centre[scene_env, shape].to(dtype)  # [P, 2]
    half = _shape_extent(layer, dtype)[scene_env, shape]  # [P, 2]
    sx, sy = pitch
    first_col = torch.floor((centre[:, 0] - half[:, 0] - x[image, 0]) / sx).long() - 1
    first_row = torch.floor((y[image, 0] - centre[:, 1] - half[:, 1]) / sy).long() - 1
    w = min(width, int(torch.ceil(2 * half[:, 0].max() / sx)) + 3)
    h = min(height, int(torch.ceil(2 * half[:, 1].max() / sy)) + 3)
    cols = torch.arange(w, device=x.device) + (first_col[:, None] if w < width else 0)
    rows = torch.arange(h, device=x.device) + (first_row[:, None] if h < height else 0)
    return rows.clamp_(0, height - 1).expand(len(image), h), cols.clamp_(0, width - 1).expand(len(image), w)


def _pair_ids(
    layer: Layer,
    env: Tensor,
    x: Tensor,
    y: Tensor,
    image: Tensor,
    shape: Tensor,
    ids: Tensor,
    rows: Tensor,
    cols: Tensor,
) -> Tensor:
    """[P, h, w]: `ids[p]` where the centre of pixel (`rows[p, i]`, `cols[p, j]`) of image
    `image[p]` lies inside shape `shape[p]` of `layer`, else 0; pixel columns at `x` [M, W], rows
    at `y` [M, H] of the M images of environments `env`."""
    dtype = x.dtype
    scene_env = env[image]
    centre = layer.centre[scene_env, shape].to(dtype)  # [P, 2]
    dx = x[image].gather(1, cols) - centre[:, 0, None]  # [P, w]
    dy = y[image].gather(1, rows) - centre[:, 1, None]  # [P, h]
    if isinstance(layer, Circles):
        r2 = layer.radius[scene_env, shape].to(dtype).square()
        inside = (dy.square()[:, :, None] + dx.square()[:, None, :]) <= r2[:, None, None]
        return torch.where(inside, ids[:, None, None], 0)
    half = layer.half_size[scene_env, shape].to(dtype)  # [P, 2]
    in_x = dx.abs() <= half[:, 0, None]
    in_rows = (dy.abs() <= half[:, 1, None]).to(ids.dtype) * ids[:, None]  # [P, h]: the id in rows inside
    return in_rows[:, :, None] * in_x[:, None, :]


def _palette(scene: Scene, dtype: torch.dtype) -> Tensor:
    """[B, 1 + shapes, 3] `dtype`: the scene's palette, rounded to 0..255 for uint8."""
    palette = scene.palette()
    return (palette * 255).round_().to(torch.uint8) if dtype == torch.uint8 else palette


def _draw_compiled(
    scene: Scene, env: Tensor, x: Tensor, y: Tensor, pitch: tuple[float, float], dtype: torch.dtype
) -> Tensor:
    """`_draw` on the CPU by the compiled painter (`raster_kernel`), one kernel call per layer:
    `[M, 3, H, W]` `dtype`."""
    m, h, w = env.shape[0], y.shape[1], x.shape[1]
    out = torch.empty(m, 3, h, w, dtype=dtype)
    palette = _palette(scene, dtype)  # [B, 1 + shapes, 3]
    env_np = env.contiguous().numpy()
    x_np, y_np = x.contiguous().numpy(), y.contiguous().numpy()
    out_np = out.numpy()
    raster_kernel.fill_background(out_np, env_np, palette[:, 0].contiguous().numpy())
    first = 1
    for layer in scene.layers:
        k = layer.shape_count()
        if k:
            colour = palette[:, first : first + k].contiguous().numpy()
            centre = layer.centre.to(x.dtype).contiguous().numpy()
            visible = layer.visible.contiguous().numpy()
            if isinstance(layer, Circles):
                size, draw = layer.radius.to(x.dtype).contiguous().numpy(), raster_kernel.draw_circles
            else:
                size, draw = layer.half_size.to(x.dtype).contiguous().numpy(), raster_kernel.draw_boxes
            draw(out_np, env_np, x_np, y_np, centre, pitch[0], pitch[1], size, visible, colour)
        first += k
    return out


def _draw(
    scene: Scene,
    env: Tensor,
    x: Tensor,
    y: Tensor,
    pitch: tuple[float, float],
    max_elements: int,
    dtype: torch.dtype = torch.float32,
    backend: str = "auto",
) -> Tensor:
    """[M, 3, H, W] `dtype` (float32 in [0, 1] or uint8): M images, image m of environment `env[m]`
    with pixel columns centred at `x` [M, W] and rows at `y` [M, H], pixels `pitch` (width,
    height) apart. `backend`: "compiled" (CPU only), "torch" or "auto" (compiled on the CPU for
    float32 and float64 scenes, else torch); both give the same images."""
    if max_elements < 1:
        raise ConfigError("max_elements", f"must be an integer >= 1, got {max_elements}")
    if dtype not in (torch.float32, torch.uint8):
        raise ConfigError("dtype", f"must be torch.float32 or torch.uint8, got {dtype}")
    if backend not in BACKENDS:
        raise ConfigError("backend", f"must be one of {', '.join(BACKENDS)}, got {backend!r}")
    compilable = x.device.type == "cpu" and x.dtype in (torch.float32, torch.float64)
    if backend == "compiled" and not compilable:
        raise ConfigError(
            "backend", f"'compiled' needs a float32 or float64 scene on the CPU, got {x.dtype}, {x.device}"
        )
    if backend == "compiled" or (backend == "auto" and compilable):
        return _draw_compiled(scene, env, x, y, pitch, dtype)
    return _draw_vectorized(scene, env, x, y, pitch, max_elements, dtype)


def _draw_vectorized(
    scene: Scene,
    env: Tensor,
    x: Tensor,
    y: Tensor,
    pitch: tuple[float, float],
    max_elements: int,
    dtype: torch.dtype,
) -> Tensor:
    """`_draw` in vectorized torch ops, on any device.

    Drawn in chunks of `max(1, max_elements // (H * W))` images. Within a chunk the (image,
    shape) pairs of each layer are tested on windows over their shapes' bounding boxes
    (`_windows`: one window size for the layer's pairs of the chunk), in passes of
    `max(1, max_elements // window pixels)` pairs. Per pixel the chunk keeps 0 (background) or
    1 + the drawing-order index of the topmost shape found so far (the largest wins, as later
    shapes have larger ones), then looks its colour up."""
    m, h, w = env.shape[0], y.shape[1], x.shape[1]
    step = max(1, max_elements // (h * w))  # images per chunk
    index_dtype = torch.int16 if scene.shape_count() < torch.iinfo(torch.int16).max else torch.int32
    chunk_starts = torch.arange(0, m + step, step, device=x.device).clamp_(max=m)
    layers = []  # per layer: its pairs, their ids and where each chunk's pairs start
    first = 1
    for layer in scene.layers:
        images, shapes = _overlapping(layer, env, x, y, pitch)
        ids = (shapes + first).to(index_dtype)
        layers.append((layer, images, shapes, ids, torch.searchsorted(images, chunk_starts).tolist()))
        first += layer.shape_count()
    palette = _palette(scene, dtype).transpose(1, 2)  # [B, 3, 1 + shapes]
    out = torch.empty(m, 3, h * w, dtype=dtype, device=x.device)
    for c, start in enumerate(range(0, m, step)):
        stop = min(m, start + step)
        top = torch.zeros((stop - start) * h * w, dtype=index_dtype, device=x.device)
        for layer, images, shapes, ids, bounds in layers:
            if bounds[c] == bounds[c + 1]:
                continue
            chunk = slice(bounds[c], bounds[c + 1])
            all_rows, all_cols = _windows(layer, env, x, y, images[chunk], shapes[chunk], pitch)
            per_pass = max(1, max_elements // (all_rows.shape[1] * all_cols.shape[1]))
            for low in range(0, bounds[c + 1] - bounds[c], per_pass):
                part = slice(low, low + per_pass)
                image, shape = images[chunk][part], shapes[chunk][part]
                rows, cols = all_rows[part], all_cols[part]
                found = _pair_ids(layer, env, x, y, image, shape, ids[chunk][part], rows, cols)
                pixel = ((image - start) * (h * w))[:, None, None] + rows[:, :, None] * w + cols[:, None, :]
                top.scatter_reduce_(0, pixel.reshape(-1), found.reshape(-1), "amax")
        index = top.view(stop - start, h * w).long()[:, None, :].expand(-1, 3, -1)
        torch.gather(palette[env[start:stop]], 2, index, out=out[start:stop])
    return out.view(m, 3, h, w)


def _pixel_offsets(width: float, pixels: int, dtype: torch.dtype, device: torch.device) -> Tensor:
    """[pixels]: (j + 0.5) * (width / pixels), the pixel centres' distance from the view's edge."""
    step = width / pixels
    return (torch.arange(pixels, dtype=dtype, device=device) + 0.5) * step


def robot_crops(
    scene: Scene,
    centres: Tensor,
    fov: float,
    size: int = 64,
    *,
    max_elements: int = MAX_ELEMENTS,
    dtype: torch.dtype = torch.float32,
    backend: str = "auto",
) -> Tensor:
    """Square world-aligned crops of `scene`, one centred on each robot.

    centres [B, N, 2]: the robots' positions; `fov`: the world width (and height) a crop covers;
    `size`: its pixels per side. Returns [B, N, 3, size, size] float32 in [0, 1] (or uint8 with
    `dtype=torch.uint8`): crop (b, n)
    shows environment b with pixel (0, 0) at world (-fov/2, +fov/2) from robot n, so pixel
    (i, j) has its centre at x = (cx - fov/2) + (j + 0.5) * fov / size and
    y = (cy + fov/2) - (i + 0.5) * fov / size for the robot at (cx, cy). Computed in the scene's
    dtype; `backend` chooses the drawing ("auto": compiled on the CPU, module docstring) and
    `max_elements` bounds the torch drawing's temporaries.
    """
    if centres.dim() != 3 or centres.shape[-1] != 2 or centres.shape[0] != scene.batch_size:
        raise ConfigError("centres", f"expected shape [{scene.batch_size}, N, 2], got {list(centres.shape)}")
    if not fov > 0:
        raise ConfigError("fov", f"must be a world width > 0, got {fov}")
    if size < 1:
        raise ConfigError("size", f"must be an integer >= 1, got {size}")
    b, n, _ = centres.shape
    coords, device = scene.dtype, scene.device
    flat = centres.reshape(b * n, 2).to(coords)
    env = torch.arange(b, device=device).repeat_interleave(n)  # [B * N]
    offsets = _pixel_offsets(fov, size, coords, device)  # [size]
    left = flat[:, 0, None] - fov / 2
    top = flat[:, 1, None] + fov / 2
    x = left + offsets  # [B * N, size]
    y = top - offsets  # [B * N, size]
    pitch = (fov / size, fov / size)
    return _draw(scene, env, x, y, pitch, max_elements, dtype, backend).view(b, n, 3, size, size)


def render_scene(
    scene: Scene,
    size: int | tuple[int, int],
    extent: tuple[float, float, float, float],
    *,
    max_elements: int = MAX_ELEMENTS,
    backend: str = "auto",
) -> Tensor:
    """The whole view `extent` = (x_min, x_max, y_min, y_max) of every environment, for videos.

    `size`: pixels per side, or (H, W). Returns [B, 3, H, W] float32 in [0, 1], row 0 at
    y_max and column 0 at x_min: pixel (i, j) has its centre at
    x = x_min + (j + 0.5) * (x_max - x_min) / W and y = y_max - (i + 0.5) * (y_max - y_min) / H.
    """
    h, w = (size, size) if isinstance(size, int) else size
    if h < 1 or w < 1:
        raise ConfigError("size", f"must be integers >= 1, got {size}")
    x_min, x_max, y_min, y_max = extent
    if not (x_max > x_min and y_max > y_min):
        raise ConfigError("extent", f"expected (x_min, x_max, y_min, y_max) with max > min, got {extent}")
    b, dtype, device = scene.batch_size, scene.dtype, scene.device
    x = (x_min + _pixel_offsets(x_max - x_min, w, dtype, device)).expand(b, w)
    y = (y_max - _pixel_offsets(y_max - y_min, h, dtype, device)).expand(b, h)
    pitch = ((x_max - x_min) / w, (y_max - y_min) / h)
    return _draw(scene, torch.arange(b, device=device), x, y, pitch, max_elements, backend=backend)
