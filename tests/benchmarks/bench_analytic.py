#!/usr/bin/env python
"""The analytic (Reeds–Shepp) shot, on or off, on every bundled case (issue 19).

Run: ``python tests/benchmarks/bench_analytic.py [--every 0,5,20] [--weights 1,5]
[--repeats 3] [--old PATH]``. For each bundled case, shot interval (``analytic_every``) and
weight, Hybrid-A*'s first search alone (``anytime = false``, so the figure is one search,
not a time-limited series) is run in a fresh process: medians of ``solve``'s time
(``compute_time_s``) and expanded nodes, and the re-simulated travel time. ``--old``
runs the same table with ``PYTHONPATH=PATH`` (a worktree of an older commit) in a
subprocess, interleaved per case.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from bench_search_kernel import cpu_model  # noqa: E402

CASES = [("smoke", "default"), ("quarry-floor-to-rim", "default"),
         ("two-pits-passage", "default"), ("hill-torque-sweep", "paper-torque"),
         ("hill-torque-sweep", "high-torque")]


def run_case(name: str, variant: str, every: int, weight: float, repeats: int) -> dict:
    import ompl_terrain as ot

    scenario = ot.load_scenario(name)
    problem = scenario.problem(scenario.case(variant))
    params = {"analytic_every": every, "weight": weight, "anytime": False}
    cpu, expanded, travel, shots = [], [], [], []
    for _ in range(repeats):
        result = ot.plan(problem, "hybrid_astar", time_limit_s=120.0, seed=0,
                         planner_params=params, smooth=False)
        cpu.append(result.compute_time_s)  # solve alone (setup's warm-up excluded)
        expanded.append(result.stats.get("expanded_nodes") or 0)
        travel.append(result.resim_travel_time_s if result.success else float("nan"))
        shots.append(result.stats.get("analytic_hits", 0))
    return {"cpu_s": statistics.median(cpu), "expanded": statistics.median(expanded),
            "travel_s": statistics.median(travel), "hits": max(shots)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--every", default="0,5,20")
    parser.add_argument("--weights", default="1,5")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--old")
    parser.add_argument("--one", nargs=4, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        name, variant, every, weight = args.one
        print(json.dumps(run_case(name, variant, int(every), float(weight), args.repeats)))
        return
    import ompl_terrain as ot

    ot.load_scenario("smoke").plan("hybrid_astar", smooth=False,
                                   time_limit_s=30.0)  # warm numba's cache
    print(f"cpu: {cpu_model()}; solve s (medians of {args.repeats}), first search only")
    versions = ["new"] + (["old"] if args.old else [])
    print("| case | weight | analytic_every | " + " | ".join(
        f"{v} solve (s) | {v} expanded | {v} travel (s) | {v} shot hits" for v in versions)
        + " |")
    print("|---|---|---|" + "---|---|---|---|" * len(versions))
    for name, variant in CASES:
        for weight in (float(w) for w in args.weights.split(",")):
            for every in (int(e) for e in args.every.split(",")):
                cells = []
                for version in versions:
                    env = dict(os.environ)
                    if version == "old":
                        env["PYTHONPATH"] = args.old
                    run = subprocess.run([sys.executable, __file__, "--one", name, variant,
                                          str(every), str(weight), "--repeats",
                                          str(args.repeats)], capture_output=True, text=True,
                                         env=env)
                    if run.returncode != 0:
                        raise SystemExit(run.stderr[-2000:])
                    r = json.loads(run.stdout.strip().splitlines()[-1])
                    cells.append(f"{r['cpu_s']:.3f} | {r['expanded']:.0f} | "
                                 f"{r['travel_s']:.1f} | {r['hits']}")
                print(f"| {name}/{variant} | {weight:g} | {every} | " + " | ".join(cells)
                      + " |", flush=True)


if __name__ == "__main__":
    main()
