"""What the benchmark scripts share: a function timed call by call (no timed tests)."""

from __future__ import annotations

import time


def timed(seconds: dict, key, function):
    """``function`` wrapped so that each call adds its wall time (s) to ``seconds[key]``
    (a key missing from ``seconds`` starts at 0), also when it raises."""
    def wrapper(*args, **kwargs):
        start = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            seconds[key] = seconds.get(key, 0.0) + time.perf_counter() - start
    return wrapper
