"""Name -> entry registries; configs name tasks, models, backbones, learners and experts by these names.

Tasks, models, backbones and learners register their typed config class (`Registry.add`): the
class names its entry, describes it, carries its settings and knows what it builds. Experts
register a factory with a description (`Registry.register`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Generic, TypeVar

from swarmgnn.core.errors import ConfigError

T = TypeVar("T")


class Registry(Generic[T]):
    """A mapping from names to entries, with a one-line description for each.

    Args:
        kind: what is registered ("task", "model", ...), used in error messages.
    """

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, tuple[T, str]] = {}

    def register(self, name: str, description: str) -> Callable[[T], T]:
        """Decorator: register `entry` under `name`."""

        def add(entry: T) -> T:
            if name in self._entries:
                raise ValueError(f"{self.kind} {name!r} is registered twice")
            self._entries[name] = (entry, description)
            return entry

        return add

    def add(self, config_class: Any) -> Any:
        """Register a config class under its own `name` and `description` (usable as a decorator)."""
        return self.register(config_class.name, config_class.description)(config_class)

    def get(self, name: object, field: str | None = None) -> T:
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
