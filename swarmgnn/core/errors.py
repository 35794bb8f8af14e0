"""Errors that the CLI turns into one-line messages with exit code 2."""

from __future__ import annotations


class SwarmgnnError(Exception):
    """Base class for user-facing errors: bad input, missing runs, mismatched checkpoints."""


class ConfigError(SwarmgnnError):
    """A config field is unknown, has the wrong type, or an out-of-range value."""

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        super().__init__(f"{field}: {message}")


class RunError(SwarmgnnError):
    """A run folder or checkpoint is missing or does not fit what is asked of it."""
