"""The re-simulation behind every reported path.

Every path a planner returns is re-simulated from its start with its controls by the same
compiled propagator (:func:`ompl_terrain.vehicle.propagate.simulate_controls`) that the search,
OMPL's StatePropagator and the validity checker use; its dense rows are what a
:class:`~ompl_terrain.run.result.PlanResult` reports.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ompl_terrain.terrain import queries
from ompl_terrain.vehicle import margins as envelope_margins
from ompl_terrain.vehicle.clearance import body_clearance_m
from ompl_terrain.vehicle.propagate import simulate_controls
from ompl_terrain.vehicle.status import OK, STATUS_NAMES

if TYPE_CHECKING:
    from ompl_terrain.ompl_glue.problem import TerrainProblem

#: Rounding slack (m, and rad for the heading) of the goal check of a re-simulated end: a
#: planner may stop exactly on the region's edge and re-simulation reproduces it to ~1e-13.
GOAL_SLACK = 1e-6


@dataclass
class Resimulation:
    """Outcome of re-simulating a control path (all arrays copied, local metres, seconds)."""

    ok: bool
    """No obstacle, invalid cell, map edge, stall under drive, or slope-limit violation."""
    reaches_goal: bool
    """The re-simulated end pose lies in the goal region (to :data:`GOAL_SLACK`)."""
    reason: str | None
    """Why ``ok`` is False (None when it is True)."""
    status_code: int
    """:mod:`~ompl_terrain.vehicle.status` code of the motion (``OK`` ...)."""
    failed_control_index: int
    """Index of the control where the motion failed, -1 when none did."""
    boundary_states: np.ndarray
    """``(k, 4)`` states ``(x, y, ψ, v)`` before each control, and the end state."""
    dense: np.ndarray
    """``(m, 8)`` rows ``(t, x, y, z, ψ, v, δ, u)`` at every propagation step."""
    travel_time_s: float
    """Time of the re-simulated motion (to the failure point if it failed)."""
    max_deviation_m: float
    """Largest 2-D distance between a planner state and its re-simulated counterpart."""
    max_heading_deviation_rad: float
    """Largest heading difference between a planner state and its re-simulated counterpart."""
    path_length_2d_m: float
    path_length_3d_m: float
    max_slope_deg: float
    """Largest |slope along the direction of travel| met (deg)."""
    end_goal_distance_m: float
    """2-D distance of the re-simulated end from the goal centre."""
    margins: np.ndarray = field(
        default_factory=lambda: np.empty((0, envelope_margins.N_MARGIN_COLS)))
    """``(m, 7)`` envelope margins per dense row (:func:`ompl_terrain.vehicle.margins.
    envelope_along`: pitch, roll, lateral acceleration, friction use, wheel load, bounding
    limit, speed cap)."""
    envelope: dict = field(default_factory=dict)
    """The path's extremes (:func:`ompl_terrain.vehicle.margins.summarise`) and the share of
    time each limit bounded the speed (``speed_limited_by``)."""
    body_clearance_m: np.ndarray = field(default_factory=lambda: np.empty(0))
    """Per dense row, the least distance (m) between the body and a blocked cell over the
    motion since the row before (:func:`body_clearance_along`)."""
    surfaces: dict | None = None
    """On a map with a surface layer, the distance (m) and time (s) on each class met
    (:meth:`~ompl_terrain.terrain.surfaces.SurfaceLayer.along_path`); None without one."""


CLEARANCE_STEP_M = 0.1
"""Spacing (m of travel) of the poses at which the body's clearance is measured."""


def body_clearance_along(problem: TerrainProblem, dense: np.ndarray) -> np.ndarray:
    """Per row of ``dense`` (columns ``t, x, y, z, ψ, ...``), the least clearance (m) between
    the vehicle's body and a blocked cell (:func:`ompl_terrain.vehicle.clearance.
    body_clearance_m`) at poses every :data:`CLEARANCE_STEP_M` since the row before
    (interpolated linearly between rows: within a centimetre of the arcs on 0.5 m rows)."""
    m = dense.shape[0]
    if m == 0:
        return np.empty(0)
    _, obst, valid, res = problem.terrain.grids()
    x, y, yaw = dense[:, 1], dense[:, 2], np.unwrap(dense[:, 4])
    step = np.hypot(np.diff(x), np.diff(y))
    pieces = np.maximum(np.ceil(step / CLEARANCE_STEP_M).astype(np.int64), 1)
    # Samples: every row, and evenly inside each interval (row k's own sample last).
    starts = np.concatenate([[0], np.cumsum(pieces)])
    # (vectorised: sample s of interval k is at fraction s / pieces[k], s = 1 .. pieces[k])
    within = np.arange(1, int(starts[-1]) + 1) - np.repeat(starts[:-1], pieces)
    fraction = np.concatenate([[0.0], within / np.repeat(pieces, pieces)])
    row = np.concatenate([[0], np.repeat(np.arange(1, m), pieces)])
    prev = np.maximum(row - 1, 0)
    xs = x[prev] + fraction * (x[row] - x[prev])
    ys = y[prev] + fraction * (y[row] - y[prev])
    yaws = yaw[prev] + fraction * (yaw[row] - yaw[prev])
    per_sample = body_clearance_m(obst, valid, res, problem.vehicle, xs, ys, yaws)
    return np.minimum.reduceat(per_sample, starts)


