"""The bounds of a run's seed and time limit, as OMPL takes them (pure numbers: the scenario
files check them without importing OMPL)."""

from __future__ import annotations

import math

import numpy as np

from ompl_terrain.errors import ProblemError

MAX_SEED = 2**32 - 2
"""Largest seed of a run: OMPL seeds from 1 to 2**32 - 1, and a run's seed is OMPL's - 1."""


def check_seed(seed: object) -> int | None:
    """``seed`` as an int in ``[0, MAX_SEED]`` (None stays None); anything else raises."""
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or \
            not 0 <= seed <= MAX_SEED:
        raise ProblemError(f"seed must be None or an integer in [0, {MAX_SEED}], got {seed!r}")
    return int(seed)


MAX_TIME_LIMIT_S = 1.0e8
"""Longest time limit (s, about three years): OMPL's timed termination condition keeps the
deadline in nanoseconds, and from about 9e9 s on it overflows into one already past."""


def check_time_limit(time_limit_s: object) -> float:
    """``time_limit_s`` as a float in ``(0, MAX_TIME_LIMIT_S]`` s; anything else raises."""
    if isinstance(time_limit_s, bool) or not isinstance(time_limit_s, (int, float, np.number)):
        raise ProblemError(f"time_limit_s must be a number of seconds, got {time_limit_s!r}")
    t = float(time_limit_s)
    if not math.isfinite(t) or not 0.0 < t <= MAX_TIME_LIMIT_S:
        raise ProblemError(f"time_limit_s must be in (0, {MAX_TIME_LIMIT_S:g}] s, "
                           f"got {time_limit_s!r}")
    return t
