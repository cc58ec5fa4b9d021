"""The baselines' tracking rate (issue 37): of the paths RRT, KPIECE1 and EST find, how many
are drivable (their trajectory passes the closed-loop check), with the 95 % Wilson interval.

Smoke, the quarry and the hill at 65 and 143 N·m, seeds 1-4 (each scenario's seed + run, as
``compare`` numbers them), the planning margin off (the default). Each run ends at its first
exact solution (RRT, KPIECE1 and EST stop there) or after ``--budget`` propagator calls (the
state propagations OMPL asks for: a count, not a time, so every CPU gives the same runs);
``--time-cap`` (s) is a safety net only, reported when it ends a run. Run:

    python tests/benchmarks/bench_tracking_rate.py [--runs 4] [--planners rrt kpiece est]
        [--budget 20000000]
"""

from __future__ import annotations

import argparse
import os
import platform
from pathlib import Path

from ompl_terrain.run.drivable import drivable_of, rate_with_interval
from ompl_terrain.run.plan import plan
from ompl_terrain.scenario.files import load_scenario

CASES = (("smoke", None), ("quarry-floor-to-rim", None), ("hill-torque-sweep", "paper-torque"),
         ("hill-torque-sweep", "high-torque"))


def _cpu_s() -> float:
    """CPU seconds of this process and its children (a planner may run in a worker)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=4)
    ap.add_argument("--planners", nargs="+", default=["rrt", "kpiece", "est"])
    ap.add_argument("--budget", type=int, default=20_000_000,
                    help="propagator calls per run (the termination)")
    ap.add_argument("--time-cap", type=float, default=1800.0,
                    help="safety net per run (s), not the termination")
    ap.add_argument("--cases", nargs="+", default=None,
                    help="NAME or NAME/VARIANT of the cases to run (default: all four)")
    args = ap.parse_args()
    cpu = next((line.split(":", 1)[1].strip() for line in
                Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), platform.machine())
    print(f"CPU: {cpu}; budget {args.budget} propagator calls per run")
    found = drivable = 0
    for name, variant in CASES:
        label = name if variant is None else f"{name}/{variant}"
        if args.cases and label not in args.cases and name not in args.cases:
            continue
        scenario = load_scenario(name)
        case = scenario.case(variant, planners=args.planners)
        for spec in case.planners:
            problem = scenario.problem(case, planning_margin=spec.planning_margin)
            scenario.check_planner_params(case, problem)
            for k in range(args.runs):
                cpu0 = _cpu_s()
                result = plan(problem, spec.name, time_limit_s=args.time_cap,
                              seed=scenario.seed + k, planner_params=spec.params,
                              should_stop=lambda problem=problem:
                              problem.propagator.calls >= args.budget)
                verdict = drivable_of(result)
                found += verdict.found
                drivable += bool(verdict.drivable)
                calls = result.stats.get("propagator_calls", 0)
                ended = "time cap" if result.compute_time_s >= args.time_cap * 0.99 else \
                    "budget" if calls >= args.budget else "solution"
                print(f"{label} {spec.name} seed {result.seed}: found {verdict.found}, "
                      f"drivable {verdict.drivable}"
                      f"{'' if verdict.drivable or not verdict.found else ': ' + verdict.reason}"
                      f" ({calls} calls, ended by {ended}, "
                      f"{_cpu_s() - cpu0:.1f} s CPU)", flush=True)
    rate = rate_with_interval(drivable, found)
    print(f"drivable of the found paths: {rate.text()}")


if __name__ == "__main__":
    main()
