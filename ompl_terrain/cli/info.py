"""``ompl-terrain scenarios`` and ``ompl-terrain planners``: what is there to run."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from ompl_terrain.cli.exit_codes import EXIT_OK

if TYPE_CHECKING:
    from ompl_terrain.cli.console import Console


def add_parsers(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    s = sub.add_parser("scenarios", parents=[common], help="list the bundled scenarios")
    s.set_defaults(func=run_scenarios)
    pl = sub.add_parser("planners", parents=[common],
                        help="list registered planners (and unavailable ones, with why)")
    pl.set_defaults(func=run_planners)


def run_scenarios(args: argparse.Namespace, con: Console) -> int:
    from ompl_terrain.scenario.files import bundled_scenarios

    bundled, examples = bundled_scenarios(), bundled_scenarios("examples")
    width = max(map(len, [*bundled, *examples]), default=0)
    for name, desc in bundled.items():
        print(f"{name:{width}s}  {desc}")
    if examples:
        print("\nreal-data examples (they read $OMPL_TERRAIN_DATA):")
        for name, desc in examples.items():
            print(f"{name:{width}s}  {desc}")
    return EXIT_OK


def run_planners(args: argparse.Namespace, con: Console) -> int:
    from ompl_terrain.planners.registry import available_planners

    for info in available_planners(include_unavailable=True):
        print(str(info))
    return EXIT_OK