def resimulate(problem: TerrainProblem, controls: np.ndarray, durations: np.ndarray,
               planner_states: np.ndarray | None = None,
               replay_step_s: float | None = None) -> Resimulation:
    """Re-simulate ``controls (n, 2)`` held for ``durations (n,)`` from the problem's start.

    The motion is propagated in calls of ``replay_step_s`` (default: the problem's
    propagation step, the calls OMPL made), so a path from the OMPL propagator reproduces to
    rounding; a planner whose controls are whole primitives (Hybrid-A*) replays each control
    in one call (``math.inf``). Dense rows are recorded every propagation step either way.
    ``planner_states (n + 1, 4)``, the
    planner's own ``(x, y, ψ, v)`` before each control and at the end, gives the deviation.
    The slope limit of the problem (``max_pose_slope_deg``) is checked at every step.
    """
    controls = np.ascontiguousarray(controls, dtype=np.float64).reshape(-1, 2)
    durations = np.ascontiguousarray(durations, dtype=np.float64).reshape(-1)
    if controls.shape[0] != durations.shape[0]:
        raise ValueError(f"{controls.shape[0]} controls but {durations.shape[0]} durations")
    elev, obst, valid, res = problem.terrain.grids()
    start = np.array(problem.start, dtype=np.float64)
    step = float(problem.propagation_step_s)
    st, failed, boundary, dense6 = simulate_controls(
        elev, obst, valid, res, problem.params, start, controls, durations,
        step if replay_step_s is None else float(replay_step_s), step)
    boundary = np.array(boundary)
    dense6 = np.array(dense6)
    m = dense6.shape[0]
    dense = np.empty((m, 8))
    dense[:, 0:3] = dense6[:, 0:3]
    dense[:, 4:6] = dense6[:, 3:5]
    idx = dense6[:, 5].astype(np.int64)
    if controls.shape[0]:
        dense[:, 6:8] = controls[np.clip(idx, 0, controls.shape[0] - 1)]
    else:
        dense[:, 6:8] = 0.0
    dense[:, 3] = problem.terrain.elevations_at(dense[:, 1], dense[:, 2])  # (one compiled loop)
    slopes = np.abs(queries.directional_slopes_rad(elev, res, np.ascontiguousarray(dense[:, 1]),
                                                   np.ascontiguousarray(dense[:, 2]),
                                                   np.ascontiguousarray(dense[:, 4])))

    ok = st == OK
    reason = None
    if not ok:
        x, y = dense[-1, 1], dense[-1, 2]
        reason = (f"re-simulation: {STATUS_NAMES[st]} at control {failed} "
                  f"(t = {dense[-1, 0]:.2f} s, x = {x:.2f} m, y = {y:.2f} m)")
    elif problem.max_pose_slope_deg is not None:
        limit = math.radians(problem.max_pose_slope_deg)
        for i in range(m):
            x, y = float(dense[i, 1]), float(dense[i, 2])
            if queries.max_slope_rad(elev, res, x, y) > limit:
                ok = False
                reason = (f"re-simulation: slope beyond max_pose_slope_deg "
                          f"({problem.max_pose_slope_deg} deg) at t = {dense[i, 0]:.2f} s "
                          f"(x = {x:.2f} m, y = {y:.2f} m)")
                break

    end = boundary[-1]
    reaches_goal = bool(ok and problem.is_goal(float(end[0]), float(end[1]), float(end[2]),
                                               slack=GOAL_SLACK))
    max_dev = 0.0
    max_dev_yaw = 0.0
    if planner_states is not None:
        ps = np.asarray(planner_states, dtype=np.float64).reshape(-1, 4)
        k = min(ps.shape[0], boundary.shape[0])
        if k:
            d = np.hypot(ps[:k, 0] - boundary[:k, 0], ps[:k, 1] - boundary[:k, 1])
            dyaw = np.abs(np.remainder(ps[:k, 2] - boundary[:k, 2] + np.pi, 2 * np.pi) - np.pi)
            max_dev = float(np.nanmax(d)) if np.isfinite(d).any() else math.inf
            max_dev_yaw = float(np.nanmax(dyaw)) if np.isfinite(dyaw).any() else math.inf
    dxy = np.hypot(np.diff(dense[:, 1]), np.diff(dense[:, 2]))
    dz = np.diff(dense[:, 3])
    margin_rows = np.asarray(envelope_margins.envelope_along(elev, valid, res, problem.params,
                                                                  dense))
    extremes = envelope_margins.summarise(margin_rows)
    if m:
        # Attitude between the rows too (every 0.1 m), so no peak hides between two steps.
        (extremes["max_pitch_up_deg"], extremes["max_pitch_down_deg"],
         extremes["max_roll_deg"], extremes["max_lateral_accel_m_s2"]) = (
            float(v) for v in envelope_margins.attitude_extremes(elev, res, problem.params,
                                                                   dense, 0.1))
    extremes["speed_limited_by"] = envelope_margins.limit_shares(margin_rows, dense[:, 0])
    clearance = body_clearance_along(problem, dense)
    layer = problem.terrain.surfaces
    surfaces = None if layer is None else layer.along_path(dense[:, 1:3], dense[:, 0], res)
    return Resimulation(
        margins=margin_rows, envelope=extremes, body_clearance_m=clearance, surfaces=surfaces,
        ok=bool(ok), reaches_goal=reaches_goal, reason=reason, status_code=int(st),
        failed_control_index=int(failed), boundary_states=boundary, dense=dense,
        travel_time_s=float(dense[-1, 0]) if m else 0.0,
        max_deviation_m=max_dev, max_heading_deviation_rad=max_dev_yaw,
        path_length_2d_m=float(dxy.sum()), path_length_3d_m=float(np.hypot(dxy, dz).sum()),
        max_slope_deg=float(math.degrees(slopes.max())) if m else 0.0,
        end_goal_distance_m=problem.goal_distance_m(float(end[0]), float(end[1])),
    )
