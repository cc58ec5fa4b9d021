"""Compile every numba kernel a plan can reach into numba's on-disk cache, once, at install.

numba compiles a kernel on its first call and caches the machine code beside the module
(``cache=True``). On a fresh install the first plan compiles them all, for a plan that then
takes milliseconds. ``ompl-terrain compile`` (run by the README's install commands) pays that
once, so that every later process, the first ``plan`` included, loads the kernels from the
cache in about a second.

It compiles in two phases:

1. **In parallel**, one worker process per job (numba's compiler is single-threaded, and its
   file cache is shared between processes): :data:`CHAINS` of :data:`UNITS`, groups of entry
   kernels (the envelope's shared motion pieces; the primitive's arc; braking and the
   stop; the search kernel alone; its guidance grids and analytic shot; OMPL's propagator
   and validity checker with re-simulation; the trajectory pipeline) each called directly
   on a tiny synthetic map.
2. **By running what a user runs** on that map (in the same workers, split between them,
   or in this process with one job): Hybrid-A* with every
   heuristic, both dynamics modes, a reversing manoeuvre, the analytic shot, re-timing and
   re-simulation, the envelope and paper profiles, and OMPL's baselines through the
   propagator and validity checker. This loads what phase 1 compiled and compiles whatever
   it did not reach, so the set stays complete as the kernels change: each kernel is
   compiled with the argument types the planners really pass.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from ompl_terrain.planners.heuristics import HEURISTICS
from ompl_terrain.planners.warmup import reversing_corridor
from ompl_terrain.vehicle.params import VehicleParams

COLD_COMPILE_CPU_S = 60.0
"""About how much CPU a cold compile takes on this project's 2-core reference machine (s);
what the first plan of a fresh install announces."""

StepReport = Callable[[str, float], None]
"""Called with a finished step's name and the CPU seconds it took."""


def _unit_search() -> None:
    """The Hybrid-A*'s search kernel (with the primitive and hull tables and the gradient
    bounds it reads): one batch under a guidance grid of the type the planners pass. Its
    guidance grids and the analytic shot are units of their own, for the other worker."""
    from ompl_terrain.planners.search import HybridAStarSearch, SearchConfig

    terrain, start, goal = reversing_corridor()
    # A goal tolerance no batch of a few hundred expansions meets: reaching the goal would
    # compile the path's replay here, on the critical path.
    search = HybridAStarSearch(terrain, VehicleParams(), start, goal[:2], goal_tolerance_m=1e-3,
                               goal_yaw_rad=goal[2], goal_yaw_tolerance_rad=1e-3,
                               config=SearchConfig(analytic_every=0),
                               heuristic_grid=np.zeros(terrain.shape))
    batches = iter((False, True))
    search.run(should_stop=lambda: next(batches))


def _unit_guidance() -> None:
    """What guides the search: the default heuristic's grid and the one its improvements use,
    and the corridor's coarse routes (grid searches that share no kernel with the search)."""
    from ompl_terrain.planners.corridor import coarse_route_times
    from ompl_terrain.planners.heuristics import build_heuristic_grid
    from ompl_terrain.planners.search import SearchConfig

    terrain, start, goal = reversing_corridor()
    vehicle = VehicleParams()
    config = SearchConfig()
    for heuristic in sorted({config.heuristic, config.anytime_heuristic}):
        build_heuristic_grid(heuristic, terrain, vehicle, goal[:2], 2.0, config.guidance_scale)
    coarse_route_times(terrain, vehicle, start[:2], goal[:2], config.corridor_cell_m)


def _unit_shot() -> None:
    """The analytic shot: Reeds–Shepp curves driven in both dynamics modes."""
    from ompl_terrain.planners.analytic import ReedsSheppShot, drive_shot
    from ompl_terrain.planners.search import SearchConfig
    from ompl_terrain.vehicle.motion_model import MODE_INTEGRATED, MODE_PAPER

    terrain, start, goal = reversing_corridor()
    config = SearchConfig()
    shot = ReedsSheppShot(terrain, VehicleParams())
    for mode in (MODE_PAPER, MODE_INTEGRATED):
        drive_shot(shot, terrain, (*start, 1.0, 1, 0.0), goal, mode, config.substep_m,
                   config.min_speed_m_s, config.primitive_length_m)


def _unit_propagation() -> None:
    """OMPL's propagator and validity checker (with the body test), re-simulation of a
    control path with its envelope margins, and re-timing's drive through the propagator."""
    from ompl_terrain.ompl_glue.problem import TerrainProblem
    from ompl_terrain.planners.warmup import warm_up_retiming
    from ompl_terrain.run.resimulate import resimulate

    terrain, start, goal = reversing_corridor()
    vehicle = VehicleParams()
    problem = TerrainProblem(terrain, vehicle, start, goal, goal_heading_tolerance_rad=0.35)
    problem.warm_up()
    resimulate(problem, np.array([[0.1, 1.0], [0.0, -1.0]]), np.array([1.0, 0.5]))
    warm_up_retiming(terrain, vehicle)


