"""`ActorCritic`: a graph backbone + action head (the actor) and a value function (the critic).

One network acts for every robot (parameters shared across robots): the backbone maps the
`GraphBatch` to node embeddings `[V, H]`, the robots' rows `[B, N, H]` go to the action head.

Critic modes:
- `ippo`: per-robot value `[B, N]` from the critic's embedding of each robot, so each
  robot's critic sees what its actor sees (its graph neighbourhood).
- `mappo`: centralized, with an agent-specific global state: robot i's value reads its own
  critic embedding and the team's mean-pooled one, `[B, N]`; it learns robot i's return.
- `mappo_team`: centralized team value: the robots' critic embeddings mean-pooled over the
  team `[B, H]` -> `[B]`, broadcast to `[B, N]`; PPO then learns the team's mean reward and
  every robot gets the team's advantage (`team_value` is True).

`critic`: `"shared"` (the critic reads the actor's backbone embeddings), `null` (a separate
backbone with the actor's spec) or a backbone spec of its own (`{backbone: gnn, ...}`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import torch
from torch import Tensor, nn
from torch.distributions import Distribution

from swarmgnn.core.components import ModelConfig
from swarmgnn.core.config import Config, parse_config, setting
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.graph import GraphBatch
from swarmgnn.core.spaces import ACTION_TYPES, ActionSpace
from swarmgnn.models.backbones import BACKBONES, backbone_outputs, backbone_spec, parse_backbone_spec
from swarmgnn.models.gnn import GNNConfig
from swarmgnn.models.heads import (
    HeadConfig,
    PooledValueHead,
    TeamContextValueHead,
    ValueHead,
    build_head,
)

CRITIC_MODES = ("ippo", "mappo", "mappo_team")
ACTOR_CRITIC = "actor_critic"  # the model name configs give for this network
SHARED = "shared"  # `critic: shared`: the critic reads the actor's embeddings


def _parse_actor(raw: Any, path: str) -> Config:
    if isinstance(raw, Mapping) and not isinstance(raw.get("backbone"), str):
        raise ConfigError(f"{path}.backbone", f"must name a backbone; allowed: {', '.join(BACKBONES.names())}")
    return parse_backbone_spec(raw, path)


def _parse_critic(raw: Any, path: str) -> Config | str | None:
    if raw is None or raw == SHARED:
        return raw
    if isinstance(raw, str):
        raise ConfigError(path, f"allowed: {SHARED!r}, null or a backbone spec; got {raw!r}")
    return _parse_actor(raw, path)


def _dump_critic(value: Config | str | None) -> Any:
    return backbone_spec(value) if isinstance(value, Config) else value


@dataclass
class ActorCriticConfig(ModelConfig):
    """Options of the `actor_critic` model.

    - `actor`: backbone spec, `{backbone: <name>, **its options}` (e.g. `{backbone: gnn, conv: gat,
      hidden: [32, 32, 32]}`).
    - `critic`: `"shared"`, `null` (same spec as the actor, own weights) or a backbone spec.
    - `critic_mode`: "ippo", "mappo" or "mappo_team" (see the module docstring).
    - `head`: options of the action head (`HeadConfig`).
    - `value_hidden`: widths of the value MLP after the critic's embeddings.
    """

    name: ClassVar[str] = ACTOR_CRITIC
    description: ClassVar[str] = "backbone + action head + critic (IPPO/MAPPO); the model of ppo, bc and dagger"
    network: ClassVar[str] = "actor_critic"
    action_types: ClassVar[tuple[str, ...]] = ACTION_TYPES

    actor: Config = setting(
        GNNConfig(), "backbone spec {backbone: NAME, ...its settings}", parse=_parse_actor, dump=backbone_spec
    )
    critic: Config | str | None = setting(
        None,
        "'shared' (the actor's embeddings), null (the actor's spec, own weights) or a backbone spec",
        parse=_parse_critic,
        dump=_dump_critic,
    )
    critic_mode: str = setting("ippo", "ippo, mappo (agent-specific global state) or mappo_team", choices=CRITIC_MODES)
    head: HeadConfig = setting(HeadConfig(), "the action head's settings")
    value_hidden: tuple[int, ...] = setting((64,), "widths of the value MLP after the critic's embeddings", ge=1)

    def build(self, node_dim: int, edge_dim: int, action_space: ActionSpace) -> nn.Module:
        return build_actor_critic(action_space, node_dim, edge_dim, self)


def actor_critic_config(options: Mapping[str, Any] | ActorCriticConfig | None) -> ActorCriticConfig:
    """A checked `ActorCriticConfig` from a mapping (errors name `model.options.<field>`)."""
    return parse_config(ActorCriticConfig, options, "model.options")


def robot_rows(node_h: Tensor, agent_index: Tensor) -> Tensor:
    """`node_h[agent_index]`: the robots' rows `[B, N, H]` of node features `[V, H]`.

    A view, with no gather and no scatter in the backward pass, when the robots are all the nodes in
    order (`agent_index` is `arange(V).view(B, N)`, as in graphs without landmark nodes).
    """
    flat = agent_index.reshape(-1)
    if flat.numel() == node_h.shape[0] and torch.equal(flat, torch.arange(flat.numel(), device=flat.device)):
        return node_h.reshape(*agent_index.shape, node_h.shape[-1])
    return node_h[agent_index]


class ActorCritic(nn.Module):
    """Actor (backbone + action head) and critic (backbone or shared + value head) over one graph.

    Args:
        action_space: the env's action space (picks the head).
        actor_backbone: `forward(graph) -> [V, H]` with `out_dim` H.
        critic_backbone: the critic's own backbone, or None to read the actor's embeddings.
        critic_mode: "ippo", "mappo" or "mappo_team".
        head: `HeadConfig` (or its mapping) of the action head.
        value_hidden: widths of the value MLP.
        edge_dim: edge feature width (edge-choice heads score edges with it).
    """

    def __init__(
        self,
        action_space: ActionSpace,
        actor_backbone: nn.Module,
        critic_backbone: nn.Module | None = None,
        critic_mode: str = "ippo",
        head: HeadConfig | Mapping[str, Any] | None = None,
        value_hidden: tuple[int, ...] = (64,),
        edge_dim: int = 0,
    ) -> None:
        super().__init__()
        if critic_mode not in CRITIC_MODES:
            raise ConfigError(
                "model.options.critic_mode", f"unknown {critic_mode!r}; allowed: {', '.join(CRITIC_MODES)}"
            )
        self.action_space = action_space
        self.critic_mode = critic_mode
        self.actor_backbone = actor_backbone
        self.critic_backbone = critic_backbone
        self.head = build_head(action_space, int(actor_backbone.out_dim), head, edge_dim=edge_dim)
        critic_dim = int((critic_backbone or actor_backbone).out_dim)
        value_class = {"ippo": ValueHead, "mappo": TeamContextValueHead, "mappo_team": PooledValueHead}[critic_mode]
        self.value_head = value_class(critic_dim, tuple(value_hidden))

    @property
    def team_value(self) -> bool:
        """One value for the whole team (`mappo_team`): learners then use the team's mean reward."""
        return self.critic_mode == "mappo_team"

    # --- actor ------------------------------------------------------------------------
    def _actor(self, graph: GraphBatch) -> tuple[Distribution, Tensor]:
        node_h = backbone_outputs(self.actor_backbone, graph, self.head.read_nodes(graph))
        return self.head(robot_rows(node_h, graph.agent_index), graph, node_h), node_h

    def distribution(self, graph: GraphBatch) -> Distribution:
        """Per-robot action distribution, batch shape `[B, N]`."""
        return self._actor(graph)[0]

    def act(self, graph: GraphBatch, deterministic: bool = False) -> Tensor:
        """Actions `[B, N]` or `[B, N, A]`: sampled, or the head's mode when `deterministic`."""
        dist = self.distribution(graph)
        return self.head.mode(dist) if deterministic else dist.sample()

    # --- critic -----------------------------------------------------------------------
    def _value_from(self, graph: GraphBatch, actor_node_h: Tensor | None) -> Tensor:
        if self.critic_backbone is not None:
            node_h = backbone_outputs(self.critic_backbone, graph, graph.agent_index.reshape(-1))
        elif actor_node_h is not None:
            node_h = actor_node_h  # the head's read nodes include the robots
        else:
            node_h = backbone_outputs(self.actor_backbone, graph, graph.agent_index.reshape(-1))
        h = robot_rows(node_h, graph.agent_index)  # [B, N, H]
        value = self.value_head(h)
        if self.team_value:
            value = value.unsqueeze(-1).expand(-1, h.shape[1])
        return value

    def value(self, graph: GraphBatch) -> Tensor:
        """`[B, N]` values (`mappo_team`: the team value repeated for every robot)."""
        return self._value_from(graph, None)

    # --- both ---------------------------------------------------------------------------
    def distribution_and_value(self, graph: GraphBatch) -> tuple[Distribution, Tensor]:
        """Both at once (a shared backbone runs once)."""
        dist, node_h = self._actor(graph)
        return dist, self._value_from(graph, node_h)

    def evaluate_actions(self, graph: GraphBatch, actions: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """`(log_prob [B, N], entropy [B, N], value [B, N])` of `actions` in `graph`."""
        dist, value = self.distribution_and_value(graph)
        return dist.log_prob(actions), dist.entropy(), value

    def forward(self, graph: GraphBatch) -> Tensor:
        """Deterministic actions (so the module can be scripted into an evaluation loop)."""
        with torch.no_grad():
            return self.act(graph, deterministic=True)


def build_actor_critic(
    action_space: ActionSpace,
    node_dim: int,
    edge_dim: int,
    options: Mapping[str, Any] | ActorCriticConfig | None,
) -> ActorCritic:
    """Build an `ActorCritic` from options (see `ActorCriticConfig`); backbones come from their configs."""
    config = actor_critic_config(options)
    actor = config.actor.build(node_dim, edge_dim)
    critic = None
    if config.critic != SHARED:
        spec = config.critic if isinstance(config.critic, Config) else config.actor
        critic = spec.build(node_dim, edge_dim)
    return ActorCritic(
        action_space,
        actor,
        critic,
        critic_mode=config.critic_mode,
        head=config.head,
        value_hidden=config.value_hidden,
        edge_dim=edge_dim,
    )
