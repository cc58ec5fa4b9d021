#!/usr/bin/env python
"""Time the compiled Hybrid-A* search alone (no OMPL, no re-simulation) on a bundled scenario.

Run: ``python tests/benchmarks/bench_search_kernel.py [scenario] [--repeats N]``. Prints, per
run, the wall time of the search, the time inside the compiled kernel, expanded nodes per
second of kernel time, and the path's cost (which must be identical across code versions
that claim to change speed only).

To compare two commits side by side, check each out in a worktree and alternate runs::

    git worktree add /tmp/old <commit>
    for i in 1 2 3; do
      PYTHONPATH=/tmp/old python tests/benchmarks/bench_search_kernel.py --repeats 1
      python tests/benchmarks/bench_search_kernel.py --repeats 1
    done

The host's speed drifts, so only runs interleaved like this compare
(``bench_side_by_side.py`` does it). On a shared host compare the CPU rate (``k nodes/cpu-s``,
the process's CPU time over the search), not the wall-clock one.
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import statistics
import time

from ompl_terrain import load_scenario  # the public name: old checkouts run this too
from ompl_terrain.planners.search import HybridAStarSearch, SearchConfig


def cpu_model() -> str:
    """The CPU's model name (Linux), else what the platform says."""
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", nargs="?", default="quarry-floor-to-rim")
    parser.add_argument("--heuristic", default="eq16")
    parser.add_argument("--dynamics", default="paper")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--profile", choices=("envelope", "paper"), default=None,
                        help="vehicle profile (code before the envelope has only the paper's)")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    terrain = scenario.terrain()
    case = scenario.case()
    if args.profile is not None and hasattr(type(case.vehicle), "paper"):
        case = dataclasses.replace(case, vehicle=case.vehicle.replace(profile=args.profile))
    print(f"cpu: {cpu_model()}; profile {args.profile or 'default'}", flush=True)
    config = SearchConfig(heuristic=args.heuristic, dynamics=args.dynamics,
                          fallback_integrated=False)
    grid = None
    if args.heuristic != "eq16":
        from ompl_terrain.planners.heuristics import build_heuristic_grid

        grid = build_heuristic_grid(args.heuristic, terrain, case.vehicle, case.goal[:2],
                                    case.goal_tolerance_m)
    # Warm the JIT up on a tiny query first.
    warm = HybridAStarSearch(terrain, case.vehicle, case.start, case.start[:2],
                             goal_tolerance_m=case.goal_tolerance_m, config=config,
                             heuristic_grid=grid)
    warm.run()
    rates = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        c0 = time.process_time()
        search = HybridAStarSearch(terrain, case.vehicle, case.start, case.goal[:2],
                                   goal_tolerance_m=case.goal_tolerance_m, config=config,
                                   heuristic_grid=grid)
        outcome = search.run()
        cpu_s = time.process_time() - c0
        wall = time.perf_counter() - t0
        expanded = search.statistics()["expanded_nodes"]
        rate = expanded / search.search_time_s
        rates.append(rate)
        # The process's CPU time over the whole run (setup and kernel): on a shared host the
        # kernel's wall time counts the other sessions' time slices too.
        print(f"{args.scenario} {args.heuristic} {args.dynamics}: {outcome.status}, "
              f"{expanded} expanded, wall {wall:.2f} s, kernel {search.search_time_s:.2f} s, "
              f"{rate / 1e3:.0f} k nodes/s, cost {outcome.cost_s:.6f} s; "
              f"cpu {cpu_s:.3f} s, {expanded / cpu_s / 1e3:.1f} k nodes/cpu-s", flush=True)
    print(f"median {statistics.median(rates) / 1e3:.0f} k nodes/s over {len(rates)} runs")


if __name__ == "__main__":
    main()
