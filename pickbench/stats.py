"""Small statistics for success rates."""
from __future__ import annotations

import math


def wilson(successes: int, trials: int, z: float = 1.959964) -> list[float]:
    """The Wilson score interval (95 % by default) of a binomial rate: [low, high]."""
    if trials == 0:
        return [0.0, 1.0]
    rate = successes / trials
    centre = (rate + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * math.sqrt(rate * (1 - rate) / trials + z * z / (4 * trials * trials)) / (1 + z * z / trials)
    return [max(0.0, centre - half), min(1.0, centre + half)]


def rate(successes: int, trials: int) -> dict:
    return {"success_rate": successes / trials if trials else 0.0, "trials": trials, "ci95": wilson(successes, trials)}
