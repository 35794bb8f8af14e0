"""`cnn` backbone: each robot's own image through a small CNN (conv, tanh, x3; flatten; Linear, tanh).

The CNN of "Decentralized Multi-Robot Control with Deep Reinforcement Learning": three
convolutions of one odd kernel size (3, 5 or 7; padding kernel // 2, so a layer of stride s maps
S pixels to ceil(S / s)), strides (2, 2, 1), a tanh after each, then one tanh Linear layer.
The paper compares the channel sets [8, 8, 8], [16, 16, 16], [16, 16, 8] and [64, 32, 16]
(presets `c8_8_8`, `c16_16_16`, `c16_16_8`, `c64_32_16`) with kernels 3, 5 and 7.

It reads `graph.agent_image [B, N, C, S, S]` (uint8 in 0..255, scaled by 1/255 here, or float in
[0, 1]) and nothing else: a robot sees what its image shows, no other robot's features.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import torch
from torch import Tensor, nn

from swarmgnn.core.components import BackboneConfig
from swarmgnn.core.config import setting
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.graph import GraphBatch

KERNELS = (3, 5, 7)
DEFAULT_PATH = "model.options.actor"  # where a config built in Python (not parsed) is said to sit


def config_path(config: Any) -> str:
    """The key path a backbone config was last parsed under (`check(path)` records it), for errors at run time."""
    return getattr(config, "_path", DEFAULT_PATH)


def conv_size(size: int, kernel: int, stride: int) -> int:
    """Output side of a convolution with padding `kernel // 2` (odd kernel): `ceil(size / stride)`."""
    return (size + 2 * (kernel // 2) - kernel) // stride + 1


@dataclass
class CNNConfig(BackboneConfig):
    """Options of the `cnn` backbone.

    - `channels`: output channels of each convolution (the paper: [8, 8, 8], [16, 16, 16],
      [16, 16, 8], [64, 32, 16]; presets `c8_8_8`, ...).
    - `strides`: the stride of each convolution, one per entry of `channels`.
    - `kernel`: the kernel size of every convolution: 3, 5 or 7; padding `kernel // 2`.
    - `linear`: width of the tanh Linear layer after the flattened convolutions; the output width.
    - `image_size`, `in_channels`: S and C of the task's `agent_image [B, N, C, S, S]`; they fix
      the flattened size, so a task with other images raises a `ConfigError` naming them.
    """

    name: ClassVar[str] = "cnn"
    description: ClassVar[str] = "each robot's own image (agent_image) through conv-tanh x3 + tanh Linear"
    presets: ClassVar[dict[str, dict[str, Any]]] = {
        "c8_8_8": {"channels": [8, 8, 8]},
        "c16_16_16": {"channels": [16, 16, 16]},
        "c16_16_8": {"channels": [16, 16, 8]},
        "c64_32_16": {"channels": [64, 32, 16]},
    }

    channels: tuple[int, ...] = setting((8, 8, 8), "output channels of each convolution", ge=1, min_len=1)
    strides: tuple[int, ...] = setting((2, 2, 1), "stride of each convolution (one per channels entry)", ge=1)
    kernel: int = setting(3, "kernel size of every convolution (3, 5 or 7; padding kernel // 2)", ge=3, le=7)
    linear: int = setting(16, "width of the tanh Linear layer after the convolutions (the output width)", ge=1)
    image_size: int = setting(64, "S, pixels per side of the task's agent_image", ge=1)
    in_channels: int = setting(3, "C, channels of the task's agent_image (3: RGB)", ge=1)

    def check(self, path: str) -> None:
        if self.kernel not in KERNELS:
            raise ConfigError(f"{path}.kernel", f"must be one of {', '.join(map(str, KERNELS))}, got {self.kernel}")
        if len(self.strides) != len(self.channels):
            raise ConfigError(
                f"{path}.strides",
                f"needs one stride per convolution ({len(self.channels)} channels entries), got {list(self.strides)}",
            )
        object.__setattr__(self, "_path", path)  # not a setting: errors at run time name the fields under it

    def feature_size(self) -> int:
        """`(channels[-1], side, side)` flattened: the Linear layer's input width."""
        side = self.image_size
        for stride in self.strides:
            side = conv_size(side, self.kernel, stride)
        return self.channels[-1] * side * side

    def build(self, node_dim: int, edge_dim: int) -> nn.Module:
        return CNNBackbone(node_dim, edge_dim, self)


