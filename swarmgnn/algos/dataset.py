"""Expert-labelled states as tensors: datasets of expert rollouts (saved to a file) and the
bounded FIFO buffer DAgger aggregates into.

Observations are stored as the env gives them (`{key: [M, ...]}`), with the expert's actions
`[M, N]` (discrete, edge choice) or `[M, N, A]` (continuous, multi-discrete); graphs are rebuilt
per minibatch with the env's graph builder. One row is the state of one environment at one step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import torch
from torch import Tensor

from swarmgnn.algos.ring import TensorRing, split_prefix
from swarmgnn.core.env import Expert, Observation, TeamEnv
from swarmgnn.core.errors import ConfigError

DATASET_FORMAT = "swarmgnn-expert-dataset/1"


@dataclass
class ExpertDataset:
    """M expert-labelled states.

    Attributes:
        obs: `{key: [M, ...]}` observations as the env gives them.
        actions: `[M, N]` or `[M, N, A]` the expert's actions in those states.
        episode: `[M]` int64 id of the episode each row comes from (ids are unique in a dataset).
        returns: `[K]` team returns of the K episodes that finished while recording.
    """

    obs: Observation
    actions: Tensor
    episode: Tensor
    returns: Tensor

    def __len__(self) -> int:
        return int(self.actions.shape[0])

    def to_dict(self) -> dict[str, object]:
        data: dict[str, object] = {f"obs/{k}": v.cpu() for k, v in self.obs.items()}
        data.update({"actions": self.actions.cpu(), "episode": self.episode.cpu(), "returns": self.returns.cpu()})
        data["format"] = DATASET_FORMAT
        return data

    @classmethod
    def from_dict(cls, data: dict[str, object], field: str = "dataset") -> ExpertDataset:
        if data.get("format") != DATASET_FORMAT:
            raise ConfigError(field, f"not a swarmgnn expert dataset (format {data.get('format')!r})")
        obs = {k[4:]: v for k, v in data.items() if k.startswith("obs/")}
        return cls(obs, data["actions"], data["episode"], data["returns"])  # type: ignore[arg-type]

    def save(self, path: str | Path) -> None:
        """Write the tensors with `torch.save` (atomically: a temporary file, then a rename)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        torch.save(self.to_dict(), tmp)
        tmp.replace(path)

    @classmethod
    def load(cls, path: str | Path, field: str = "dataset") -> ExpertDataset:
        """Read a file written by `save` (tensors only: `torch.load(weights_only=True)`)."""
        path = Path(path)
        if not path.is_file():
            raise ConfigError(field, f"no such dataset file {str(path)!r} (write one with `swarmgnn record-expert`)")
        try:
            data = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as err:  # a torch/pickle error on a file that is not ours
            raise ConfigError(field, f"{str(path)!r} is not a readable dataset ({type(err).__name__})") from None
        if not isinstance(data, dict):
            raise ConfigError(field, f"{str(path)!r} is not a swarmgnn expert dataset")
        return cls.from_dict(data, field)

    def select(self, rows: Tensor) -> ExpertDataset:
        """The rows `rows` (bool mask or indices `[M']`); `returns` is kept."""
        return ExpertDataset(
            {k: v[rows] for k, v in self.obs.items()}, self.actions[rows], self.episode[rows], self.returns
        )

    def split_episodes(self, held_out: float, seed: int = 0) -> tuple[ExpertDataset, ExpertDataset]:
        """(train, held-out) with whole episodes on one side: a `held_out` fraction of the episode ids."""
        ids = torch.unique(self.episode)
        order = ids[torch.randperm(ids.numel(), generator=torch.Generator().manual_seed(seed))]
        held = order[: max(1, round(held_out * ids.numel()))]
        mask = torch.isin(self.episode, held)
        return self.select(~mask), self.select(mask)


@torch.no_grad()
def record_expert(env: TeamEnv, expert: Expert, transitions: int, seed: int) -> ExpertDataset:
    """Roll out `expert` in all B environments for `ceil(transitions / B)` steps; keep `transitions` rows.

    Rows are in step-major order (step t of env b is row `t * B + b`); each episode of each
    environment gets its own id.
    """
    if transitions < 1:
        raise ConfigError("transitions", f"must be >= 1, got {transitions}")
    b = env.num_envs
    obs = env.reset(seed=seed)
    episode = torch.arange(b, device=env.device)
    next_id = b
    chunks: list[Observation] = []
    actions: list[Tensor] = []
    episodes: list[Tensor] = []
    returns: list[Tensor] = []
    for _ in range(math.ceil(transitions / b)):
        action = expert.act(env.state())
        chunks.append(obs)
        actions.append(action)
        episodes.append(episode.clone())
        result = env.step(action)
        done = result.done
        if bool(done.any()):
            returns.append(result.info["episode_return"][done])
            k = int(done.sum())
            episode[done] = torch.arange(next_id, next_id + k, device=env.device)
            next_id += k
        obs = result.obs
    stacked = {key: torch.cat([c[key] for c in chunks])[:transitions] for key in chunks[0]}
    return ExpertDataset(
        stacked,
        torch.cat(actions)[:transitions],
        torch.cat(episodes)[:transitions],
        torch.cat(returns) if returns else torch.zeros(0, device=env.device),
    )


class LabelBuffer(TensorRing):
    """A FIFO ring of at most `capacity` labelled states (single-environment rows).

    `add` writes B rows at once, overwriting the oldest; it never holds more than `capacity`.
    """

    def __init__(self, capacity: int, device: torch.device | str = "cpu") -> None:
        if capacity < 1:
            raise ConfigError("buffer_size", f"must be >= 1, got {capacity}")
        super().__init__(capacity, device)

    def add(self, obs: Observation, actions: Tensor) -> None:
        """Add B rows: `obs {key: [B, ...]}`, `actions [B, ...]`."""
        self.write({**{f"obs/{k}": v for k, v in obs.items()}, "actions": actions})

    def add_dataset(self, dataset: ExpertDataset) -> None:
        self.add(dataset.obs, dataset.actions)

    def sample(self, batch_size: int, generator: torch.Generator | None = None) -> tuple[Observation, Tensor]:
        """`batch_size` rows drawn uniformly with replacement: (`obs {key: [M, ...]}`, `actions [M, ...]`)."""
        picked = self.draw(batch_size, generator)
        return split_prefix(picked, "obs/"), picked["actions"]
