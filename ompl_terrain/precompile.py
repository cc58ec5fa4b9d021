"""Compile every numba kernel a plan can reach into numba's on-disk cache, once, at install.

numba compiles a kernel on its first call and caches the machine code beside the module
(``cache=True``). On a fresh install the first plan compiles them all: about 90 s of CPU on
this project's 2-core machine, for a plan that then takes milliseconds. ``ompl-terrain
compile`` (run by the README's install commands) pays that once, so that every later
process, the first ``plan`` included, loads the kernels from the cache in about a second.

It compiles by running what a user runs, on a tiny synthetic map: Hybrid-A* with every
heuristic, both dynamics modes, a reversing manoeuvre, the analytic shot, re-timing and
re-simulation, the envelope and paper profiles, and OMPL's baselines through the
propagator and validity checker. Running the code paths, rather than listing signatures,
keeps the set complete as the kernels change: each is compiled with the argument types the
planners really pass.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from ompl_terrain.planners.heuristics import HEURISTICS
from ompl_terrain.planners.warmup import reversing_corridor
from ompl_terrain.vehicle.params import VehicleParams


def compile_all(report: Callable[[str], None] | None = None) -> dict[str, float]:
    """Run every kernel once (see the module doc); returns the seconds each step took.
    ``report`` receives a line per step (e.g. ``print``)."""
    from ompl_terrain.planning import plan
    from ompl_terrain.problem import TerrainProblem

    terrain, start, goal = reversing_corridor()
    steps: dict[str, float] = {}

    def step(name: str, fn: Callable[[], object]) -> None:
        t0 = time.process_time()
        fn()
        steps[name] = time.process_time() - t0
        if report is not None:
            report(f"compiled {name:40s} {steps[name]:6.1f} s CPU")

    for profile in ("envelope", "paper"):
        vehicle = VehicleParams().replace(profile=profile)
        problem = TerrainProblem(terrain, vehicle, start, goal, goal_heading_tolerance_rad=0.35)
        for heuristic in HEURISTICS:
            for dynamics in ("paper", "integrated"):
                params = {"heuristic": heuristic, "dynamics": dynamics}
                if heuristic == "eq16" and dynamics == "paper":
                    params.update(analytic_every=5, anytime=True)
                step(f"hybrid_astar {profile} {heuristic} {dynamics}",
                     lambda p=params, pr=problem: plan(pr, "hybrid_astar", time_limit_s=60.0,
                                                       seed=0, planner_params=p))
        for baseline in ("rrt", "kpiece", "est"):
            step(f"{baseline} {profile}",
                 lambda b=baseline, pr=problem: plan(pr, b, time_limit_s=0.3, seed=0))
    return steps
