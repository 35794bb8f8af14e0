"""Typed configs: dataclasses whose fields carry a help line and bounds, parsed once from YAML values.

Every task, model, backbone and learner has one config class (a dataclass deriving from
`Config`). `parse_config(cls, raw, path)` turns a plain mapping (a YAML section) into an
instance or raises one `ConfigError` naming the key path as the user wrote it
(`learner.options.lr`) and what is allowed. Nothing downstream parses a dict again: builders
take the instances.

Fields are declared with `setting(default, "help", ge=..., choices=...)`. What a field's type
allows, `parse_config` enforces: `int` (no bools), `float` (ints accepted; NaN and infinities
refused), `str`, `bool`, `tuple[T, ...]` (from YAML lists), `X | None`, nested `Config` classes
and `dict` (free-form). Bounds: `ge`/`gt`/`le`/`lt` on numbers (and on the items of a tuple),
`choices` on strings, `min_len` on tuples. Cross-field rules go in the class's `check(path)`.

A registered config class names its entry (`name`, `description` class variables) and knows
what it builds; the registries hold the classes themselves.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Callable, Mapping
from typing import Any, ClassVar, TypeVar

from swarmgnn.core.errors import ConfigError

C = TypeVar("C", bound="Config")

_META = "swarmgnn"  # key of a field's `Setting` in `dataclasses.field(metadata=...)`


@dataclasses.dataclass(frozen=True)
class Setting:
    """What one config field allows, and its help line."""

    help: str
    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None
    choices: tuple[str, ...] | None = None
    min_len: int = 0
    # Custom conversion of the raw value (a tagged spec such as a backbone), and back to plain values.
    parse: Callable[[Any, str], Any] | None = None
    dump: Callable[[Any], Any] | None = None

    def bounds_text(self) -> str:
        """What the bounds allow, e.g. `in [0, 1]`, `> 0`, `one of adam, sgd`."""
        parts = []
        low = ("[", self.ge) if self.ge is not None else ("(", self.gt) if self.gt is not None else None
        high = ("]", self.le) if self.le is not None else (")", self.lt) if self.lt is not None else None
        if low and high:
            parts.append(f"in {low[0]}{_number(low[1])}, {_number(high[1])}{high[0]}")
        elif low:
            parts.append(f"{'>=' if low[0] == '[' else '>'} {_number(low[1])}")
        elif high:
            parts.append(f"{'<=' if high[0] == ']' else '<'} {_number(high[1])}")
        if self.choices:
            parts.append("one of " + ", ".join(self.choices))
        if self.min_len:
            parts.append(f"at least {self.min_len} item{'s' if self.min_len > 1 else ''}")
        return ", ".join(parts)


def setting(
    default: Any = dataclasses.MISSING,
    help: str = "",
    *,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    choices: tuple[str, ...] | None = None,
    min_len: int = 0,
    parse: Callable[[Any, str], Any] | None = None,
    dump: Callable[[Any], Any] | None = None,
) -> Any:
    """A dataclass field with a help line and bounds. Mutable defaults (dicts, configs) are copied per instance."""
    meta = {_META: Setting(help, ge, gt, le, lt, choices, min_len, parse, dump)}
    if isinstance(default, (dict, list, Config)):
        value = default
        return dataclasses.field(default_factory=lambda: _copy(value), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _copy(value: Any) -> Any:
    if isinstance(value, Config):
        return dataclasses.replace(value)
    return type(value)(value)


@dataclasses.dataclass
class Config:
    """Base of every typed config.

    Class variables a registered config sets: `name` (its registry name), `description` (one
    line for `swarmgnn list`), and optionally `presets` (name -> field values; the key `preset`
    of a raw mapping picks one, explicit keys override it).
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    presets: ClassVar[dict[str, dict[str, Any]]] = {}

    def check(self, path: str) -> None:
        """Rules across fields; raise `ConfigError` naming `path.FIELD`. Fields' own bounds are checked already."""

    def to_dict(self) -> dict[str, Any]:
        """Plain YAML/JSON values (tuples as lists, nested configs as mappings); `parse_config` reads them back."""
        return {f.name: _dump(getattr(self, f.name), f) for f in dataclasses.fields(self)}


