"""Exploration schedules as functions of transitions collected (counted per environment)."""

from __future__ import annotations

from dataclasses import dataclass

from swarmgnn.core.errors import ConfigError

SCHEDULES = ("exponential", "linear")


@dataclass(frozen=True)
class EpsilonSchedule:
    """Epsilon after `t` single-environment transitions.

    `exponential` (the thesis): `start * decay ** (t / episode_length)`, i.e. x decay per
    episode; `linear`: from start to end over `duration` transitions. Both floor at `end`.
    """

    kind: str
    start: float
    end: float
    decay: float
    duration: int
    episode_length: int

    def __post_init__(self) -> None:
        if self.kind not in SCHEDULES:
            raise ConfigError("learner.eps_schedule", f"unknown {self.kind!r}; allowed: {', '.join(SCHEDULES)}")

    def __call__(self, t: int) -> float:
        if self.kind == "exponential":
            value = self.start * self.decay ** (t / self.episode_length)
        else:
            value = self.start + (self.end - self.start) * min(1.0, t / max(1, self.duration))
        return max(self.end, value)
