"""OMPL's process-wide settings a run depends on: its console log level and its seed (the
bounds of a run's seed and time limit are :mod:`~ompl_terrain.ompl_glue.limits`)."""

from __future__ import annotations

import ompl.util as ou

from ompl_terrain.errors import ProblemError

_LOG_LEVELS = {
    "debug": ou.LOG_DEBUG,
    "info": ou.LOG_INFO,
    "warn": ou.LOG_WARN,
    "warning": ou.LOG_WARN,
    "error": ou.LOG_ERROR,
    "none": ou.LOG_NONE,
    "off": ou.LOG_NONE,
}


def set_ompl_log_level(level: str = "warn") -> None:
    """Set OMPL's console log level: "debug", "info", "warn" (default), "error" or "none"."""
    key = str(level).strip().lower()
    if key not in _LOG_LEVELS:
        raise ProblemError(f"unknown OMPL log level {level!r}; use one of "
                           f"{', '.join(sorted(set(_LOG_LEVELS)))}")
    ou.setLogLevel(_LOG_LEVELS[key])


def seed_ompl(seed: int) -> None:
    """Seed OMPL's global RNG seed generator (``ou.RNG.setSeed``), silently.

    Every OMPL RNG created afterwards (planner, samplers) draws its seed from it, so seeding
    right before allocating the planner makes a run reproducible. ``seed`` (any int in
    ``[0, 2**32 - 2]``) maps to OMPL seed ``seed + 1`` because OMPL rejects 0. The wheel logs
    an error when re-seeding after random numbers were drawn, although re-seeding works; that
    message is suppressed.
    """
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(int(seed) + 1)
    finally:
        ou.setLogLevel(level)
