"""The learner protocol every training algorithm (DQN, PPO, BC, DAgger) satisfies, and the typed
statistics one of its iterations returns."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import torch
from torch import Tensor, nn


@dataclass
class IterationStats:
    """What one `Learner.iterate()` reports.

    Attributes:
        episodes: the episodes that ended during the iteration, or None when none did:
            `episode_return` and one `metric/NAME` per task metric, each `[n_finished]`.
        loss: the mean training loss of the iteration's gradient steps; None when it took none.
        epsilon: the exploration rate the iteration acted with (epsilon-greedy learners only).
        values: the learner-specific values its `log_keys` name (those it has this iteration).
    """

    episodes: dict[str, Tensor] | None = None
    loss: float | None = None
    epsilon: float | None = None
    values: dict[str, float] = field(default_factory=dict)


@runtime_checkable
class Learner(Protocol):
    """A training algorithm over a `TeamEnv`, driven by the experiment's run loop.

    `start(seed)` resets the environments; every `iterate()` then collects experience (one
    batched step or one rollout of B environments) and takes the gradient steps due, and
    reports them as `IterationStats`.

    `state_dict()` is complete: weights, optimizer, buffers, counters, the observation to act on
    next, any window of steps not yet stored, the learner's own `torch.Generator`s and its expert's.
    `load_state_dict` into a learner built from the same config (with the env's state restored
    by `TeamEnv.set_state` and the global streams by `seeding.set_rng_state`) continues exactly,
    without `start`: its next `iterate()` gives what the original's would have. The state holds
    tensors, numbers and nested dicts and lists of them (`torch.load(weights_only=True)` reads it).

    Attributes:
        transitions: environment transitions collected so far (a batched step of B environments is B).
        updates: gradient steps taken so far.
        log_keys: the names of the learner-specific `IterationStats.values` (may be empty); the
            run averages each over a metrics row and writes it as a column of that name.
    """

    transitions: int
    updates: int
    log_keys: tuple[str, ...]

    @property
    def policy_net(self) -> nn.Module:
        """The network that acts once training is done (the one validation and evaluation run)."""
        ...

    def start(self, seed: int) -> None: ...

    def iterate(self) -> IterationStats: ...

    def state_dict(self) -> dict[str, Any]: ...

    def load_state_dict(self, state: dict[str, Any]) -> None: ...


def tensors_to(value: Any, device: torch.device | str) -> Any:
    """`value` with every tensor in it (nested in dicts, lists and tuples) moved to `device`."""
    if isinstance(value, Tensor):
        return value.to(device)
    if isinstance(value, dict):
        return {k: tensors_to(v, device) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return type(value)(tensors_to(v, device) for v in value)
    return value
