"""Action spaces of robot teams, and the 3x3 grid of discrete moves used by the swarm tasks."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import torch
from torch import Tensor


@dataclass(frozen=True)
class DiscreteActions:
    """`n` discrete actions per robot; a batch of actions is an int64 tensor `[B, N]`."""

    kind: ClassVar[str] = "discrete"

    n: int

    def sample(
        self, shape: tuple[int, ...], device: torch.device | str = "cpu", generator: torch.Generator | None = None
    ) -> Tensor:
        return torch.randint(0, self.n, shape, device=device, generator=generator)


@dataclass(frozen=True)
class ContinuousActions:
    """`dim` real actions per robot in the box [low, high]; a batch is a float tensor `[B, N, dim]`."""

    kind: ClassVar[str] = "continuous"

    dim: int
    low: float = -1.0
    high: float = 1.0

    def sample(
        self, shape: tuple[int, ...], device: torch.device | str = "cpu", generator: torch.Generator | None = None
    ) -> Tensor:
        """Uniform actions `[*shape, dim]` in the box."""
        u = torch.rand((*shape, self.dim), device=device, generator=generator)
        return self.low + (self.high - self.low) * u


@dataclass(frozen=True)
class MultiDiscreteActions:
    """One choice per component, component c among `nvec[c]` values; a batch is int64 `[B, N, len(nvec)]`."""

    kind: ClassVar[str] = "multi_discrete"

    nvec: tuple[int, ...]

    def sample(
        self, shape: tuple[int, ...], device: torch.device | str = "cpu", generator: torch.Generator | None = None
    ) -> Tensor:
        high = torch.tensor(self.nvec, device=device)
        u = torch.rand((*shape, len(self.nvec)), device=device, generator=generator)
        return (u * high).long().clamp_max(high - 1)


@dataclass(frozen=True)
class EdgeChoiceActions:
    """Each robot picks one of its candidate edges (e.g. the next waypoint on a graph).

    The candidates are edges of the observation graph whose target is the robot's node
    and whose `candidate` flag is set; a batch of actions is int64 `[B, N]`, the index of
    the chosen edge among that robot's candidates in edge order. `max_candidates` bounds
    the count per robot.
    """

    kind: ClassVar[str] = "edge_choice"

    max_candidates: int

    def sample(
        self, shape: tuple[int, ...], device: torch.device | str = "cpu", generator: torch.Generator | None = None
    ) -> Tensor:
        """Uniform slots in `[0, max_candidates)`, blind to how many candidates each robot has (the
        coverage task reads a slot past a robot's last candidate as staying; its `random` baseline
        draws among each robot's own candidates instead)."""
        return torch.randint(0, self.max_candidates, shape, device=device, generator=generator)


ActionSpace = DiscreteActions | ContinuousActions | MultiDiscreteActions | EdgeChoiceActions
# The `kind` of each action space: what tasks declare and models say they support.
ACTION_TYPES = ("discrete", "continuous", "multi_discrete", "edge_choice")

# The 9 moves of a holonomic robot: 3 choices per axis. The flat index follows VMAS's
# discrete encoding for discrete_action_nvec=[3, 3]: index = 3 * cx + cy, where per axis
# the code c is 0 for no push, 1 for -u_range and 2 for +u_range.
_CODE_OF_SIGN = torch.tensor([1, 0, 2])  # sign -1, 0, +1 -> code
_SIGN_OF_CODE = torch.tensor([0.0, -1.0, 1.0])  # code -> sign


def grid_action_from_signs(signs: Tensor) -> Tensor:
    """Flat grid action from per-axis signs.

    Args:
        signs: `[..., 2]` with values in {-1, 0, 1}.
    Returns:
        `[...]` int64 actions in [0, 9).
    """
    codes = _CODE_OF_SIGN.to(signs.device)[(signs.long() + 1)]
    return codes[..., 0] * 3 + codes[..., 1]


def grid_signs_from_action(actions: Tensor) -> Tensor:
    """Per-axis signs `[..., 2]` (floats in {-1, 0, 1}) of flat grid actions `[...]`."""
    table = _SIGN_OF_CODE.to(actions.device)
    return torch.stack([table[actions // 3], table[actions % 3]], dim=-1)
