"""One call to plan: run any registered planner on a :class:`TerrainProblem`, get a checked result.

>>> result = plan(problem, "rrt", time_limit_s=10.0, seed=1)   # doctest: +SKIP
>>> result.status, result.travel_time_s                       # doctest: +SKIP

Every returned path is re-simulated (see :mod:`ompl_terrain.run.resimulate`), so results from
different planners compare apples to apples. OMPL's console output is quiet (warnings and
errors only) by default; switch it with
:func:`ompl_terrain.ompl_glue.runtime.set_ompl_log_level`.
"""

from __future__ import annotations

import math
import random
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import ompl.base as ob
import ompl.control as oc

from ompl_terrain.errors import ProblemError
from ompl_terrain.ompl_glue.limits import MAX_SEED, check_seed, check_time_limit
from ompl_terrain.ompl_glue.problem import TerrainProblem
from ompl_terrain.ompl_glue.runtime import seed_ompl
from ompl_terrain.ompl_glue.space import state_values
from ompl_terrain.planners.params import apply_planner_params
from ompl_terrain.planners.registry import PlannerInfo, make_planner, require_available
from ompl_terrain.run.progress import PlanProgress, ProgressFn, Throttle
from ompl_terrain.run.resimulate import resimulate
from ompl_terrain.run.result import PlanResult
from ompl_terrain.trajectory import build_trajectory


def _status_name(status) -> str:
    """OMPL's status text; the 2.0.1 wheel says "Unknown status" for INFEASIBLE, so fall back
    to the enum name then."""
    text = str(status)
    if text.lower().startswith("unknown"):
        name = getattr(_status_code(status), "name", None)
        if name and name != "UNKNOWN":
            return name.replace("_", " ").capitalize()
    return text


def _status_code(status):
    try:
        return status.getStatus()
    except Exception:  # pragma: no cover
        return status


