"""One checked, comparable result type for every planner.

The path arrays of a :class:`PlanResult` come from the dense re-simulated trajectory
(:mod:`ompl_terrain.run.resimulate`): a path that collides, stalls or (for an exact solution)
misses the goal on re-simulation is reported as ``status="invalid"``, never as a success.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ompl_terrain.run.drivable import drivable_of

if TYPE_CHECKING:
    import ompl.control as oc

    from ompl_terrain.trajectory import Trajectory

#: Status values of a PlanResult ("unreplayed": only from ``plan(..., replay=False)``).
STATUSES = ("exact", "approximate", "none", "invalid", "unreplayed")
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
    path_control: oc.PathControl | None = None
    """A private copy of the ``oc.PathControl`` (safe after ``ss.clear()`` or a re-solve)."""
    stats: dict = field(default_factory=dict)
    trajectory: Trajectory | None = None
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


def trajectory_summary(trajectory: Trajectory) -> dict[str, Any]:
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
    """``value`` with numpy arrays, scalars and tuples as JSON's lists and numbers, and
    non-finite floats as None (JSON has no NaN or infinity)."""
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
