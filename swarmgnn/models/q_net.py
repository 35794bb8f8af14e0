"""Q-networks for DQN: any backbone, then one Linear layer to Q-values per robot.

`gnn_q` takes any backbone by name; `gat_q` is its GAT preset with the option names (and the
checkpoint layout) that the first GAT Q-network had.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from torch import Tensor, nn

from swarmgnn.core.components import ModelConfig
from swarmgnn.core.config import Config, setting
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.graph import GraphBatch
from swarmgnn.core.spaces import ActionSpace, DiscreteActions
from swarmgnn.models.backbones import backbone_outputs, backbone_spec, parse_backbone_spec
from swarmgnn.models.gnn import GNNBackbone, GNNConfig
from swarmgnn.models.mlp import ACTIVATION_NAMES


class QNetwork(nn.Module):
    """`Linear(backbone.out_dim, n_actions)` on the backbone's outputs at the robot nodes (the only
    rows it computes where the backbone can: `backbone_outputs`).

    Args:
        backbone: maps a `GraphBatch` to `[V, out_dim]` and has an int `out_dim`.
        n_actions: number of discrete actions.

    `forward(graph) -> [B, N, n_actions]`, in `graph.agent_index` order.
    """

    def __init__(self, backbone: nn.Module, n_actions: int) -> None:
        super().__init__()
        self.backbone = backbone
        self.out = nn.Linear(backbone.out_dim, n_actions)

    def forward(self, graph: GraphBatch) -> Tensor:
        robots = graph.agent_index
        return self.out(backbone_outputs(self.backbone, graph, robots.reshape(-1))[robots])


@dataclass
class GATQNetConfig(ModelConfig):
    """Options of `gat_q` (kept as the first GAT Q-network named them; checkpoints record them).

    `hidden`: widths of the GAT layers; `head`: widths of the Linear layers before the
    Q-value output. `self_loops` adds each node to its own neighbourhood so a robot's own
    state always reaches its output (the thesis network had none: preset `thesis`).
    `edge_features` passes the edge features (relative position, distance) to attention.
    `residual` adds a root weight (a linear map of the node's own input) to every layer.
    """

    name: ClassVar[str] = "gat_q"
    description: ClassVar[str] = "3 GATConv layers (hidden 32) + Linear 32 + Linear -> Q-values per robot"
    presets: ClassVar[dict[str, dict[str, Any]]] = {
        "thesis": {"self_loops": False, "edge_features": False, "residual": False},
    }

    hidden: tuple[int, ...] = setting((32, 32, 32), "widths of the GAT layers", ge=1, min_len=1)
    head: tuple[int, ...] = setting((32,), "widths of the Linear layers before the Q-values", ge=1)
    heads: int = setting(1, "attention heads (averaged)", ge=1, le=64)
    self_loops: bool = setting(True, "each node is its own neighbour")
    edge_features: bool = setting(True, "attention reads the edge features")
    residual: bool = setting(True, "root weight on every layer")
    activation: str = setting("relu", "activation after each layer", choices=ACTIVATION_NAMES)

    def build(self, node_dim: int, edge_dim: int, action_space: ActionSpace) -> nn.Module:
        return GATQNet(node_dim, edge_dim, _n_actions(action_space), self)


@dataclass
class GnnQConfig(ModelConfig):
    """Options of `gnn_q`: `backbone` names a registered backbone; the other keys are its settings
    (`{backbone: gnn, conv: transformer, hidden: [32, 32]}`)."""

    name: ClassVar[str] = "gnn_q"
    description: ClassVar[str] = "any registered backbone (option `backbone`, default gnn) + Linear -> Q-values"

    backbone: Config = setting(GNNConfig(), "the backbone: its name under `backbone`, its settings beside it")

    @classmethod
    def parse_mapping(cls, raw: Any, path: str) -> GnnQConfig:
        return cls(parse_backbone_spec(raw or {}, path))

    def to_dict(self) -> dict[str, Any]:
        return backbone_spec(self.backbone)

    def build(self, node_dim: int, edge_dim: int, action_space: ActionSpace) -> nn.Module:
        return QNetwork(self.backbone.build(node_dim, edge_dim), _n_actions(action_space))


def _n_actions(action_space: ActionSpace) -> int:
    if not isinstance(action_space, DiscreteActions):
        raise ConfigError("model.name", f"Q-networks need discrete actions, the task has {action_space.kind}")
    return action_space.n


class GATQNet(QNetwork):
    """`gat_q`: `QNetwork` over the `gnn` backbone with `conv: gat`.

    Loads state dicts of the first GATQNet (keys `convs.*`, `head.{0,2,..}.*`, with the
    Q-value layer last in `head`) as well as its own (`backbone.*`, `out.*`).
    """

    def __init__(self, node_dim: int, edge_dim: int, n_actions: int, config: GATQNetConfig) -> None:
        # Every gat_q setting is a gnn setting of the same name.
        gnn = GNNConfig(conv="gat", **{f.name: getattr(config, f.name) for f in dataclasses.fields(config)})
        super().__init__(GNNBackbone(node_dim, edge_dim, gnn), n_actions)
        self.config = config

    def load_state_dict(self, state_dict: Mapping[str, Any], strict: bool = True, assign: bool = False) -> Any:
        if any(key.startswith("convs.") for key in state_dict):
            state_dict = _from_first_layout(state_dict, len(self.config.head))
        return super().load_state_dict(state_dict, strict=strict, assign=assign)


def _from_first_layout(state_dict: Mapping[str, Any], n_head: int) -> dict[str, Any]:
    """Rename the first GATQNet's keys: `convs.*` -> `backbone.convs.*`; its head
    `Sequential(Linear, act, ..., Linear)` -> `backbone.head.*` (same indices) and `out.*`."""
    renamed = {}
    for key, value in state_dict.items():
        if key.startswith("convs."):
            key = "backbone." + key
        elif key.startswith("head."):
            index, rest = key[len("head.") :].split(".", 1)
            key = "out." + rest if int(index) == 2 * n_head else f"backbone.head.{index}.{rest}"
        renamed[key] = value
    return renamed