def settings_of(cls: type[Config]) -> list[tuple[dataclasses.Field, Setting, Any]]:
    """`(field, setting, type hint)` of each field of `cls`, in declaration order."""
    hints = typing.get_type_hints(cls)
    return [(f, f.metadata.get(_META) or Setting(""), hints[f.name]) for f in dataclasses.fields(cls)]


def parse_config(cls: type[C], raw: Any, path: str) -> C:
    """An instance of `cls` from a mapping; unknown keys, wrong types and out-of-range values raise
    a `ConfigError` naming `path.KEY`. `None` means all defaults; an instance of `cls` is checked and returned."""
    if isinstance(raw, cls):
        _check_instance(raw, path)
        return raw
    custom = getattr(cls, "parse_mapping", None)
    if custom is not None:  # a config whose mapping is laid out otherwise (e.g. tagged by a backbone name)
        return custom(raw, path)
    if raw is None:
        raw = {}
    if not isinstance(raw, Mapping):
        raise ConfigError(path, f"expected a mapping of {cls.__name__} settings, got {_show(raw)}")
    raw = dict(raw)
    if cls.presets or "preset" in raw:
        raw = _apply_preset(cls, raw, path)
    fields = {f.name: (f, s, hint) for f, s, hint in settings_of(cls)}
    values = {}
    for key, value in raw.items():
        if key not in fields:
            allowed = ", ".join(sorted(fields)) or "(none)"
            raise ConfigError(join(path, key), f"unknown key for {_what(cls)}; allowed: {allowed}")
        f, s, hint = fields[key]
        values[key] = _convert(value, hint, s, join(path, key))
    instance = cls(**values)
    instance.check(path)
    return instance


def _check_instance(instance: Config, path: str) -> None:
    """Bounds of an instance built in Python (e.g. `DQNConfig(lr=...)`), as parsing would check them."""
    for f, s, hint in settings_of(type(instance)):
        value = getattr(instance, f.name)
        if s.parse is None and not isinstance(value, Config):
            _convert(list(value) if isinstance(value, tuple) else value, hint, s, join(path, f.name))
        elif isinstance(value, Config):
            _check_instance(value, join(path, f.name))
    instance.check(path)


def join(path: str, key: str) -> str:
    """The key path of `key` under `path` (`""` is the top of a config)."""
    return f"{path}.{key}" if path else key


def _apply_preset(cls: type[Config], raw: dict[str, Any], path: str) -> dict[str, Any]:
    preset = raw.pop("preset", "default")
    presets = {"default": {}, **cls.presets}
    if preset not in presets:
        raise ConfigError(
            join(path, "preset"), f"unknown preset {_show(preset)}; allowed: {', '.join(sorted(presets))}"
        )
    return {**presets[preset], **raw}


def _convert(value: Any, hint: Any, s: Setting, path: str) -> Any:
    if s.parse is not None:
        return s.parse(value, path)
    out = _coerce(value, hint, path)
    _check_bounds(out, s, path)
    return out