def _unit_trajectory() -> None:
    """The trajectory pipeline (smoothing, speed profile, closed-loop tracking) along a
    straight drive down the corridor."""
    from ompl_terrain.ompl_glue.problem import TerrainProblem
    from ompl_terrain.trajectory import build_trajectory
    from ompl_terrain.trajectory.geometry import Piece
    from ompl_terrain.trajectory.smoother import envelope_faults

    terrain, start, goal = reversing_corridor()
    vehicle = VehicleParams()
    problem = TerrainProblem(terrain, vehicle, start, (30.0, 4.5))  # (any heading)
    x = np.linspace(start[0], 30.0, 41)
    y = np.full_like(x, start[1])
    zeros = np.zeros_like(x)
    build_trajectory(problem, x, y, zeros, np.linspace(0.0, 3.0, x.size), zeros)
    # (the smoother's quick envelope look, which only a piece that needs detours reaches)
    envelope_faults(Piece(np.column_stack([x, y]), 1, 0.0, 0.0), terrain, vehicle)


def _unit_pieces() -> None:
    """The pieces that the arcs, the braking and the propagator all call (the envelope's
    governed and grip-limited motion, the longitudinal closed forms, the body's sweep), first:
    the other worker's braking, after the guidance grids, then loads them instead of
    compiling them too."""
    from ompl_terrain.vehicle import footprint as fp
    from ompl_terrain.vehicle.envelope_piece import governed_motion
    from ompl_terrain.vehicle.surface import kernel_params

    terrain, _start, _goal = reversing_corridor()
    elev, obst, valid, res = terrain.grids()
    p = kernel_params(VehicleParams(), terrain)
    # (float64 everywhere, as the simulator passes them: one signature)
    governed_motion(p, 1.0, 2.0, 0.1, 0.25, 5.0, math.inf, 9.81, 0.0, 0.0, 0.05, 0.0, 0.8)
    # The body's sweep, with "no clearance grid" as simulate_arc passes it.
    hull = fp.sweep_hull(p, 0.1, 0.25)
    fp.sweep_status(obst, valid, np.empty((0, 0), dtype=np.float32), res, p, hull, 3.0, 4.5,
                    1.0, 0.0)
    terrain.gradient_at(3.0, 4.5)


def _unit_arcs() -> None:
    """The motion primitive's arc as Python and the trajectory's speed profile call it, in
    both dynamics modes, with the envelope's arc that the search, the speed profile and the
    shot share."""
    from ompl_terrain.vehicle.motion_model import MODE_INTEGRATED, MODE_PAPER, SUBSTEP_M
    from ompl_terrain.vehicle.primitive import simulate_arc
    from ompl_terrain.vehicle.surface import kernel_params

    terrain, _start, _goal = reversing_corridor()
    elev, obst, valid, res = terrain.grids()
    p = kernel_params(VehicleParams(), terrain)
    for mode in (MODE_PAPER, MODE_INTEGRATED):
        simulate_arc(elev, obst, valid, res, p, 3.0, 4.5, 0.0, 1.0, 1, 0.1, 2.0, SUBSTEP_M, mode)


def _unit_braking() -> None:
    """Braking and the stop as Python calls them, with the stepped stop and the braking pass
    that the search calls."""
    from ompl_terrain.planners.warmup import warm_up_braking
    from ompl_terrain.vehicle.motion_model import SUBSTEP_M

    terrain, _start, _goal = reversing_corridor()
    warm_up_braking(terrain, VehicleParams(), SUBSTEP_M)


UNITS: dict[str, Callable[[], None]] = {
    "pieces": _unit_pieces,
    "arcs": _unit_arcs,
    "braking": _unit_braking,
    "search": _unit_search,
    "guidance": _unit_guidance,
    "shot": _unit_shot,
    "propagation": _unit_propagation,
    "trajectory": _unit_trajectory,
}
"""Phase 1's units, by name."""

CHAINS: tuple[tuple[str, ...], ...] = (("pieces", "arcs", "search", "shot"),
                                       ("guidance", "braking", "propagation", "trajectory"))
"""Phase 1's jobs: each runs its units in order in one worker process, the two about equally
long. Two processes that compile the same callee at once both pay for it, so a unit runs
only once the other worker has cached what it shares: the envelope's pieces come first, and
the braking, which shares them and the arc's, waits behind the guidance grids, which share
nothing; the search calls both, and comes after the arcs, by when the braking is
cached; the trajectory's tracking drives the propagator, and follows it; the shot drives the
arc."""


