"""Parsing of command-line values into checked Python values."""

from __future__ import annotations

from swarmgnn.core.errors import ConfigError


def int_list(text: str, field: str, low: int = 1) -> list[int]:
    """Parse comma-separated integers such as ``"10,100,1000"``.

    Empty items are skipped (``"10,100,"`` is ``[10, 100]``). Raises `ConfigError` naming ``field``
    when an item is not an integer, when there is none, or when one is below ``low``.
    """
    try:
        values = [int(item) for item in text.split(",") if item.strip()]
    except ValueError:
        raise ConfigError(field, f"expected comma-separated integers >= {low}, got {text!r}") from None
    if not values:
        raise ConfigError(field, f"expected at least one integer >= {low}, got {text!r}")
    if min(values) < low:
        raise ConfigError(field, f"expected integers >= {low}, got {text!r}")
    return values
