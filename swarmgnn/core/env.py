"""The batched team-environment and expert protocols every task, learner and expert shares."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import torch
from torch import Tensor

from swarmgnn.core.graph import GraphBatch
from swarmgnn.core.spaces import ActionSpace

Observation = dict[str, Tensor]
"""A batched observation: named tensors whose first dimension is the environment `[B, ...]`.

A task's graph builder turns it into a `GraphBatch`; replay buffers store it as it is.
"""


class GraphBuilder(Protocol):
    """Turns a batched observation (any batch size) into one `GraphBatch`."""

    node_dim: int
    edge_dim: int

    def __call__(self, obs: Observation) -> GraphBatch: ...


@dataclass
class StepResult:
    """What `TeamEnv.step` returns for all B environments.

    Attributes:
        obs: next observation; for environments that finished, the first observation
            of their new episode (the env reset them).
        reward: `[B, N]` per-robot reward.
        terminated: `[B]` bool, the episode ended in a terminal state.
        truncated: `[B]` bool, the episode hit its step limit.
        final_obs: observation reached by the step, before any reset `[B, ...]`;
            learners bootstrap from it where `truncated`.
        info: `team_reward [B]`; at episode ends (`terminated | truncated`):
            `episode_return [B]` (sum over steps of the team reward) and one `[B]`
            tensor per task metric, prefixed `metric/`. A task may add per-step
            diagnostics under other keys (data_distribution: `aoi [B]`); evaluations read
            only `episode_return` and the metrics.
    """

    obs: Observation
    reward: Tensor
    terminated: Tensor
    truncated: Tensor
    final_obs: Observation
    info: dict[str, Tensor] = field(default_factory=dict)

    @property
    def done(self) -> Tensor:
        return self.terminated | self.truncated


@runtime_checkable
class TeamEnv(Protocol):
    """B environments of a team of N robots, stepped in one call.

    Finished environments are reset inside `step`. Everything is a tensor on `device`.

    `get_state()` captures everything that decides the env's future given the same actions: the
    simulated state, the task's variables, step counters, running returns and metric sums, and the
    env's own random streams. `set_state(state)` on an env built from the same spec (same sizes,
    options and device) makes its next `step`s give bit-identical observations, rewards, dones and
    infos to the env the state came from. The state holds tensors (and nested dicts and lists of
    them) only, so a checkpoint with it loads with `torch.load(weights_only=True)`.
    """

    num_envs: int
    n_agents: int
    action_space: ActionSpace
    device: torch.device
    max_steps: int
    graph_builder: GraphBuilder
    metric_names: tuple[str, ...]

    def reset(self, seed: int | None = None) -> Observation: ...

    def step(self, actions: Tensor) -> StepResult: ...

    def state(self) -> dict[str, Tensor]:
        """The full batched state (positions `[B, N, 2]`, goals, obstacles...) for experts and critics."""
        ...

    def get_state(self) -> dict[str, Any]:
        """Everything `set_state` needs to continue exactly from here (tensors only)."""
        ...

    def set_state(self, state: dict[str, Any]) -> None:
        """Continue from a `get_state()` of an env of the same spec."""
        ...


class Expert(Protocol):
    """A controller that sees the whole state: `act(state) -> actions` `[B, N]` (discrete) or
    `[B, N, A]` (continuous, multi-discrete), in the env's action space."""

    def act(self, state: dict[str, Tensor]) -> Tensor: ...


@runtime_checkable
class RespondingExpert(Expert, Protocol):
    """An expert whose labels answer what the team does: `respond(state, actions)` gives each robot
    its best action when its teammates play `actions` (same shape as `act`'s). DAgger asks it about
    the learner's own actions."""

    def respond(self, state: dict[str, Tensor], actions: Tensor) -> Tensor: ...
