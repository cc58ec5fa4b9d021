"""Braking ahead of a slower surface class (issue 37): the deceleration along reported paths.

A flat 80 m x 30 m field crossed by a 10 m band of ``low_vegetation`` (speed cap 2 m/s, or
``--cap``; ``tests/test_surface_braking.banded_field``), start west of it, goal east of it.
Each planner's re-simulated path (the rows of ``path.csv``: ``t, v``) is read back and its
largest deceleration recomputed from consecutive rows, ``-(v[k+1] - v[k]) / (t[k+1] -
t[k])``: the vehicle's deceleration, which ``braking_decel_m_s2`` bounds on this level
ground (brakes, rolling resistance and drag together: ``vehicle/brake_law.py``; its ratio to
what the vehicle may decelerate at there, ``tests/envelope_check.py``), and the brakes'
share of the tyre force against the grip. Also the Hybrid-A* travel time on
``road-or-mud``. Run:

    python tests/benchmarks/bench_surface_braking.py [--cap 2.0] [--seeds 1 2 3] [--limit 10]
"""

from __future__ import annotations

import argparse
import platform
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # tests/: envelope_check
from envelope_check import longitudinal_report  # noqa: E402
from test_surface_braking import banded_field  # noqa: E402

from ompl_terrain.ompl_glue.problem import TerrainProblem  # noqa: E402
from ompl_terrain.run.plan import plan  # noqa: E402
from ompl_terrain.scenario.files import load_scenario  # noqa: E402
from ompl_terrain.vehicle.params import VehicleParams  # noqa: E402


def max_decel_m_s2(t: np.ndarray, v: np.ndarray) -> float:
    """Largest deceleration between consecutive rows (m/s², along the motion)."""
    dt = np.diff(t)
    dv = np.diff(np.abs(v))
    keep = dt > 1e-9
    return float(np.max(-dv[keep] / dt[keep], initial=0.0))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cap", type=float, default=2.0)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--limit", type=float, default=10.0, help="time limit per run (s)")
    ap.add_argument("--planners", nargs="+", default=["hybrid_astar", "rrt", "kpiece", "est"])
    ap.add_argument("--no-road-or-mud", action="store_true")
    args = ap.parse_args()
    vehicle = VehicleParams()
    cpu = next((line.split(":", 1)[1].strip() for line in
                Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), platform.machine())
    print(f"CPU: {cpu}; braking limit "
          f"{vehicle.braking_decel_m_s2:g} m/s^2; band cap {args.cap:g} m/s")
    problem = TerrainProblem(banded_field(args.cap), vehicle, (10.0, 15.0, 0.0), (70.0, 15.0),
                             goal_tolerance_m=2.0)
    for name in args.planners:
        for seed in args.seeds if name != "hybrid_astar" else args.seeds[:1]:
            r = plan(problem, name, time_limit_s=args.limit, seed=seed, smooth=False)
            if r.t is None or not r.success:
                print(f"{name:13s} seed {seed}: {r.status} ({r.reason})")
                continue
            band = (r.x >= 35.0) & (r.x < 44.75)  # (the last substep out drives beyond)
            along = longitudinal_report(problem.terrain, vehicle, r)
            print(f"{name:13s} seed {seed}: travel {r.resim_travel_time_s:6.2f} s (planner "
                  f"{r.travel_time_s:6.2f}), max decel {max_decel_m_s2(r.t, r.v):6.2f} m/s^2 "
                  f"({along['max_decel_ratio']:.3f} of the vehicle's), brakes' share "
                  f"{along['max_brake_ratio']:.3f} of the grip, max speed in "
                  f"the band {np.max(np.abs(r.v[band]), initial=0.0):.3f} m/s")
    if not args.no_road_or_mud:
        r = load_scenario("road-or-mud").plan("hybrid_astar", smooth=False)
        print(f"road-or-mud hybrid_astar: {r.status}, travel {r.resim_travel_time_s:.2f} s, "
              f"length {r.path_length_2d_m:.1f} m, max decel {max_decel_m_s2(r.t, r.v):.2f} "
              f"m/s^2, classes {sorted(r.surfaces or {})}")


if __name__ == "__main__":
    main()
