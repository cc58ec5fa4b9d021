"""Options several commands share: ``KEY=VALUE`` overrides, the output folder, the bounds of
``--time-limit`` and ``--seed``, and the cold-cache notice."""

from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path
from typing import TYPE_CHECKING

from ompl_terrain.errors import OmplTerrainError

if TYPE_CHECKING:
    from ompl_terrain.cli.console import Console
    from ompl_terrain.scenario.files import Scenario

TomlValue = str | int | float | bool | list | dict
"""A value as TOML reads it (``0.4``, ``false``, ``"paper"``, ``[1, 2]``)."""


def key_values(items: list[str] | None, option: str = "--vehicle") -> dict[str, TomlValue]:
    """``KEY=VALUE`` pairs of ``--vehicle`` (or ``option``), each VALUE read as a TOML value
    (``0.4``, ``false``, ``"paper"``; a bare word is a string)."""
    out: dict[str, TomlValue] = {}
    for item in items or []:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise OmplTerrainError(f"{option} expects KEY=VALUE, got {item!r}")
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        out[key.strip()] = value
    return out


def apply_vehicle(scenario: Scenario, items: list[str] | None) -> None:
    """Merge ``--vehicle`` overrides into the scenario's ``[vehicle]`` table (checked when the
    cases are built: a bad key or value names itself)."""
    overrides = key_values(items)
    if overrides:
        scenario.raw["vehicle"] = {**scenario.raw.get("vehicle", {}), **overrides}
        scenario.cases()  # validate now, before any planning


def out_path(arg: str | None, scenario_name: str, command: str) -> Path:
    """The output folder: ``--out``, else ``out/SCENARIO-COMMAND``."""
    return Path(arg) if arg else Path("out") / f"{scenario_name}-{command}"


def minutes(seconds: float) -> str:
    """``95 s`` as ``1.6 min``; shorter spans in seconds."""
    return f"{seconds / 60.0:.1f} min" if seconds >= 90.0 else f"{seconds:.0f} s"


def option_bounds(args: argparse.Namespace) -> str | None:
    """What is wrong with ``--time-limit`` or ``--seed``, naming the option; None if fine."""
    from ompl_terrain.scenario.files import MAX_SEED, MAX_TIME_LIMIT_S

    limit = getattr(args, "time_limit", None)
    if limit is not None and not 0.0 < limit <= MAX_TIME_LIMIT_S:
        return f"--time-limit must be > 0 s and at most {MAX_TIME_LIMIT_S:g} s, got {limit:g}"
    seed = getattr(args, "seed", None)
    if seed is not None and not 0 <= seed <= MAX_SEED:
        return f"--seed must be an integer in [0, {MAX_SEED}], got {seed}"
    return None


def announce_cold_cache(con: Console) -> None:
    """Say once, on stderr, when this run starts by compiling the kernels."""
    from ompl_terrain.run.precompile import cold_cache_notice

    if not con.quiet and (notice := cold_cache_notice()) is not None:
        print(f"ompl-terrain: {notice}", file=sys.stderr)
