"""Summary statistics: mean with a 95% Student-t confidence interval."""

from __future__ import annotations

import math

from scipy import stats


def mean_ci(values: list[float], level: float = 0.95) -> dict[str, float]:
    """`{"mean", "ci95", "std", "n"}`; `ci95` is the half-width of the t interval (0 for n = 1)."""
    n = len(values)
    if n == 0:
        return {"mean": float("nan"), "ci95": float("nan"), "std": float("nan"), "n": 0}
    mean = sum(values) / n
    if n == 1:
        return {"mean": mean, "ci95": 0.0, "std": 0.0, "n": 1}
    std = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
    half = float(stats.t.ppf(0.5 + level / 2, n - 1)) * std / math.sqrt(n)
    return {"mean": mean, "ci95": half, "std": std, "n": n}


def normalized(value: float, zero: float, one: float) -> float:
    """Map `zero` (idle) to 0 and `one` (goal-seeking) to 1."""
    return (value - zero) / (one - zero) if one != zero else float("nan")
