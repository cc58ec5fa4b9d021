"""``ompl-terrain compile``: every planning kernel into numba's cache, once per install."""

from __future__ import annotations

import argparse
import os
import time
from typing import TYPE_CHECKING

from ompl_terrain.cli.exit_codes import EXIT_OK
from ompl_terrain.errors import OmplTerrainError

if TYPE_CHECKING:
    from ompl_terrain.cli.console import Console


def add_parser(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    k = sub.add_parser("compile", parents=[common],
                       help="compile every planning kernel into numba's cache (the install "
                            "commands run it: the first plan then starts warm)")
    k.add_argument("--jobs", type=int, default=None,
                   help="worker processes compiling at once (default: one per core, at most "
                        "2; 1: all in this process)")
    k.set_defaults(func=run)


def run(args: argparse.Namespace, con: Console) -> int:
    from ompl_terrain.run.precompile import compile_all, default_jobs, step_count

    jobs = default_jobs() if args.jobs is None else args.jobs
    if jobs < 1:
        raise OmplTerrainError(f"--jobs must be >= 1, got {jobs}")
    t0, cpu0 = time.perf_counter(), os.times()
    con.note(f"compiling the kernels into numba's cache, {jobs} process"
             f"{'es' * (jobs != 1)} (once per install) ...")
    with con.live("compiling", step_count()) as update:
        finished = 0

        def report(name: str, cpu_s: float) -> None:
            nonlocal finished
            finished += 1
            update(completed=finished, description=f"compiled {name}")
            con.detail(f"compiled {name:40s} {cpu_s:6.1f} s CPU")

        steps = compile_all(report=report, jobs=jobs)
    cpu1 = os.times()
    cpu_s = sum(getattr(cpu1, f) - getattr(cpu0, f)
                for f in ("user", "system", "children_user", "children_system"))
    con.out(f"compiled the kernels of {len(steps)} steps in {time.perf_counter() - t0:.1f} s "
            f"({cpu_s:.1f} s CPU, {jobs} process{'es' * (jobs != 1)}); later runs load them "
            f"from the cache")
    return EXIT_OK