def robots_are_the_nodes(graph: GraphBatch) -> bool:
    """The robots are all the nodes, in order (`agent_index` is `arange(V).view(B, N)`), as `robot_rows` checks."""
    if graph.complete_team is not None:
        return True
    flat = graph.agent_index.reshape(-1)
    return flat.numel() == graph.num_nodes and torch.equal(flat, torch.arange(flat.numel(), device=flat.device))


class CNNBackbone(nn.Module):
    """The robots' images through one CNN (shared weights): `forward(graph) -> [V, out_dim]`.

    Args:
        node_dim, edge_dim: unused (kept so every backbone builds alike); the input is `graph.agent_image`.

    Robot rows hold the embedding of their own image, other nodes (landmarks) zeros; `out_dim` is
    `linear`. All B * N images go through the convolutions in one call. `encode(images [M, C, S, S])
    -> [M, out_dim]` is the CNN alone.
    """

    def __init__(self, node_dim: int, edge_dim: int, config: CNNConfig) -> None:
        super().__init__()
        self.config = config
        self.path = config_path(config)
        layers: list[nn.Module] = []
        width = config.in_channels
        for channels, stride in zip(config.channels, config.strides, strict=True):
            layers += [nn.Conv2d(width, channels, config.kernel, stride, padding=config.kernel // 2), nn.Tanh()]
            width = channels
        self.convs = nn.Sequential(*layers)
        self.linear = nn.Sequential(nn.Flatten(), nn.Linear(config.feature_size(), config.linear), nn.Tanh())
        self.out_dim = config.linear

    def encode(self, images: Tensor) -> Tensor:
        """`[M, C, S, S]` images (uint8 0..255 or float 0..1) -> `[M, out_dim]` embeddings."""
        dtype = self.linear[1].weight.dtype
        # Channels-last convolutions run about 1.8x faster here (CPU, fwd + bwd); same numbers.
        # The reorder is done on the input's own dtype (bytes for uint8), and `to` keeps it.
        x = images.contiguous(memory_format=torch.channels_last).to(dtype)
        if images.dtype == torch.uint8:
            x = x.div_(255)  # `to` made a new float tensor
        return self.linear(self.convs(x))

    def images(self, graph: GraphBatch) -> Tensor:
        """`graph.agent_image` checked against the settings, as `[B * N, C, S, S]`."""
        images = graph.agent_image
        if images is None:
            raise ConfigError(
                "task.options.image_obs",
                f"the cnn backbone ({self.path}) reads each robot's image, but the task gives no images"
                " (graph.agent_image is None); set task.options.image_obs: true",
            )
        b, n = graph.agent_index.shape
        if images.dim() != 5 or tuple(images.shape[:2]) != (b, n):
            raise ConfigError(
                f"{self.path}.image_size",
                f"agent_image must be [B, N, C, S, S] = [{b}, {n}, C, S, S], got {list(images.shape)}",
            )
        c, height, width = images.shape[2:]
        size = self.config.image_size
        if (height, width) != (size, size):
            raise ConfigError(
                f"{self.path}.image_size",
                f"is {size}, but the task's images are {height}x{width} pixels; set it to the task's image size",
            )
        if c != self.config.in_channels:
            raise ConfigError(
                f"{self.path}.in_channels", f"is {self.config.in_channels}, but the task's images have {c} channels"
            )
        return images.reshape(b * n, c, size, size)

    def forward(self, graph: GraphBatch) -> Tensor:
        h = self.encode(self.images(graph))  # [B * N, out_dim], robot order
        if robots_are_the_nodes(graph):
            return h
        rows = graph.agent_index.reshape(-1)
        return h.new_zeros(graph.num_nodes, self.out_dim).index_copy(0, rows, h)
