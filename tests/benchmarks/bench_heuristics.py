"""Heuristics of the Hybrid-A*: expansions, planning time and travel time per scenario.

Run: ``python tests/benchmarks/bench_heuristics.py [--limit S] [--real]``. For every bundled
scenario (and, with ``--real`` and ``OMPL_TERRAIN_DATA`` set, the ISPRS samp53 quarry from
the pit floor to the east rim) it plans with each heuristic after a warm-up, and prints one
Markdown row per (scenario, heuristic): expanded nodes, compute time, heuristic time,
re-simulated travel time and its loss against the plain eq. 16 search.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

from bench_hybrid_astar import cpu_model  # this folder is on sys.path when run as a script

from ompl_terrain.planning import plan
from ompl_terrain.problem import TerrainProblem
from ompl_terrain.scenario import load_scenario

HEURISTICS = ("eq16", "obstacle", "admissible", "terrain", "momentum")
SCENARIOS = ("smoke", "quarry-floor-to-rim", "two-pits-passage", "hill-torque-sweep")


def cases(real: bool):
    for name in SCENARIOS:
        scenario = load_scenario(name)
        for case in scenario.cases():
            yield f"{name} [{case.variant}]", scenario.problem(case)
    data = os.environ.get("OMPL_TERRAIN_DATA")
    if real and data:
        from ompl_terrain.terrain.raster import load_geotiff

        d = Path(data) / "isprs"
        terrain = load_geotiff(d / "isprs_samp53_dtm_1m.tif", d / "isprs_samp53_dsm_1m.tif")
        yield "ISPRS samp53 floor to east rim", TerrainProblem(terrain, None, (90.0, 260.0, 0.0),
                                                              (405.0, 290.0))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--limit", type=float, default=300.0, help="time limit per run (s)")
    parser.add_argument("--real", action="store_true", help="include the ISPRS quarry")
    parser.add_argument("--heuristics", default=",".join(HEURISTICS))
    args = parser.parse_args()
    print(f"# machine: {platform.platform()}, {cpu_model()}, {os.cpu_count()} cores; "
          f"{time.strftime('%Y-%m-%d')}")
    print("| case | heuristic | status | expanded | compute s | heuristic s | travel s | "
          "vs eq16 |")
    print("|---|---|---|---|---|---|---|---|")
    warm = load_scenario("smoke")
    plan(warm.problem(), "hybrid_astar", time_limit_s=5, seed=1)
    for label, problem in cases(args.real):
        base = None
        for heuristic in args.heuristics.split(","):
            r = plan(problem, "hybrid_astar", time_limit_s=args.limit, seed=1,
                     planner_params={"heuristic": heuristic})
            t = r.resim_travel_time_s if r.success else None
            if heuristic == "eq16":
                base = t
            loss = f"{(t / base - 1) * 100:+.1f} %" if (t and base) else "-"
            print(f"| {label} | {heuristic} | {r.status} | {r.expanded_nodes} | "
                  f"{r.compute_time_s:.2f} | {r.stats.get('heuristic_time_s', 0):.2f} | "
                  f"{'-' if t is None else f'{t:.1f}'} | {loss} |", flush=True)


if __name__ == "__main__":
    main()
