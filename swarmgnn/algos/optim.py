"""The optimizers learners may name (`learner.options.optimizer`)."""

from __future__ import annotations

from collections.abc import Iterable

import torch

from swarmgnn.core.errors import ConfigError

OPTIMIZERS: dict[str, type[torch.optim.Optimizer]] = {
    "adam": torch.optim.Adam,
    "rmsprop": torch.optim.RMSprop,
    "sgd": torch.optim.SGD,
}
OPTIMIZER_NAMES = tuple(OPTIMIZERS)
# Upper bound of the learners' counts (buffer sizes, batch sizes): larger ones cannot be allocated.
MAX_COUNT = 100_000_000


def make_optimizer(name: str, parameters: Iterable[torch.nn.Parameter], lr: float) -> torch.optim.Optimizer:
    if name not in OPTIMIZERS:
        raise ConfigError("learner.options.optimizer", f"unknown {name!r}; allowed: {', '.join(OPTIMIZERS)}")
    return OPTIMIZERS[name](parameters, lr=lr)
