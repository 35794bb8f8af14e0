"""`TensorRing`: a FIFO ring of single-environment rows held as named tensors, the storage
that the replay buffer (DQN) and the label buffer (BC/DAgger) share."""

from __future__ import annotations

import torch
from torch import Tensor

from swarmgnn.core.errors import RunError


class TensorRing:
    """At most `capacity` rows; each row is one tensor slice per key (`{key: [capacity, ...]}`).

    `write` adds B rows at once, overwriting the oldest; the storage is allocated on the
    first write from the shapes and dtypes it is given.
    """

    def __init__(self, capacity: int, device: torch.device | str = "cpu") -> None:
        self.capacity = capacity
        self.device = torch.device(device)
        self.storage: dict[str, Tensor] = {}
        self.position = 0
        self.size = 0

    def write(self, items: dict[str, Tensor]) -> None:
        """Add B rows: every tensor of `items` has leading dimension B."""
        b = next(iter(items.values())).shape[0]
        if b > self.capacity:  # only the newest `capacity` rows would survive
            items = {k: v[b - self.capacity :] for k, v in items.items()}
            b = self.capacity
        if not self.storage:
            self.storage = {
                k: torch.zeros((self.capacity, *v.shape[1:]), dtype=v.dtype, device=self.device)
                for k, v in items.items()
            }
        elif set(items) != set(self.storage):
            # Only a buffer restored from a checkpoint of another version's task gets here.
            raise RunError(
                f"the checkpoint's buffer holds rows of {sorted(self.storage)}, the task now gives "
                f"{sorted(items)}: a run of another swarmgnn version; train it afresh (--force) or with that version"
            )
        index = (self.position + torch.arange(b, device=self.device)) % self.capacity
        for key, value in items.items():
            self.storage[key][index] = value.to(self.device)
        self.position = (self.position + b) % self.capacity
        self.size = min(self.size + b, self.capacity)

    def draw(self, batch_size: int, generator: torch.Generator | None = None) -> dict[str, Tensor]:
        """`batch_size` rows drawn uniformly with replacement: `{key: [M, ...]}`."""
        if self.size == 0:
            raise RuntimeError("sampling from an empty buffer")
        index = torch.randint(0, self.size, (batch_size,), generator=generator).to(self.device)
        return {key: value[index] for key, value in self.storage.items()}

    def __len__(self) -> int:
        return self.size

    def state_dict(self) -> dict[str, object]:
        """`storage {key: [R, ...]}`, `position`, `size`: the rows written so far (R = `size` until the
        ring is full, so a part-filled ring saves only its filled part; then R = `capacity`)."""
        if self.size < self.capacity:  # not yet wrapped: the rows are 0..size-1 (copies, so no more is saved)
            storage = {k: v[: self.size].clone() for k, v in self.storage.items()}
        else:
            storage = dict(self.storage)
        return {"storage": storage, "position": self.position, "size": self.size}

    def load_state_dict(self, state: dict[str, object]) -> None:
        storage: dict[str, Tensor] = state["storage"]  # type: ignore[assignment]
        self.storage = {}
        for key, value in storage.items():
            value = value.to(self.device)
            if value.shape[0] < self.capacity:  # a part-filled ring: the unwritten rows are zeros, as written
                full = torch.zeros((self.capacity, *value.shape[1:]), dtype=value.dtype, device=self.device)
                full[: value.shape[0]] = value
                value = full
            self.storage[key] = value
        self.position = int(state["position"])  # type: ignore[arg-type]
        self.size = int(state["size"])  # type: ignore[arg-type]


def split_prefix(rows: dict[str, Tensor], prefix: str) -> dict[str, Tensor]:
    """The entries of `rows` whose key starts with `prefix`, with the prefix removed."""
    return {k[len(prefix) :]: v for k, v in rows.items() if k.startswith(prefix)}
