"""Seeding and RNG state capture, so a run can be repeated and resumed.

Every state is captured as tensors (and plain ints), so a checkpoint holding it loads with
`torch.load(weights_only=True)`: python `random`'s and numpy's states are converted to and from
int64 / float64 tensors.
"""

from __future__ import annotations

import random
from typing import Any

import numpy as np
import torch
from torch import Tensor


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % (2**32))
    torch.manual_seed(seed)


def rng_state() -> dict[str, Any]:
    """The global random streams: torch's CPU generator (`torch [S] uint8`), every CUDA device's
    when CUDA has been initialized (`cuda`: a list of `[S] uint8`), python `random` and numpy's
    global generator (each `{...: Tensor}`, see `python_random_state` / `numpy_random_state`).

    Environments keep their own streams (a `TeamEnv`'s `get_state`) and learners their own
    `torch.Generator`s (their `state_dict`)."""
    state: dict[str, Any] = {
        "torch": torch.get_rng_state(),
        "python": python_random_state(random.getstate()),
        "numpy": numpy_random_state(np.random.get_state()),
    }
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: dict[str, Any]) -> None:
    """Restore what `rng_state` captured; a stream the state lacks (a checkpoint from a version that
    saved torch's only) is left as it is."""
    torch.set_rng_state(state["torch"])
    if "python" in state:
        random.setstate(python_random_from(state["python"]))
    if "numpy" in state:
        np.random.set_state(numpy_random_from(state["numpy"]))
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def python_random_state(state: tuple[Any, ...]) -> dict[str, Tensor]:
    """`random.getstate()` as tensors: `version [] int64`, `internal [625] int64` (the Mersenne
    Twister words and position), `gauss [2] float64` (has a cached gaussian, its value)."""
    version, internal, gauss_next = state
    cached = [0.0, 0.0] if gauss_next is None else [1.0, float(gauss_next)]
    return {
        "version": torch.tensor(version, dtype=torch.int64),
        "internal": torch.tensor(internal, dtype=torch.int64),
        "gauss": torch.tensor(cached, dtype=torch.float64),
    }


def python_random_from(state: dict[str, Tensor]) -> tuple[Any, ...]:
    """The `random.setstate` argument of `python_random_state`'s tensors."""
    has_gauss, value = state["gauss"].tolist()
    return int(state["version"]), tuple(state["internal"].tolist()), value if has_gauss else None


def numpy_random_state(state: Any) -> dict[str, Tensor]:
    """`np.random.get_state()` (MT19937) as tensors: `keys [624] int64`, `pos`, `has_gauss` `[]`
    int64 and `cached_gaussian [] float64`."""
    name, keys, pos, has_gauss, cached = state
    if name != "MT19937":
        raise ValueError(f"numpy random state of {name!r}; expected MT19937")
    return {
        "keys": torch.from_numpy(np.asarray(keys, dtype=np.int64).copy()),
        "pos": torch.tensor(int(pos), dtype=torch.int64),
        "has_gauss": torch.tensor(int(has_gauss), dtype=torch.int64),
        "cached_gaussian": torch.tensor(float(cached), dtype=torch.float64),
    }


def numpy_random_from(state: dict[str, Tensor]) -> tuple[Any, ...]:
    """The `np.random.set_state` argument of `numpy_random_state`'s tensors."""
    keys = state["keys"].numpy().astype(np.uint32)
    return "MT19937", keys, int(state["pos"]), int(state["has_gauss"]), float(state["cached_gaussian"])


def generator_state_of(obj: object) -> Tensor | None:
    """The state of `obj.generator` when `obj` keeps a `torch.Generator` there (e.g. the random
    expert), else None."""
    generator = getattr(obj, "generator", None)
    return generator.get_state() if isinstance(generator, torch.Generator) else None


def set_generator_state_of(obj: object, state: Tensor | None) -> None:
    """Restore `generator_state_of(obj)`; nothing to do for None or an object without a generator."""
    generator = getattr(obj, "generator", None)
    if state is not None and isinstance(generator, torch.Generator):
        generator.set_state(state)
