"""One checked, comparable result type for every planner, and the re-simulation behind it.

Every path a planner returns is re-simulated from its start with its controls by the same
compiled propagator (:func:`ompl_terrain.vehicle.propagate.simulate_controls`); the path arrays
of a :class:`PlanResult` come from that dense re-simulated trajectory, and a path that
collides, stalls or (for an exact solution) misses the goal on re-simulation is reported as
``status="invalid"``, never as a success.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ompl_terrain.run.drivable import drivable_of
from ompl_terrain.terrain import queries
from ompl_terrain.vehicle import margins as envelope_margins
from ompl_terrain.vehicle.clearance import body_clearance_m
from ompl_terrain.vehicle.propagate import simulate_controls
from ompl_terrain.vehicle.status import OK, STATUS_NAMES

if TYPE_CHECKING:
    from ompl_terrain.ompl_glue.problem import TerrainProblem

#: Status values of a PlanResult.
STATUSES = ("exact", "approximate", "none", "invalid")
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
    fraction = np.concatenate([[0.0]] + [np.arange(1, n + 1) / n for n in pieces])
    row = np.concatenate([[0]] + [np.full(n, k + 1) for k, n in enumerate(pieces)])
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
    slopes = np.empty(m)
    for i in range(m):
        x, y, yaw = float(dense[i, 1]), float(dense[i, 2]), float(dense[i, 4])
        dense[i, 3] = queries.elevation_at(elev, res, x, y)
        slopes[i] = abs(queries.directional_slope_rad(elev, res, x, y, yaw))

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


@dataclass
class PlanResult:
    """What :func:`ompl_terrain.run.plan.plan` returns, the same for every planner.

    ``status``: ``"exact"`` (a re-simulated path reaches the goal region), ``"approximate"``
    (only with ``allow_approximate=True``: a valid path that ends short of the goal),
    ``"none"`` (no path; ``reason`` says why: time limit reached, search space exhausted ...)
    or ``"invalid"`` (the planner returned a path that collides, stalls or misses the goal
    on re-simulation; ``invalid_reason`` says how). Only ``"exact"`` is a success.

    The path arrays (one entry per propagation step of the re-simulated trajectory) are
    ``t`` (s), ``x``, ``y``, ``z`` (m, local), ``yaw`` ψ (rad), ``v`` (signed m/s),
    ``steer`` δ (rad) and ``torque`` u (command in [-1, 1]) — the control in force during the
    step that ends at that state (the first control for the start row); they are None when
    there is no path.
    """

    planner: str
    seed: int | None
    status: str
    reason: str
    planner_status: str
    """OMPL's own PlannerStatus text ("Exact solution", "Timeout", ...)."""
    compute_time_s: float
    time_limit_s: float
    valid: bool = False
    """The returned path re-simulated without collision or stall (False when no path)."""
    invalid_reason: str | None = None
    travel_time_s: float | None = None
    """Sum of the path's control durations (s), as the planner reports it."""
    resim_travel_time_s: float | None = None
    max_deviation_m: float | None = None
    path_length_2d_m: float | None = None
    path_length_3d_m: float | None = None
    max_slope_deg: float | None = None
    """Largest |terrain slope along the travel direction| at the reference point (deg)."""
    max_pitch_up_deg: float | None = None
    """Largest body pitch uphill along the travel direction, from the four wheels (deg)."""
    max_pitch_down_deg: float | None = None
    """Largest body pitch downhill along the travel direction, signed (deg, <= 0)."""
    max_roll_deg: float | None = None
    """Largest |body roll| from the four wheels (deg)."""
    max_lateral_accel_m_s2: float | None = None
    """Largest |v² κ| (m/s²)."""
    min_traction_margin: float | None = None
    """Smallest 1 − tyre force / μN along the path (None with the traction limit off)."""
    min_wheel_load_fraction: float | None = None
    """Smallest wheel normal force as a fraction of an equal share (load transfer)."""
    min_clearance_m: float | None = None
    """Least distance (m) between the body and an obstacle or invalid cell along the path
    (every 0.1 m; ``inf`` with none within 20 m); 0 means they overlap, which only a path
    planned with ``footprint_check = false`` can do."""
    body_clearance_m: np.ndarray | None = None
    """Per path row, the least body clearance (m) since the row before."""
    speed_limited_by: dict | None = None
    """Share of the travel time during which each limit bounded the speed."""
    surfaces: dict | None = None
    """On a map with a surface layer, ``{class: {"distance_m", "time_s"}}`` of the
    re-simulated path on each class it meets; None without a layer."""
    margins: np.ndarray | None = None
    """``(m, 7)`` envelope margins per path row (see :mod:`ompl_terrain.vehicle.margins`)."""
    goal_distance_m: float | None = None
    """2-D distance of the (re-simulated) path's end from the goal centre."""
    graph_vertices: int | None = None
    graph_edges: int | None = None
    expanded_nodes: int | None = None
    t: np.ndarray | None = None
    x: np.ndarray | None = None
    y: np.ndarray | None = None
    z: np.ndarray | None = None
    yaw: np.ndarray | None = None
    v: np.ndarray | None = None
    steer: np.ndarray | None = None
    torque: np.ndarray | None = None
    states: np.ndarray | None = None
    """``(n + 1, 4)`` planner states ``(x, y, ψ, v)`` at the control boundaries."""
    controls: np.ndarray | None = None
    """``(n, 2)`` controls ``(δ, u)``."""
    durations: np.ndarray | None = None
    """``(n,)`` control durations (s)."""
    path_control: Any = None
    """A private copy of the ``oc.PathControl`` (safe after ``ss.clear()`` or a re-solve)."""
    stats: dict = field(default_factory=dict)
    trajectory: Any = None
    """The :class:`~ompl_terrain.trajectory.Trajectory` built on the re-simulated path
    (smoothed, speed-profiled, tracked closed loop), or None (``plan(..., smooth=False)``,
    or no path)."""

    def __repr__(self) -> str:
        """One line (no arrays): :meth:`summary` without the reason."""
        if self.travel_time_s is None:
            return (f"PlanResult({self.planner}: {self.status}, computed in "
                    f"{self.compute_time_s:.2f} s)")
        return (f"PlanResult({self.planner}: {self.status}, travel {self.travel_time_s:.1f} s, "
                f"length {self.path_length_2d_m:.1f} m, computed in {self.compute_time_s:.2f} s)")

    @property
    def success(self) -> bool:
        """True only for an exact solution that re-simulated cleanly into the goal region."""
        return self.status == "exact"

    @property
    def n_controls(self) -> int:
        return 0 if self.controls is None else int(self.controls.shape[0])

    def path_array(self) -> np.ndarray | None:
        """``(m, 8)`` array of the columns ``t, x, y, z, ψ, v, δ, u`` (None without a path)."""
        if self.t is None:
            return None
        return np.column_stack([self.t, self.x, self.y, self.z, self.yaw, self.v,
                                self.steer, self.torque])

    def to_dict(self, include_path: bool = True) -> dict[str, Any]:
        """A JSON-ready dict (arrays become lists, NaN/inf become None; no OMPL objects).

        Stats whose key starts with ``_`` (bulky diagnostics such as expanded positions) are
        left out.
        """
        out: dict[str, Any] = {}
        for name in ("planner", "seed", "status", "reason", "planner_status", "success",
                     "valid", "invalid_reason", "compute_time_s", "time_limit_s",
                     "travel_time_s", "resim_travel_time_s", "max_deviation_m",
                     "path_length_2d_m", "path_length_3d_m", "max_slope_deg",
                     "max_pitch_up_deg", "max_pitch_down_deg", "max_roll_deg",
                     "max_lateral_accel_m_s2", "min_traction_margin",
                     "min_wheel_load_fraction", "min_clearance_m", "speed_limited_by",
                     "surfaces", "goal_distance_m",
                     "graph_vertices", "graph_edges", "expanded_nodes"):
            out[name] = jsonable(getattr(self, name))
        out["stats"] = jsonable({k: v for k, v in self.stats.items()
                                  if not str(k).startswith("_")})
        out["trajectory"] = None if self.trajectory is None else jsonable(
            trajectory_summary(self.trajectory))
        out["drivable"] = jsonable(drivable_of(self).as_dict())
        if include_path:
            out["path"] = None if self.t is None else {
                name: jsonable(getattr(self, name))
                for name in ("t", "x", "y", "z", "yaw", "v", "steer", "torque")}
            out["controls"] = jsonable(self.controls)
            out["durations"] = jsonable(self.durations)
            out["states"] = jsonable(self.states)
            if self.trajectory is not None:
                out["trajectory"]["samples"] = {
                    name: jsonable(getattr(self.trajectory, name))
                    for name in ("t", "x", "y", "z", "yaw", "kappa", "v", "a")}
        return out

    def summary(self) -> str:
        """One line for logs and the CLI."""
        if self.travel_time_s is None:
            return (f"{self.planner}: {self.status} ({self.reason}) in "
                    f"{self.compute_time_s:.2f} s")
        return (f"{self.planner}: {self.status}, travel {self.travel_time_s:.1f} s, "
                f"length {self.path_length_2d_m:.1f} m, pitch {_deg(self.max_pitch_up_deg)}/"
                f"{_deg(self.max_pitch_down_deg)} deg, roll {_deg(self.max_roll_deg)} deg, "
                f"computed in {self.compute_time_s:.2f} s ({self.reason})")


def trajectory_summary(trajectory: Any) -> dict[str, Any]:
    """The figures of a trajectory and its closed-loop check, JSON-ready."""
    tracking = trajectory.tracking
    return {
        "travel_time_s": trajectory.travel_time_s, "feasible": trajectory.feasible,
        "passed": trajectory.passed, "reason": trajectory.reason or (
            tracking.reason if tracking is not None else "not checked"),
        "tracking": None if tracking is None else {
            "reached_goal": tracking.reached_goal, "reason": tracking.reason,
            "arrival_time_s": tracking.arrival_time_s,
            "max_cross_track_m": tracking.max_cross_track_m,
            "rms_cross_track_m": tracking.rms_cross_track_m},
        **trajectory.stats,
    }


def _deg(value: float | None) -> str:
    return "-" if value is None else f"{value:+.1f}"


def jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()]
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        f = float(value)
        return f if math.isfinite(f) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value
