"""A batched scene to draw: layers of circles and axis-aligned boxes in B environments.

A `Scene` is a tuple of layers drawn in order, each later layer over the earlier ones, and
within a layer each shape over the shapes of lower index. A task allocation scene, for example,
is `Scene((obstacles, tasks, robots))`: box obstacles first, task circles over them, robots on
top. Every shape has a visibility flag per environment; an invisible shape (a finished task) is
not drawn. Pixels that no visible shape covers show the scene's background colour.

Coordinates are world coordinates (x right, y up), in the dtype the renderer computes in; every
tensor of a scene is on one device.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from swarmgnn.core.errors import ConfigError

WHITE = (1.0, 1.0, 1.0)


def _batched(value: Tensor | float | tuple[float, ...], lead: tuple[int, int], tail: tuple[int, ...], like: Tensor):
    """`value` given per batch [B, K, *tail], per shape [K, *tail], or for all [*tail] (a scalar
    where tail is empty), as a [B, K, *tail] tensor on `like`'s device (expanded, not copied)."""
    t = torch.as_tensor(value, device=like.device)
    if not t.is_floating_point():
        t = t.to(like.dtype)
    while t.dim() < len(lead) + len(tail):
        t = t.unsqueeze(0)
    return t.expand(*lead, *tail)


def _check(name: str, tensor: Tensor, shape: tuple[int, ...]) -> None:
    if tuple(tensor.shape) != shape:
        raise ConfigError(name, f"expected shape {list(shape)}, got {list(tensor.shape)}")


def _check_visible(name: str, visible: Tensor) -> None:
    if visible.dtype != torch.bool:
        raise ConfigError(name, f"expected a bool tensor, got {visible.dtype}")


@dataclass(frozen=True)
class Circles:
    """K circles in each of B environments.

    centre [B, K, 2] float; radius [B, K] (>= 0); colour [B, K, 3] RGB in [0, 1];
    visible [B, K] bool. A pixel is inside when its centre's squared distance to the circle's
    centre is <= radius^2. Build with `Circles.of` to give radius or colour once for all.
    """

    centre: Tensor
    radius: Tensor
    colour: Tensor
    visible: Tensor

    def __post_init__(self) -> None:
        if self.centre.dim() != 3 or self.centre.shape[-1] != 2:
            raise ConfigError("circles.centre", f"expected shape [B, K, 2], got {list(self.centre.shape)}")
        b, k, _ = self.centre.shape
        _check("circles.radius", self.radius, (b, k))
        _check("circles.colour", self.colour, (b, k, 3))
        _check("circles.visible", self.visible, (b, k))
        _check_visible("circles.visible", self.visible)

    @classmethod
    def of(
        cls,
        centre: Tensor,
        radius: Tensor | float,
        colour: Tensor | tuple[float, float, float],
        visible: Tensor | None = None,
    ) -> Circles:
        """Circles at `centre` [B, K, 2] with `radius` [B, K], [K] or a number, `colour`
        [B, K, 3], [K, 3] or one RGB triple, and `visible` [B, K] (default: all visible)."""
        b, k, _ = centre.shape
        return cls(
            centre,
            _batched(radius, (b, k), (), centre).to(centre.dtype),
            _batched(colour, (b, k), (3,), centre),
            torch.ones(b, k, dtype=torch.bool, device=centre.device) if visible is None else visible,
        )

    def shape_count(self) -> int:
        return self.centre.shape[1]


@dataclass(frozen=True)
class Boxes:
    """K axis-aligned boxes in each of B environments.

    centre [B, K, 2] float; half_size [B, K, 2] (half width, half height, >= 0); colour
    [B, K, 3] RGB in [0, 1]; visible [B, K] bool. A pixel is inside when
    |x - centre_x| <= half_width and |y - centre_y| <= half_height for its centre (x, y).
    Build with `Boxes.of` to give half sizes or colour once for all.
    """

    centre: Tensor
    half_size: Tensor
    colour: Tensor
    visible: Tensor

    def __post_init__(self) -> None:
        if self.centre.dim() != 3 or self.centre.shape[-1] != 2:
            raise ConfigError("boxes.centre", f"expected shape [B, K, 2], got {list(self.centre.shape)}")
        b, k, _ = self.centre.shape
        _check("boxes.half_size", self.half_size, (b, k, 2))
        _check("boxes.colour", self.colour, (b, k, 3))
        _check("boxes.visible", self.visible, (b, k))
        _check_visible("boxes.visible", self.visible)

    @classmethod
    def of(
        cls,
        centre: Tensor,
        half_size: Tensor | tuple[float, float],
        colour: Tensor | tuple[float, float, float],
        visible: Tensor | None = None,
    ) -> Boxes:
        """Boxes at `centre` [B, K, 2] with `half_size` [B, K, 2], [K, 2] or one (half width,
        half height), `colour` [B, K, 3], [K, 3] or one RGB triple, and `visible` [B, K]
        (default: all visible)."""
        b, k, _ = centre.shape
        return cls(
            centre,
            _batched(half_size, (b, k), (2,), centre).to(centre.dtype),
            _batched(colour, (b, k), (3,), centre),
            torch.ones(b, k, dtype=torch.bool, device=centre.device) if visible is None else visible,
        )

    def shape_count(self) -> int:
        return self.centre.shape[1]


Layer = Circles | Boxes


@dataclass(frozen=True)
class Scene:
    """Layers of shapes in B environments, drawn in the order given (later over earlier), over
    `background` (one RGB triple in [0, 1], white by default). Every layer has the same B; a
    layer may hold no shapes (K = 0)."""

    layers: tuple[Layer, ...]
    background: tuple[float, float, float] = WHITE

    def __post_init__(self) -> None:
        if not self.layers:
            raise ConfigError("scene.layers", "expected at least one layer")
        batch = {layer.centre.shape[0] for layer in self.layers}
        if len(batch) != 1:
            raise ConfigError("scene.layers", f"every layer needs the same number of environments, got {sorted(batch)}")
        if len(self.background) != 3:
            raise ConfigError("scene.background", f"expected one RGB triple, got {self.background!r}")

    @property
    def batch_size(self) -> int:
        return self.layers[0].centre.shape[0]

    @property
    def device(self) -> torch.device:
        return self.layers[0].centre.device

    @property
    def dtype(self) -> torch.dtype:
        return self.layers[0].centre.dtype

    def shape_count(self) -> int:
        """All shapes of one environment, over every layer."""
        return sum(layer.shape_count() for layer in self.layers)

    def palette(self) -> Tensor:
        """[B, 1 + shapes, 3] float32: the background, then every shape's colour in drawing order."""
        b = self.batch_size
        background = torch.tensor(self.background, dtype=torch.float32, device=self.device).expand(b, 1, 3)
        return torch.cat([background, *(layer.colour.to(torch.float32) for layer in self.layers)], dim=1)
