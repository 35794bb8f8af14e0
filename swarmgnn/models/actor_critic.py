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

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import torch
from torch import Tensor, nn
from torch.distributions import Distribution

from swarmgnn.core.errors import ConfigError
from swarmgnn.core.graph import GraphBatch
from swarmgnn.core.options import build_options
from swarmgnn.core.spaces import ActionSpace
from swarmgnn.models.heads import (
    HeadConfig,
    PooledValueHead,
    TeamContextValueHead,
    ValueHead,
    build_head,
    head_config,
)
from swarmgnn.models.mlp import check_widths

CRITIC_MODES = ("ippo", "mappo", "mappo_team")
ACTOR_CRITIC = "actor_critic"  # the model name configs give for this network

BackboneFactory = Callable[[str, int, int, dict[str, Any]], nn.Module]


@dataclass
class ActorCriticConfig:
    """Options of the `actor_critic` model.

    - `actor`: backbone spec, `{backbone: <name>, **its options}` (e.g. `{backbone: gnn, conv: gat,
      hidden: [32, 32, 32]}`).
    - `critic`: `"shared"`, `null` (same spec as the actor, own weights) or a backbone spec.
    - `critic_mode`: "ippo", "mappo" or "mappo_team" (see the module docstring).
    - `head`: options of the action head (`HeadConfig`).
    - `value_hidden`: widths of the value MLP after the critic's embeddings.
    """

    actor: dict = field(default_factory=lambda: {"backbone": "gnn"})
    critic: dict | str | None = None
    critic_mode: str = "ippo"
    head: dict = field(default_factory=dict)
    value_hidden: tuple[int, ...] = (64,)

    def validate(self, prefix: str = "model.options", check_backbones: bool = True) -> None:
        """ConfigError for a bad value; `check_backbones` also validates the backbone specs' options."""
        if self.critic_mode not in CRITIC_MODES:
            raise ConfigError(
                f"{prefix}.critic_mode", f"unknown {self.critic_mode!r}; allowed: {', '.join(CRITIC_MODES)}"
            )
        if isinstance(self.critic, str) and self.critic != "shared":
            raise ConfigError(f"{prefix}.critic", f"allowed: 'shared', null or a backbone spec; got {self.critic!r}")
        for name, spec in (("actor", self.actor), ("critic", self.critic)):
            if not isinstance(spec, dict):
                continue
            if not isinstance(spec.get("backbone"), str):
                raise ConfigError(f"{prefix}.{name}.backbone", "must name a backbone (e.g. gnn, graphnet, mlp)")
            if not check_backbones:
                continue
            from swarmgnn.models import backbone_config  # imported late: the package imports this module's users

            backbone_config(spec["backbone"], {k: v for k, v in spec.items() if k != "backbone"}, f"{prefix}.{name}")
        check_widths(self.value_hidden, f"{prefix}.value_hidden", allow_empty=True)
        head_config(self.head, f"{prefix}.head")


def actor_critic_config(options: dict[str, Any] | ActorCriticConfig, check_backbones: bool = True) -> ActorCriticConfig:
    """A validated `ActorCriticConfig` from a mapping (errors name `model.options.<field>`)."""
    config = (
        options
        if isinstance(options, ActorCriticConfig)
        else build_options(ActorCriticConfig, options, prefix="model.options")
    )
    config.validate(check_backbones=check_backbones)
    return config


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
        head: HeadConfig | dict | None = None,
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
        node_h = self.actor_backbone(graph)
        return self.head(node_h[graph.agent_index], graph, node_h), node_h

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
            node_h = self.critic_backbone(graph)
        else:
            node_h = actor_node_h if actor_node_h is not None else self.actor_backbone(graph)
        h = node_h[graph.agent_index]  # [B, N, H]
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


def _backbone(
    spec: dict[str, Any], node_dim: int, edge_dim: int, factory: BackboneFactory | None, prefix: str
) -> nn.Module:
    spec = dict(spec)
    name = spec.pop("backbone")
    if factory is not None:
        return factory(name, node_dim, edge_dim, spec)
    from swarmgnn.models import build_backbone  # the registry lives in the package; imported late, no cycle

    return build_backbone(name, node_dim, edge_dim, spec, prefix=prefix)


def build_actor_critic(
    action_space: ActionSpace,
    node_dim: int,
    edge_dim: int,
    options: dict[str, Any] | ActorCriticConfig,
    backbone_factory: BackboneFactory | None = None,
) -> ActorCritic:
    """Build an `ActorCritic` from options (see `ActorCriticConfig`); backbones come from
    `swarmgnn.models.build_backbone(name, node_dim, edge_dim, options)` unless a factory is given."""
    config = actor_critic_config(options, check_backbones=backbone_factory is None)
    actor = _backbone(config.actor, node_dim, edge_dim, backbone_factory, "model.options.actor")
    critic = None
    if config.critic != "shared":
        spec = config.critic if isinstance(config.critic, dict) else config.actor
        critic = _backbone(spec, node_dim, edge_dim, backbone_factory, "model.options.critic")
    return ActorCritic(
        action_space,
        actor,
        critic,
        critic_mode=config.critic_mode,
        head=config.head,
        value_hidden=config.value_hidden,
        edge_dim=edge_dim,
    )
