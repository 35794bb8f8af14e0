"""The config classes of the four kinds of registered component, with the capabilities each declares.

A registry entry is one of these classes: it carries the component's settings (typed fields,
see `swarmgnn.core.config`), builds the component, and says what it can be combined with, so a
config is checked whole before anything is built.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar

from torch import nn

from swarmgnn.core.config import Config

if TYPE_CHECKING:
    from swarmgnn.core.env import Expert, TeamEnv
    from swarmgnn.core.spaces import ActionSpace

NETWORKS = ("q_network", "actor_critic")  # what a learner trains / what a model is


class TaskConfig(Config):
    """`task.options` of a task: its own settings. `action_type` is the `kind` of its action space
    (a property where the options choose it: the VMAS tasks' `continuous_actions`)."""

    action_type: ClassVar[str] = "discrete"
    # The experts `swarmgnn eval` runs beside a policy, and the one whose return is 1 in the
    # normalized return (idle is 0).
    baselines: ClassVar[tuple[str, ...]] = ("random", "idle", "goal_seeking")
    normalizing_expert: ClassVar[str] = "goal_seeking"
    spec_defaults: ClassVar[dict[str, Any]] = {}  # the task's defaults of the common settings (topology, ...)

    def check_task(self, spec: Any, path: str) -> None:
        """Rules between these options and the task's common settings (`spec`: `TaskSpec`); `path` is `task`."""

    def build(self, spec: Any, device: str, seed: int) -> TeamEnv:
        """The batched env of `spec` (a `TaskSpec` whose `options` is this instance)."""
        raise NotImplementedError


class BackboneConfig(Config):
    """A backbone's settings; it builds `forward(graph) -> [V, out_dim]` with an int `out_dim`."""

    def build(self, node_dim: int, edge_dim: int) -> nn.Module:
        raise NotImplementedError


class ModelConfig(Config):
    """`model.options` of a model. `network`: "q_network" or "actor_critic"; `action_types`: the
    action-space kinds it can act in."""

    network: ClassVar[str] = "q_network"
    action_types: ClassVar[tuple[str, ...]] = ("discrete",)

    def build(self, node_dim: int, edge_dim: int, action_space: ActionSpace) -> nn.Module:
        raise NotImplementedError


class LearnerConfig(Config):
    """`learner.options` of a learner. `network`: the kind of model it trains; `expert_fields`: its
    settings that name an expert (the wiring builds that expert and hands it over); `needs_expert`:
    whether one of them must be set."""

    network: ClassVar[str] = "actor_critic"
    expert_fields: ClassVar[tuple[str, ...]] = ()
    needs_expert: ClassVar[bool] = False

    def for_run(self, total_transitions: int) -> LearnerConfig:
        """These settings for a run of `total_transitions` (settings that default to the run's length take it)."""
        return self

    def expert_name(self) -> str | None:
        """The expert these settings name, if any."""
        for field in self.expert_fields:
            value = getattr(self, field)
            if value is not None:
                return value
        return None

    def build(self, env: TeamEnv, net: nn.Module, expert: Expert | None = None) -> Any:
        """The learner (it satisfies `swarmgnn.core.learner.Learner`)."""
        raise NotImplementedError
