#!/usr/bin/env python
"""The CPU rate of the searches a default plan runs, not the eq. 16 bench's: plan a bundled
scenario once (``plan()``, its own planner parameters, no smoothing), record the arguments of
every Hybrid-A* search it built, then run the chosen one again on its own and print its
expanded nodes per CPU second and its cost (which code that changes speed only must keep).

Run: ``python tests/benchmarks/bench_plan_search.py [SCENARIO[/VARIANT]] [--weight 1]
[--repeats 5]``, or compare checkouts interleaved::

    for i in 1 2 3 4 5; do
      PYTHONPATH=/tmp/old python tests/benchmarks/bench_plan_search.py
      python tests/benchmarks/bench_plan_search.py
    done

(from an empty folder, so that ``PYTHONPATH`` decides which checkout runs). The default is
the bundled quarry's weight-1 momentum search: about 29 k expansions, where the default
vehicle's per-node cost is 3-4x that of the eq. 16 bench (``docs/benchmarks/kernel.md``).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_search_kernel import cpu_model  # noqa: E402

from ompl_terrain.planners import search as search_module  # noqa: E402
from ompl_terrain.run.plan import plan  # noqa: E402
from ompl_terrain.scenario.files import load_scenario  # noqa: E402


def captured_searches(name: str) -> list[tuple[tuple, dict]]:
    """Plan scenario ``name`` (``NAME`` or ``NAME/VARIANT``) and return the positional and
    keyword arguments of every ``HybridAStarSearch`` the plan built, in order."""
    path, _, variant = name.partition("/")
    scenario = load_scenario(path)
    spec = scenario.case(variant or None, planners=["hybrid_astar"])
    built: list[tuple[tuple, dict]] = []
    original = search_module.HybridAStarSearch.__init__

    def recording(self: search_module.HybridAStarSearch, *args: object, **kwargs: object
                  ) -> None:
        built.append((args, kwargs))
        original(self, *args, **kwargs)

    search_module.HybridAStarSearch.__init__ = recording
    try:
        plan(scenario.problem(spec), "hybrid_astar", time_limit_s=600.0, seed=1,
             planner_params=dict(spec.planners[0].params), smooth=False)
    finally:
        search_module.HybridAStarSearch.__init__ = original
    return built


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", nargs="?", default="quarry-floor-to-rim")
    parser.add_argument("--weight", type=float, default=1.0,
                        help="run the plan's last search of this heuristic weight")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    chosen = [c for c in captured_searches(args.scenario)
              if c[1]["config"].weight == args.weight]
    if not chosen:
        raise SystemExit(f"{args.scenario}: the plan ran no search of weight {args.weight}")
    call_args, call_kwargs = chosen[-1]
    cpu_s = []
    for _ in range(args.repeats):
        search = search_module.HybridAStarSearch(*call_args, **call_kwargs)
        c0 = time.process_time()
        outcome = search.run()
        cpu_s.append(time.process_time() - c0)
    expanded = search.statistics()["expanded_nodes"]
    median_s = statistics.median(cpu_s)
    config = call_kwargs["config"]
    print(f"cpu: {cpu_model()}; {args.scenario}, weight {config.weight:g}, heuristic "
          f"{config.heuristic}, dynamics {config.dynamics}")
    print(f"{outcome.status}, {expanded} expanded, cost {outcome.cost_s:.6f} s; median cpu "
          f"{median_s:.4f} s over {len(cpu_s)} runs, {expanded / median_s / 1e3:.1f} k "
          f"nodes/cpu-s")


if __name__ == "__main__":
    main()
