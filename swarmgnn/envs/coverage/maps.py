"""Occupancy grids of the coverage task: the shipped site maps, user files, and seeded generators.

Every grid is a numpy bool array `[H, W]` with True = occupied; row 0 is the top of the map.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from swarmgnn.core.errors import ConfigError

MAP_FIELD = "task.options.map"
"""The config field that names a map; every error of `load_map` points at it."""

BUILTIN_MAPS: dict[str, float] = {"grid_slice10": 5.0, "grid_slice5": 2.5}
"""Shipped maps (files `maps/<name>.npy`): name -> cell size in metres."""

MAPS_DIR = Path(__file__).parent / "maps"

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".pgm")


def load_map(source: str) -> tuple[np.ndarray, float | None]:
    """Load an occupancy grid by builtin name, from a `.npy` file, or from an image.

    - A builtin name (a key of `BUILTIN_MAPS`) gives the shipped grid and its cell size.
    - A `.npy` file holds a 2-D array: bool (True = occupied), integer (nonzero = occupied), or float
      holding only 0.0 and 1.0 (1.0 = occupied). Any other dtype (string, object, complex, structured)
      or float values other than 0 and 1 are refused. Loaded without pickle.
    - An image (`.png`, `.jpg`, `.jpeg`, `.bmp`, `.pgm`), grayscale or RGB(A): a pixel whose mean over
      its colour channels (alpha ignored) is below half the intensity range (128 for 8 bits) is occupied.

    Args:
        source: a builtin name or a file path.
    Returns:
        `(grid [H, W] bool, cell size in metres for builtins, else None)`.
    Raises:
        ConfigError: field `task.options.map`, for a missing or unreadable file, an unknown suffix,
            a wrong dtype or number of dimensions, an empty array, or a grid with no free cell.
    """
    if source in BUILTIN_MAPS:
        grid = _grid_from_array(_read_npy(MAPS_DIR / f"{source}.npy"), source)
        return grid, BUILTIN_MAPS[source]
    path = Path(source).expanduser()
    if not path.is_file():
        names = ", ".join(BUILTIN_MAPS)
        raise ConfigError(MAP_FIELD, f"{source!r} is neither a builtin map ({names}) nor an existing file")
    suffix = path.suffix.lower()
    if suffix == ".npy":
        grid = _grid_from_array(_read_npy(path), source)
    elif suffix in IMAGE_SUFFIXES:
        grid = _grid_from_image(_read_image(path), source)
    else:
        kinds = ", ".join((".npy", *IMAGE_SUFFIXES))
        raise ConfigError(MAP_FIELD, f"{source!r} has an unknown suffix {path.suffix!r} (one of {kinds})")
    return grid, None


def _read_npy(path: Path) -> np.ndarray:
    try:
        return np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as error:
        raise ConfigError(MAP_FIELD, f"cannot read {str(path)!r} as a .npy array: {_one_line(error)}") from error


def _read_image(path: Path) -> np.ndarray:
    import imageio.v3 as iio

    try:
        with warnings.catch_warnings():  # imageio tries deprecated plugins on a file it cannot read
            warnings.simplefilter("ignore", DeprecationWarning)
            return np.asarray(iio.imread(path))
    except Exception as error:  # imageio's plugins raise many types for a broken file
        raise ConfigError(MAP_FIELD, f"cannot read {str(path)!r} as an image: {_one_line(error)}") from error


def _one_line(error: Exception) -> str:
    return " ".join(str(error).split()) or type(error).__name__


def _grid_from_array(array: np.ndarray, source: str) -> np.ndarray:
    """`[H, W]` bool/int/0-1 float array -> `[H, W]` bool grid, checked."""
    if array.ndim != 2:
        raise ConfigError(MAP_FIELD, f"{source!r} holds a {array.ndim}-D array of shape {array.shape}; a map is 2-D")
    kind = array.dtype.kind
    if kind == "b":
        grid = array.astype(bool)
    elif kind in "iu":
        grid = array != 0
    elif kind == "f":
        if not np.all((array == 0.0) | (array == 1.0)):
            raise ConfigError(MAP_FIELD, f"{source!r} is a float array with values other than 0 and 1")
        grid = array == 1.0
    else:
        raise ConfigError(
            MAP_FIELD, f"{source!r} has dtype {array.dtype}; a map is bool, integer, or float of 0s and 1s"
        )
    return _checked(grid, source)


def _grid_from_image(image: np.ndarray, source: str) -> np.ndarray:
    """Image `[H, W]` or `[H, W, C]` (C = 1, 2 gray+alpha, 3 RGB, 4 RGBA) -> `[H, W]` bool, dark = occupied."""
    if image.ndim == 3 and image.shape[2] in (1, 2, 3, 4):
        colour = image[:, :, :1] if image.shape[2] <= 2 else image[:, :, :3]
    elif image.ndim == 2:
        colour = image[:, :, None]
    else:
        raise ConfigError(MAP_FIELD, f"{source!r} is an image of shape {image.shape}; expected grayscale or RGB(A)")
    if image.dtype.kind == "b":
        grid = ~colour[:, :, 0].astype(bool)
    elif image.dtype.kind in "iu":
        half = (float(np.iinfo(image.dtype).max) + 1.0) / 2.0
        grid = colour.astype(np.float64).mean(axis=2) < half
    elif image.dtype.kind == "f":
        grid = colour.astype(np.float64).mean(axis=2) < 0.5
    else:
        raise ConfigError(MAP_FIELD, f"{source!r} is an image of dtype {image.dtype}")
    return _checked(grid, source)


def _checked(grid: np.ndarray, source: str) -> np.ndarray:
    if grid.size == 0:
        raise ConfigError(MAP_FIELD, f"{source!r} is empty (shape {grid.shape})")
    if grid.all():
        raise ConfigError(MAP_FIELD, f"{source!r} has all cells occupied; a map needs free cells")
    return np.ascontiguousarray(grid, dtype=bool)


def random_obstacles(height: int, width: int, density: float, seed: int) -> np.ndarray:
    """Random axis-aligned rectangular obstacles until about `density` of the cells are occupied.

    Rectangles of sides 1 .. max(1, side // 6) are dropped uniformly inside the border ring, which
    stays free; they may overlap. The last rectangle may overshoot `density` by at most its own area.
    Free space need not be connected (waypoint graphs keep their largest component).

    Args:
        height, width: H, W (at least 3 each when `density` > 0).
        density: target occupied fraction, in [0, (H - 2)(W - 2) / (H W)).
        seed: seed of `np.random.default_rng`; the same seed gives the same grid.
    Returns:
        `[H, W]` bool, True = occupied.
    Raises:
        ConfigError: field `task.options.map_size` for sizes below 1, `task.options.obstacle_density` for a
            density out of range.
    """
    _check_size(height, width)
    interior = max(height - 2, 0) * max(width - 2, 0) / (height * width)
    if density < 0.0 or (density > 0.0 and density >= interior):
        raise ConfigError(
            "task.options.obstacle_density",
            f"must be in [0, {interior:.3f}) for a {height} x {width} map (its border stays free), got {density}",
        )
    rng = np.random.default_rng(seed)
    grid = np.zeros((height, width), dtype=bool)
    max_h = max(1, min(height - 2, height // 6))
    max_w = max(1, min(width - 2, width // 6))
    target = density * height * width
    occupied = 0
    while occupied < target:
        rect_h = int(rng.integers(1, max_h + 1))
        rect_w = int(rng.integers(1, max_w + 1))
        top = int(rng.integers(1, height - rect_h))
        left = int(rng.integers(1, width - rect_w))
        rect = grid[top : top + rect_h, left : left + rect_w]
        occupied += int(rect.size - rect.sum())
        rect[:] = True
    return grid


def city_roads(height: int, width: int, seed: int, block: int = 12, road: int = 3) -> np.ndarray:
    """A city: rectangular buildings on a jittered grid of blocks, separated by straight roads.

    Along each axis, blocks of `block` cells (each jittered by up to a third of `block`; the last one
    shrunk to fit when it can) alternate with roads of `road` cells, starting and ending with a road,
    so the border is free and the roads form one connected network. Each block is one building, or,
    with probability 1/2 when its longer side has at least 5 cells, two buildings split across that
    side by a one-cell alley. No gap between buildings is wider than `road`, so with
    `road` <= 2 * perimeter the waypoints near buildings stay connected.

    Args:
        height, width: H, W.
        seed: seed of `np.random.default_rng`; the same seed gives the same grid.
        block: nominal block side in cells (>= 1).
        road: road width in cells (>= 1).
    Returns:
        `[H, W]` bool, True = occupied (all free when the grid is too small for one block).
    Raises:
        ConfigError: field `task.options.map_size` for sizes below 1.
        ValueError: for `block` or `road` below 1.
    """
    _check_size(height, width)
    if block < 1 or road < 1:
        raise ValueError(f"city_roads: block and road must be >= 1, got {block}, {road}")
    rng = np.random.default_rng(seed)
    rows = _block_spans(height, block, road, rng)
    cols = _block_spans(width, block, road, rng)
    grid = np.zeros((height, width), dtype=bool)
    for top, bottom in rows:
        for left, right in cols:
            grid[top:bottom, left:right] = True
            split = rng.random() < 0.5
            if bottom - top >= right - left and bottom - top >= 5 and split:
                grid[int(rng.integers(top + 2, bottom - 2)), left:right] = False
            elif right - left > bottom - top and right - left >= 5 and split:
                grid[top:bottom, int(rng.integers(left + 2, right - 2))] = False
    return grid


def _check_size(height: int, width: int) -> None:
    if height < 1 or width < 1:
        raise ConfigError(
            "task.options.map_size", f"a generated map needs height and width >= 1, got {height} x {width}"
        )


def _block_spans(length: int, block: int, road: int, rng: np.random.Generator) -> list[tuple[int, int]]:
    """Half-open `(start, stop)` spans of the blocks along one axis, each with a road before and after."""
    jitter = block // 3
    spans = []
    start = road
    while True:
        size = max(1, block + int(rng.integers(-jitter, jitter + 1)))
        room = length - road - start
        if room < max(1, block - jitter):
            return spans
        size = min(size, room)
        spans.append((start, start + size))
        start += size + road
