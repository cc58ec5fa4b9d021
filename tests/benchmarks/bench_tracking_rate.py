"""The baselines' tracking rate (issue 37): of the paths RRT, KPIECE1 and EST find, how many
are drivable (their trajectory passes the closed-loop check), with the 95 % Wilson interval.

Smoke, the quarry and the hill at 65 and 143 N·m, seeds 1-4 (each scenario's seed + run),
the planning margin off (the default), each scenario's own time limit. Run:

    python tests/benchmarks/bench_tracking_rate.py [--runs 4] [--planners rrt kpiece est]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ompl_terrain.run.drivable import drivable_of, rate_with_interval
from ompl_terrain.scenario.compare import compare
from ompl_terrain.scenario.files import load_scenario

CASES = (("smoke", None), ("quarry-floor-to-rim", None), ("hill-torque-sweep", "paper-torque"),
         ("hill-torque-sweep", "high-torque"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=4)
    ap.add_argument("--planners", nargs="+", default=["rrt", "kpiece", "est"])
    args = ap.parse_args()
    cpu = next((line.split(":", 1)[1].strip() for line in
                Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), "?")
    print(f"CPU: {cpu}")
    found = drivable = 0
    for name, variant in CASES:
        comparison = compare(load_scenario(name), planners=args.planners, runs=args.runs,
                             variants=None if variant is None else [variant])
        for run in comparison.runs:
            verdict = drivable_of(run.result)
            found += verdict.found
            drivable += bool(verdict.drivable)
            seed = run.result.seed
            print(f"{name}/{run.variant} {run.planner} seed {seed}: found {verdict.found}, "
                  f"drivable {verdict.drivable}{'' if verdict.drivable else ': ' + verdict.reason}")
    rate = rate_with_interval(drivable, found)
    print(f"drivable of the found paths: {rate.text()}")


if __name__ == "__main__":
    main()
