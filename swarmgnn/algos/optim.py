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


def check_optimizer(name: str) -> None:
    if name not in OPTIMIZERS:
        raise ConfigError("learner.optimizer", f"unknown {name!r}; allowed: {', '.join(OPTIMIZERS)}")


def make_optimizer(name: str, parameters: Iterable[torch.nn.Parameter], lr: float) -> torch.optim.Optimizer:
    check_optimizer(name)
    return OPTIMIZERS[name](parameters, lr=lr)
