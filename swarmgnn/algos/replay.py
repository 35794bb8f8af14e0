"""A ring replay buffer of tensors: observations are stored as the env gives them, and
graphs are rebuilt from them in one batch at sampling time."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from swarmgnn.core.env import Observation


@dataclass
class TransitionBatch:
    """M sampled transitions: `obs`/`next_obs` `{key: [M, ...]}`, `actions [M, N]`,
    `rewards [M, N]`, `terminated [M]` (bool)."""

    obs: Observation
    actions: Tensor
    rewards: Tensor
    next_obs: Observation
    terminated: Tensor


class ReplayBuffer:
    """Holds up to `capacity` single-environment transitions; a batched add writes B at once."""

    def __init__(self, capacity: int, device: torch.device) -> None:
        self.capacity = capacity
        self.device = device
        self.storage: dict[str, Tensor] = {}
        self.position = 0
        self.size = 0

    def _allocate(self, items: dict[str, Tensor]) -> None:
        self.storage = {
            key: torch.zeros((self.capacity, *value.shape[1:]), dtype=value.dtype, device=self.device)
            for key, value in items.items()
        }

    def add(
        self, obs: Observation, actions: Tensor, rewards: Tensor, next_obs: Observation, terminated: Tensor
    ) -> None:
        """Add B transitions (every tensor has leading dimension B)."""
        items = {f"obs/{k}": v for k, v in obs.items()}
        items.update({f"next_obs/{k}": v for k, v in next_obs.items()})
        items.update({"actions": actions, "rewards": rewards, "terminated": terminated})
        if not self.storage:
            self._allocate(items)
        b = actions.shape[0]
        index = (self.position + torch.arange(b, device=self.device)) % self.capacity
        for key, value in items.items():
            self.storage[key][index] = value.to(self.device)
        self.position = (self.position + b) % self.capacity
        self.size = min(self.size + b, self.capacity)

    def sample(self, batch_size: int) -> TransitionBatch:
        index = torch.randint(0, self.size, (batch_size,), device=self.device)
        picked = {key: value[index] for key, value in self.storage.items()}
        return TransitionBatch(
            obs={k[4:]: v for k, v in picked.items() if k.startswith("obs/")},
            actions=picked["actions"],
            rewards=picked["rewards"],
            next_obs={k[9:]: v for k, v in picked.items() if k.startswith("next_obs/")},
            terminated=picked["terminated"],
        )

    def __len__(self) -> int:
        return self.size

    def state_dict(self) -> dict[str, object]:
        return {"storage": dict(self.storage), "position": self.position, "size": self.size}

    def load_state_dict(self, state: dict[str, object]) -> None:
        self.storage = {k: v.to(self.device) for k, v in state["storage"].items()}  # type: ignore[union-attr]
        self.position = int(state["position"])  # type: ignore[arg-type]
        self.size = int(state["size"])  # type: ignore[arg-type]