def _run_chain(names: tuple[str, ...]) -> list[tuple[str, float]]:
    """Run units in order (in a worker process); returns each one's CPU seconds."""
    out = []
    for name in names:
        t0 = time.process_time()
        UNITS[name]()
        out.append((name, time.process_time() - t0))
    return out


def default_jobs() -> int:
    """Worker processes for phase 1: one per core this process may use, at most one per
    chain."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not Linux
        cores = os.cpu_count() or 1
    return max(1, min(cores, len(CHAINS)))


UserStep = tuple[str, str, str, dict[str, object]]
"""A phase-2 step: ``(name, vehicle profile, planner, planner parameters)``."""


def _user_steps() -> list[UserStep]:
    """Phase 2: the planning runs a user makes, on the reversing corridor (named only: the
    worker that runs a step builds its problem)."""
    steps: list[UserStep] = []
    for profile in ("envelope", "paper"):
        for heuristic in HEURISTICS:
            for dynamics in ("paper", "integrated"):
                params: dict[str, object] = {"heuristic": heuristic, "dynamics": dynamics}
                if heuristic == "eq16" and dynamics == "paper":
                    params.update(analytic_every=5, anytime=True)
                steps.append((f"hybrid_astar {profile} {heuristic} {dynamics}", profile,
                              "hybrid_astar", params))
        for baseline in ("rrt", "kpiece", "est"):
            steps.append((f"{baseline} {profile}", profile, baseline, {}))
    return steps


def _run_user_steps(part: int, parts: int) -> list[tuple[str, float]]:
    """Run every ``parts``-th of phase 2's steps from the ``part``-th (in a worker process);
    returns each one's CPU seconds."""
    from ompl_terrain.ompl_glue.problem import TerrainProblem
    from ompl_terrain.run.plan import plan

    terrain, start, goal = reversing_corridor()
    problems: dict[str, TerrainProblem] = {}
    out = []
    for name, profile, planner, params in _user_steps()[part::parts]:
        if profile not in problems:
            problems[profile] = TerrainProblem(terrain, VehicleParams().replace(profile=profile),
                                               start, goal, goal_heading_tolerance_rad=0.35)
        t0 = time.process_time()
        if planner == "hybrid_astar":
            plan(problems[profile], planner, time_limit_s=60.0, seed=0, planner_params=params)
        else:
            plan(problems[profile], planner, time_limit_s=0.3, seed=0)
        out.append((name, time.process_time() - t0))
    return out


def step_count() -> int:
    """How many steps :func:`compile_all` reports (for a progress bar)."""
    return len(UNITS) + len(_user_steps())


def compile_all(report: StepReport | None = None, jobs: int | None = None) -> dict[str, float]:
    """Compile every kernel (see the module doc); returns the CPU seconds of each step (a
    phase-1 unit's are its worker's). ``jobs``: worker processes (default
    :func:`default_jobs`; 1 runs everything in this process). ``report`` is called as each
    step ends."""
    jobs = default_jobs() if jobs is None else int(jobs)
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    steps: dict[str, float] = {}

    def done(name: str, cpu_s: float) -> None:
        steps[name] = cpu_s
        if report is not None:
            report(name, cpu_s)

    if jobs == 1:
        for chain in CHAINS:
            for name, cpu_s in _run_chain(chain):
                done(f"unit {name}", cpu_s)
        for name, cpu_s in _run_user_steps(0, 1):
            done(name, cpu_s)
        return steps
    # spawn, not fork: a forked child would inherit this process's LLVM state. Phase 2 waits
    # for the whole of phase 1 (a plan would compile what the other worker is compiling), and
    # runs in the same workers, split between them: they have the kernels loaded already.
    context = multiprocessing.get_context("spawn")
    workers = min(jobs, len(CHAINS))
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        for future in as_completed([pool.submit(_run_chain, c) for c in CHAINS]):
            for name, cpu_s in future.result():
                done(f"unit {name}", cpu_s)
        parts = [pool.submit(_run_user_steps, k, workers) for k in range(workers)]
        for future in as_completed(parts):
            for name, cpu_s in future.result():
                done(name, cpu_s)
    return steps


def kernels_cached() -> bool | None:
    """Whether the search kernel is in numba's on-disk cache (None: cannot tell). A plan
    that finds it missing will compile for about a minute first."""
    from ompl_terrain.planners import search_core

    try:
        index = search_core.search_batch._cache._cache_file._index_path
    except AttributeError:  # another numba's internals
        return None
    return Path(index).is_file()


def cold_cache_notice() -> str | None:
    """What a plan should say before it starts on an empty cache (a fresh install that
    skipped ``ompl-terrain compile``), rather than sit silent for a minute; else None."""
    if kernels_cached() is not False:
        return None
    return (f"compiling the planning kernels, once, about {COLD_COMPILE_CPU_S:.0f} s of CPU "
            f"(`ompl-terrain compile` does it ahead, in parallel)")
