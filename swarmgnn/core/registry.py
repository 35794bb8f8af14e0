"""Name -> factory registries; configs name tasks, models, learners and experts by these names."""

from __future__ import annotations

from collections.abc import Callable
from typing import Generic, TypeVar

from swarmgnn.core.errors import ConfigError

T = TypeVar("T")


class Registry(Generic[T]):
    """A mapping from names to factories, with a one-line description for each.

    Args:
        kind: what is registered ("task", "model", ...), used in error messages.
    """

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, tuple[T, str]] = {}

    def register(self, name: str, description: str) -> Callable[[T], T]:
        def add(factory: T) -> T:
            if name in self._entries:
                raise ValueError(f"{self.kind} {name!r} is registered twice")
            self._entries[name] = (factory, description)
            return factory

        return add

    def get(self, name: str, field: str | None = None) -> T:
        if not isinstance(name, str) or name not in self._entries:
            allowed = ", ".join(sorted(self._entries))
            raise ConfigError(field or self.kind, f"unknown {self.kind} {name!r}; allowed: {allowed}")
        return self._entries[name][0]

    def names(self) -> list[str]:
        return sorted(self._entries)

    def describe(self) -> list[tuple[str, str]]:
        return [(name, self._entries[name][1]) for name in self.names()]

    def __contains__(self, name: object) -> bool:
        return name in self._entries