def _coerce(value: Any, hint: Any, path: str) -> Any:
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        arms = [a for a in args if a is not type(None)]
        for arm in arms:  # a mapping for a nested config: its own error names the key inside it
            if isinstance(value, Mapping) and isinstance(arm, type) and issubclass(arm, Config):
                return parse_config(arm, value, path)
        for arm in arms:
            try:
                return _coerce(value, arm, path)
            except ConfigError:
                continue
        raise ConfigError(path, f"expected {_type_text(hint)}, got {_show(value)}")
    if isinstance(hint, type) and issubclass(hint, Config):
        return parse_config(hint, value, path)
    if origin is dict or hint is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(path, f"expected a mapping, got {_show(value)}")
        return dict(value)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(path, f"expected {_type_text(hint)}, got {_show(value)}")
        return tuple(_coerce(v, args[0], path) for v in value)
    if hint is bool:
        if isinstance(value, bool):
            return value
        raise ConfigError(path, f"expected true or false, got {_show(value)}")
    if hint is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        if isinstance(value, float) and value.is_integer():  # `1e6` transitions: a whole number
            return int(value)
        raise ConfigError(path, f"expected an integer, got {_show(value)}")
    if hint is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            number = float(value) if not isinstance(value, int) or abs(value) < 2**1023 else math.inf
            if not math.isfinite(number):
                raise ConfigError(path, f"expected a finite number, got {_show(value)}")
            return number
        raise ConfigError(path, f"expected a number, got {_show(value)}")
    if hint is str:
        if isinstance(value, str):
            return value
        raise ConfigError(path, f"expected a string, got {_show(value)}")
    return value


def _check_bounds(value: Any, s: Setting, path: str) -> None:
    if value is None:
        return
    if isinstance(value, tuple):
        if len(value) < s.min_len:
            raise ConfigError(path, f"needs {s.bounds_text()}; got {list(value)}")
        for item in value:
            _check_bounds(item, dataclasses.replace(s, min_len=0), path)
        return
    if s.choices is not None and isinstance(value, str) and value not in s.choices:
        raise ConfigError(path, f"unknown {value!r}; allowed: {', '.join(s.choices)}")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        bad = (
            (s.ge is not None and not value >= s.ge)
            or (s.gt is not None and not value > s.gt)
            or (s.le is not None and not value <= s.le)
            or (s.lt is not None and not value < s.lt)
        )
        if bad:
            raise ConfigError(path, f"must be {s.bounds_text()}, got {_show(value)}")


def _dump(value: Any, f: dataclasses.Field) -> Any:
    s = f.metadata.get(_META)
    if s is not None and s.dump is not None:
        return s.dump(value)
    return plain(value)


def plain(value: Any) -> Any:
    """Plain YAML/JSON values of a config value (tuples as lists, configs as mappings)."""
    if isinstance(value, Config):
        return value.to_dict()
    if isinstance(value, tuple):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    return value


def describe_fields(cls: type[Config]) -> list[tuple[str, str, str, str]]:
    """`(name, type, default, help with bounds)` of each field of `cls`, for `swarmgnn list NAME`."""
    rows = []
    for f, s, hint in settings_of(cls):
        if f.default is not dataclasses.MISSING:
            default = plain(f.default)
        elif f.default_factory is not dataclasses.MISSING:
            default = plain(f.default_factory())
        else:
            default = "(required)"
        bounds = s.bounds_text()
        text = s.help + (f" ({bounds})" if bounds else "")
        rows.append((f.name, _type_text(hint, short=True), repr(default) if default is None else str(default), text))
    return rows


def _type_text(hint: Any, short: bool = False) -> str:
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        arms = [_type_text(a, short) for a in args if a is not type(None)]
        text = " or ".join(arms)
        return text + (" or null" if type(None) in args else "")
    if origin is tuple:
        plural = {int: "integers", float: "numbers", str: "strings", bool: "booleans"}.get(args[0], "values")
        return f"list of {plural}" if short else f"a list of {plural}"
    if isinstance(hint, type) and issubclass(hint, Config):
        return "mapping" if short else f"a mapping of {hint.__name__} settings"
    names = {int: "integer", float: "number", str: "string", bool: "true/false", dict: "mapping"}
    if short:
        return names.get(hint, getattr(hint, "__name__", str(hint)))
    return {int: "an integer", float: "a number", str: "a string", bool: "true or false", dict: "a mapping"}.get(
        hint, str(hint)
    )


def _what(cls: type[Config]) -> str:
    return cls.name or cls.__name__


def _number(value: float) -> str:
    if float(value).is_integer() and abs(value) < 1e15:
        return f"{int(value):,}" if abs(value) >= 10_000 else str(int(value))
    return f"{value:g}"


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