def _copy_path(path: oc.PathControl) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(states (n+1, 4), controls (n, 2), durations (n,)) copied out of an OMPL path at once."""
    n_states = int(path.getStateCount())
    states = np.array([state_values(path.getState(i)) for i in range(n_states)],
                      dtype=np.float64).reshape(-1, 4)
    n_controls = int(path.getControlCount())
    controls = np.empty((n_controls, 2))
    for i in range(n_controls):
        c = path.getControl(i)
        controls[i, 0] = float(c[0])
        controls[i, 1] = float(c[1])
    durations = np.array([float(d) for d in path.getControlDurations()],
                         dtype=np.float64).reshape(-1)
    return states, controls, durations


def _graph_size(planner: ob.Planner, si) -> tuple[int | None, int | None]:
    try:
        pd = ob.PlannerData(si)
        planner.getPlannerData(pd)
        return int(pd.numVertices()), int(pd.numEdges())
    except Exception:  # a planner without planner data support
        return None, None


def _search_statistics(planner: ob.Planner) -> dict[str, Any]:
    fn = getattr(planner, "search_statistics", None)
    if not callable(fn):
        return {}
    stats = fn()
    return dict(stats) if stats else {}


def plan(problem: TerrainProblem, planner: str = "hybrid_astar", *,
         time_limit_s: float = 10.0,
         seed: int | None = None, planner_params: Mapping[str, Any] | None = None,
         allow_approximate: bool = False,
         should_stop: Callable[[], bool] | None = None, smooth: bool = True,
         progress: ProgressFn | None = None, replay: bool = True) -> PlanResult:
    """Run registered planner ``planner`` (default ``"hybrid_astar"``, as everywhere else) on
    ``problem`` for at most ``time_limit_s`` seconds.

    ``seed`` (an int in ``[0, 2**32 - 2]``; None draws one, reported in ``result.seed``)
    seeds OMPL right before the planner is allocated, so the same seed gives the same path.
    ``planner_params`` go to the planner (see :func:`apply_planner_params`). An approximate
    solution (the planner's closest approach) is reported as ``status="none"`` unless
    ``allow_approximate`` is True. Bad input raises :class:`ProblemError` before any OMPL
    call; planning that finds nothing returns ``status="none"`` with the reason.

    ``should_stop`` (polled by the planner's termination condition with the time limit)
    ends planning early when it returns True, as the time limit does: a planner with an
    incumbent (Hybrid-A*'s ``anytime`` mode) returns its best path so far, which is then
    re-simulated and reported as usual, with ``stats["interrupted"] = True``.

    With ``smooth`` (the default) a path that re-simulates cleanly also gets a trajectory
    (``result.trajectory``, :mod:`ompl_terrain.trajectory`): smoothed, with its time-optimal
    speed profile, and driven closed loop by a tracker through the same propagator;
    ``stats["trajectory_time_s"]`` is what that took (not counted in ``compute_time_s``).

    ``progress`` receives a :class:`~ompl_terrain.run.progress.PlanProgress` (elapsed time,
    expanded nodes and best travel time so far where the planner reports them, paths found)
    at most every 0.25 s while the planner runs, and a last one (``done``) when it ends. An
    exception it raises stops planning and is raised again from ``plan``.

    ``replay=False`` is for a caller that re-simulates, itself, the part of the path it
    reports (the mosaic planner's legs report their commit and a stop, not the look-ahead):
    the planner's path comes back as it found it, not re-simulated, with status
    ``"unreplayed"`` (never a success), its states, controls and durations, no dense rows.
    """
    if not isinstance(problem, TerrainProblem):
        raise ProblemError(f"problem must be a TerrainProblem, got {type(problem).__name__}")
    limit = check_time_limit(time_limit_s)
    seed = check_seed(seed)
    info = require_available(planner)
    if planner_params is not None and not isinstance(planner_params, Mapping):
        raise ProblemError(f"planner_params must be a mapping name -> value, "
                           f"got {type(planner_params).__name__}")
    if seed is None:
        seed = random.SystemRandom().randrange(0, MAX_SEED + 1)
    # One OMPL SimpleSetup solved from two threads at once crashes the process (RRT and EST
    # segfaulted, KPIECE1 raised SIGFPE): a plan() that finds the problem busy plans on a
    # copy with OMPL objects of its own (the map, and its cached grids, are shared).
    if not problem.in_use.acquire(blocking=False):
        problem = problem.copy()
        problem.in_use.acquire()
    try:
        return _plan(problem, info, limit, seed, planner_params, allow_approximate,
                     should_stop, smooth, progress, replay)
    finally:
        problem.in_use.release()


def _plan(problem: TerrainProblem, info: PlannerInfo, limit: float, seed: int,
          planner_params: Mapping[str, Any] | None, allow_approximate: bool,
          should_stop: Callable[[], bool] | None, smooth: bool,
          progress: ProgressFn | None, replay: bool = True) -> PlanResult:
    """:func:`plan` on a problem no other thread is planning on."""
    ss = problem.simple_setup
    si = problem.space_information
    ss.clear()
    seed_ompl(seed)
    problem.goal_region.reset_rng()
    pl = make_planner(info.name, si, problem)
    applied = apply_planner_params(pl, planner_params, info.name)
    ss.setPlanner(pl)
    ss.setup()
    problem.warm_up()
    problem.propagator.calls = 0
    problem.validity_checker.calls = 0
    t0 = time.perf_counter()
    interrupted = [False]
    failed: list[BaseException] = []  # an exception of the progress callback

    def report(done: bool = False) -> None:
        expanded, best, found = _live_progress(pl, ss)
        progress(PlanProgress(info.name, time.perf_counter() - t0, limit, expanded, best,
                              found, done))

    reporter = Throttle(report) if progress is not None else None
    if should_stop is None and reporter is None:
        status = ss.solve(limit)
    else:
        def stop() -> bool:
            # Polled by the planner (in C++ for OMPL's own): an exception must not cross it.
            if reporter is not None and not failed:
                try:
                    reporter()
                except BaseException as exc:  # noqa: BLE001 (re-raised after solve)
                    # Without its traceback: that holds the planner's frames (and OMPL
                    # objects) for as long as the caller keeps the exception.
                    failed.append(exc.with_traceback(None))
            if should_stop is not None:
                interrupted[0] = interrupted[0] or bool(should_stop())
            return interrupted[0] or bool(failed)

        user = ob.PlannerTerminationCondition(stop)
        timed = ob.timedPlannerTerminationCondition(limit)
        ptc = ob.plannerOrTerminationCondition(user, timed)
        status = ss.solve(ptc)
        del ptc, timed, user  # (nanobind reports live ones at exit as leaks)
    compute_s = time.perf_counter() - t0
    if failed:
        raise failed[0]
    if reporter is not None:
        report(done=True)

    code = _status_code(status)
    planner_status = _status_name(status)
    search_stats = _search_statistics(pl)
    vertices, edges = _graph_size(pl, si)
    if not vertices and "graph_vertices" in search_stats:
        vertices = int(search_stats["graph_vertices"])
    expanded = search_stats.get("expanded_nodes")
    stats: dict[str, Any] = {
        "ompl_planner": pl.getName(),
        "ompl_compute_time_s": float(ss.getLastPlanComputationTime()),
        "propagator_calls": problem.propagator.calls,
        "validity_checks": problem.validity_checker.calls,
        "planner_params": applied,
        "problem": problem.describe(),
        "interrupted": interrupted[0],
    }
    stats.update({k: v for k, v in search_stats.items() if k not in stats})
    result = PlanResult(
        planner=info.name, seed=seed, status="none", reason="", planner_status=planner_status,
        compute_time_s=compute_s, time_limit_s=limit, graph_vertices=vertices,
        graph_edges=edges, expanded_nodes=None if expanded is None else int(expanded),
        stats=stats)

    have = bool(ss.haveSolutionPath())
    exact = bool(ss.haveExactSolutionPath())
    if have and not exact:
        try:
            stats["approximate_goal_distance_m"] = float(
                ss.getProblemDefinition().getSolutionDifference())
        except Exception:
            pass
    if not have or (not exact and not allow_approximate):
        result.reason = _no_path_reason(code, limit, compute_s, stats, search_stats, have)
        return result

    path = ss.getSolutionPath()
    states, controls, durations = _copy_path(path)
    result.path_control = oc.PathControl(path)
    del path  # the handle dangles after the next ss.clear(); only copies leave this function
    result.states, result.controls, result.durations = states, controls, durations
    result.travel_time_s = float(durations.sum())
    if not replay:
        result.status = "unreplayed"
        result.reason = f"the planner's {'exact' if exact else 'approximate'} path, not " \
                        "re-simulated (replay=False: the caller re-simulates what it reports)"
        return result
    # A planner whose controls are whole primitives says so (HybridAStar.replay_step_s).
    res = resimulate(problem, controls, durations, states,
                     replay_step_s=getattr(pl, "replay_step_s", None))
    dense = res.dense
    (result.t, result.x, result.y, result.z, result.yaw, result.v, result.steer,
     result.torque) = (dense[:, i].copy() for i in range(8))
    result.valid = res.ok
    result.resim_travel_time_s = res.travel_time_s
    result.max_deviation_m = res.max_deviation_m
    result.path_length_2d_m = res.path_length_2d_m
    result.path_length_3d_m = res.path_length_3d_m
    result.max_slope_deg = res.max_slope_deg
    for key, value in res.envelope.items():
        setattr(result, key, value)
    result.margins = res.margins
    result.surfaces = res.surfaces
    result.body_clearance_m = res.body_clearance_m
    result.min_clearance_m = float(res.body_clearance_m.min()) if res.body_clearance_m.size \
        else None
    result.goal_distance_m = res.end_goal_distance_m
    stats["max_heading_deviation_rad"] = res.max_heading_deviation_rad
    if not res.ok:
        result.status = "invalid"
        result.invalid_reason = res.reason
        result.reason = f"the planner's path fails on re-simulation: {res.reason}"
    elif exact and not res.reaches_goal:
        result.status = "invalid"
        result.invalid_reason = (f"re-simulation: the path ends {res.end_goal_distance_m:.2f} m "
                                 f"from the goal centre, outside the goal region")
        result.reason = "the planner's path misses the goal on re-simulation"
    elif exact:
        result.status = "exact"
        result.reason = "exact solution, re-simulated into the goal region"
    else:
        result.status = "approximate"
        result.reason = (f"approximate solution: ends {res.end_goal_distance_m:.2f} m from "
                         f"the goal centre")
    if smooth and result.status in ("exact", "approximate"):
        t_traj = time.perf_counter()
        result.trajectory = build_trajectory(problem, result.x, result.y, result.yaw,
                                             result.v, result.steer)
        stats["trajectory_time_s"] = time.perf_counter() - t_traj
    return result


def _live_progress(pl: ob.Planner, ss: oc.SimpleSetup) -> tuple[int | None, float | None, int]:
    """``(expanded nodes, best travel time, paths found)`` of a running planner: its own
    ``live_progress()`` when it has one (Hybrid-A*), else the solutions its problem
    definition holds (OMPL's planners; no expansion count or cost to report)."""
    if hasattr(pl, "live_progress"):
        return pl.live_progress()
    return None, None, int(ss.getProblemDefinition().getSolutionCount())


def _no_path_reason(code, limit: float, compute_s: float, stats: dict, search_stats: dict,
                    have_approx: bool) -> str:
    PS = ob.PlannerStatus
    extra = search_stats.get("reason")
    if search_stats.get("search_outcome") == "exact" and search_stats.get("retime_failure"):
        # The search found a path that its own dynamics model allowed but the terrain did not.
        base = "no drivable path: the path found does not replay over the terrain"
        return f"{base}; {extra}" if extra else base
    if code == PS.INFEASIBLE:
        base = "search space exhausted: the goal is unreachable from the start"
    elif code == PS.ABORT:
        base = "planner aborted"
    elif code == PS.INVALID_START:
        base = "the planner found no valid start state"
    elif code == PS.INVALID_GOAL:
        base = "the planner found the goal invalid"
    elif code == PS.UNRECOGNIZED_GOAL_TYPE:
        base = "the planner does not support this goal type"
    elif code == PS.CRASH:
        base = "the planner crashed"
    elif stats.get("interrupted"):
        base = f"interrupted after {compute_s:.1f} s, before reaching the goal"
    elif code in (PS.TIMEOUT, PS.APPROXIMATE_SOLUTION) or compute_s >= 0.99 * limit:
        base = f"time limit reached ({limit:g} s) without reaching the goal"
    else:
        base = f"no solution (planner status: {stats.get('ompl_planner', '')} {code})"
    closest = search_stats.get("closest_approach_m")
    if not have_approx and closest is not None and math.isfinite(closest):
        base += f"; the search came within {closest:.1f} m of the goal centre"
    if have_approx and "approximate_goal_distance_m" in stats:
        base += (f"; closest approach {stats['approximate_goal_distance_m']:.2f} m from the "
                 f"goal centre (approximate solution discarded)")
    if extra:
        base += f"; {extra}"
    return base
