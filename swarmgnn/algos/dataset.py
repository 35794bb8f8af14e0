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


class TeamSizeBuffers:
    """Labelled states of one or more team sizes: a `LabelBuffer` per team size N.

    Rows of different N cannot share a tensor (`[M, N, ...]`), so each size keeps its own ring and
    `sample` draws each minibatch from one size, picked with probability proportional to its rows:
    every gradient step sees graphs of equal N, and over many steps each row is equally likely.
    The team size of a row is its action's second axis (`[M, N]` or `[M, N, A]`).
    """

    def __init__(self, device: torch.device | str = "cpu") -> None:
        self.device = torch.device(device)
        self.rings: dict[int, LabelBuffer] = {}

    def fill(self, datasets: list[ExpertDataset]) -> None:
        """Hold exactly the rows of `datasets`, one ring per team size (datasets of one size joined)."""
        by_size: dict[int, list[ExpertDataset]] = {}
        for dataset in datasets:
            by_size.setdefault(int(dataset.actions.shape[1]), []).append(dataset)
        self.rings = {}
        for n, group in sorted(by_size.items()):
            ring = self.rings[n] = LabelBuffer(sum(len(d) for d in group), self.device)
            for dataset in group:
                ring.add_dataset(dataset)

    @property
    def team_sizes(self) -> list[int]:
        return sorted(self.rings)

    def __len__(self) -> int:
        return sum(len(ring) for ring in self.rings.values())

    def sample(self, batch_size: int, generator: torch.Generator | None = None) -> tuple[Observation, Tensor]:
        """`batch_size` rows of one team size, the size drawn in proportion to its rows, the rows
        uniformly with replacement: (`obs {key: [M, ...]}`, `actions [M, N, ...]`)."""
        sizes = self.team_sizes
        if not sizes:
            raise RuntimeError("sampling from an empty buffer")
        if len(sizes) == 1:  # no draw: one size samples exactly as a single `LabelBuffer`
            return self.rings[sizes[0]].sample(batch_size, generator)
        rows = torch.tensor([len(self.rings[n]) for n in sizes], dtype=torch.float)
        pick = int(torch.multinomial(rows, 1, generator=generator))
        return self.rings[sizes[pick]].sample(batch_size, generator)

    def state_dict(self) -> dict[str, object]:
        """`{"sizes": {N: ring state}}` (see `TensorRing.state_dict`)."""
        return {"sizes": {n: ring.state_dict() for n, ring in self.rings.items()}}

    def load_state_dict(self, state: dict[str, object]) -> None:
        """Restore from `state_dict`, or from a single `LabelBuffer`'s state (one team size)."""
        if "sizes" in state:
            rings: dict[int, dict[str, object]] = state["sizes"]  # type: ignore[assignment]
        else:
            actions: Tensor = state["storage"]["actions"]  # type: ignore[index]
            rings = {int(actions.shape[1]): state}
        self.rings = {}
        for n, ring_state in rings.items():
            ring = LabelBuffer(max(1, int(ring_state["size"])), self.device)  # type: ignore[arg-type]
            ring.load_state_dict(ring_state)
            self.rings[int(n)] = ring
