"""Confidence intervals of the success rates of a campaign (Wilson score interval)."""

from __future__ import annotations

import math
from numbers import Integral

#: The standard normal quantile of a two-sided 95 % interval, Phi^-1(0.975).
Z_95 = 1.959963984540054


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval (lo, hi) of a binomial proportion, in [0, 1].

    With n = trials, p = successes / n:

        centre = (p + z^2 / (2 n)) / (1 + z^2 / n)
        half   = z / (1 + z^2 / n) * sqrt(p (1 - p) / n + z^2 / (4 n^2))
        (lo, hi) = (centre - half, centre + half)

    (E. B. Wilson, 1927): the set of proportions the score test at level 1 - alpha does
    not reject; unlike p +- z sqrt(p (1 - p) / n), it is not empty at 0/n or n/n (0/10:
    (0, 0.278)) and never leaves [0, 1]. z = 1.96 gives the 95 % interval.

    ValueError unless 0 <= successes <= trials, trials >= 1 (ints) and z > 0.
    """
    if any(isinstance(v, bool) or not isinstance(v, Integral) for v in (successes, trials)) \
            or not 0 <= successes <= trials or trials < 1:
        raise ValueError(f"need ints 0 <= successes <= trials and trials >= 1, got "
                         f"{successes!r}/{trials!r}")
    if not (math.isfinite(z) and z > 0):
        raise ValueError(f"z must be finite and > 0, got {z!r}")
    n, p = trials, successes / trials
    scale = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / scale
    half = z / scale * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n))
    lo, hi = centre - half, centre + half
    return (0.0 if successes == 0 else max(0.0, lo), 1.0 if successes == trials else min(1.0, hi))


def interval_text(successes: int, trials: int) -> str:
    """The 95 % Wilson interval in percent, e.g. "44-90 %" ("-" without trials)."""
    if trials == 0:
        return "-"
    lo, hi = wilson_interval(successes, trials)
    return f"{100 * lo:.0f}-{100 * hi:.0f} %"


def rate_text(successes: int, trials: int) -> str:
    """"k/n (rate %, 95 % interval)", e.g. "7/10 (70 %, 40-89 %)"; "0/0" without trials."""
    if trials == 0:
        return "0/0"
    return (f"{successes}/{trials} ({100 * successes / trials:.0f} %, "
            f"{interval_text(successes, trials)})")
