"""What :func:`~ompl_terrain.trajectory.build.build_trajectory` returns: the timed poses of a
trajectory, its pieces (one direction of travel each) and the closed-loop check's report."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ompl_terrain.trajectory.speed_profile import PLANNED_GRIP_SHARE
from ompl_terrain.trajectory.tracking import TrackingReport


@dataclass
class TrajectoryPiece:
    """One direction of travel of the trajectory, with its speed profile."""

    xy: np.ndarray
    s_m: np.ndarray
    direction: int
    kappa_per_m: np.ndarray
    """Curvature of the travelled curve (1/m)."""
    yaw_rad: np.ndarray
    speed_m_s: np.ndarray
    accel_m_s2: np.ndarray
    time_s: np.ndarray
    tan_pitch: np.ndarray
    cap_m_s: np.ndarray
    limited_by: np.ndarray
    smoothed: bool
    fallback_reason: str
    grip_share: float = PLANNED_GRIP_SHARE
    """The share of the slope's grip its arcs' caps were planned at
    (:data:`.speed_profile.PLANNED_GRIP_SHARE`, or 1 when the drive stalled at that share:
    :func:`.build_trajectory`)."""
    smoothing_length_m: float = 0.0
    """The length its curvature was averaged over (m: the smoother's accepted weight,
    λ = (length / spacing)⁴, at most the :data:`.build.SMOOTHING_LENGTHS_M` entry it was asked for;
    0 when it keeps the search's geometry)."""


@dataclass
class Trajectory:
    """Timed poses along the smoothed path, and what the closed-loop check found."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    yaw: np.ndarray
    kappa: np.ndarray
    """Curvature of the vehicle's yaw per metre driven forward (1/m; the steering's sign)."""
    v: np.ndarray
    """Signed speed (m/s; negative in reverse)."""
    a: np.ndarray
    """Signed acceleration along the heading (m/s²)."""
    cap_m_s: np.ndarray
    """The speed caps at each point (the direction's, the ground's and the arc's: within
    :data:`.speed_profile.PLANNED_LATERAL_SHARE` of the side-force limit and
    ``grip_share`` of the grip the slope leaves the turn)."""
    limited_by: list[str]
    """What bounds the speed at each point (one of :data:`.speed_profile.LIMITS`)."""
    pieces: list[TrajectoryPiece] = field(repr=False)
    tracking: TrackingReport | None
    feasible: bool
    reason: str
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def travel_time_s(self) -> float:
        return float(self.t[-1]) if len(self.t) else float("nan")

    @property
    def passed(self) -> bool:
        """Whether the trajectory is executable: a feasible profile, and the closed-loop
        drive reached the goal with no collision or envelope breach."""
        return self.feasible and self.tracking is not None and self.tracking.reached_goal

    def as_array(self) -> np.ndarray:
        """``(n, 8)``: t, x, y, z, ψ, κ, v, a."""
        return np.column_stack([self.t, self.x, self.y, self.z, self.yaw, self.kappa, self.v,
                                self.a])
