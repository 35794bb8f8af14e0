"""Build config dataclasses from plain dicts (YAML), with one-line errors for bad keys and types."""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any, TypeVar

from swarmgnn.core.errors import ConfigError

T = TypeVar("T")


def _coerce(value: Any, hint: Any, field: str) -> Any:
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(value, arg, field)
            except ConfigError as err:
                errors.append(str(err))
        raise ConfigError(field, f"expected {_name(hint)}, got {value!r}")
    if origin is dict or hint is dict:
        if not isinstance(value, dict):
            raise ConfigError(field, f"expected a mapping, got {value!r}")
        return dict(value)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(field, f"expected a list of {_name(args[0])}, got {value!r}")
        return tuple(_coerce(v, args[0], field) for v in value)
    if hint is bool:
        if isinstance(value, bool):
            return value
        raise ConfigError(field, f"expected true or false, got {value!r}")
    if hint is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise ConfigError(field, f"expected an integer, got {value!r}")
    if hint is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        raise ConfigError(field, f"expected a number, got {value!r}")
    if hint is str:
        if isinstance(value, str):
            return value
        raise ConfigError(field, f"expected a string, got {value!r}")
    return value


def _name(hint: Any) -> str:
    if isinstance(hint, type):
        return {"int": "an integer", "float": "a number", "str": "a string", "bool": "true or false"}.get(
            hint.__name__, hint.__name__
        )
    return str(hint).replace("typing.", "")


def build_options(cls: type[T], options: dict[str, Any], prefix: str) -> T:
    """Instantiate dataclass `cls` from `options`, naming `prefix.key` in every error."""
    if not isinstance(options, dict):
        raise ConfigError(prefix, f"expected a mapping of options, got {options!r}")
    hints = typing.get_type_hints(cls)
    allowed = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
    values = {}
    for key, value in options.items():
        if key not in allowed:
            raise ConfigError(f"{prefix}.{key}", f"unknown key; allowed: {', '.join(sorted(allowed))}")
        values[key] = _coerce(value, hints[key], f"{prefix}.{key}")
    return cls(**values)


def options_dict(instance: Any) -> dict[str, Any]:
    """A dataclass as plain YAML/JSON-safe values (tuples become lists)."""
    out = {}
    for f in dataclasses.fields(instance):
        value = getattr(instance, f.name)
        out[f.name] = list(value) if isinstance(value, tuple) else value
    return out
