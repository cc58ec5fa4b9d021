"""From a planned path to a trajectory a vehicle can follow: smoothing, a speed profile, and a
closed-loop check (issue 15).

:func:`build_trajectory` takes a re-simulated path, splits it at its direction changes
(:mod:`.geometry`), replaces stretches between them by Reeds–Shepp curves where that drops
needless cusps (:mod:`.shortcut`) and detours within a piece by one-way ones where that
drives no slower (:mod:`.detours`), smooths each piece with a checked clearance-weighted
least-squares smoother (:mod:`.smoother`), computes the time-optimal speed along the result
(:mod:`.speed_profile`) and drives it closed loop through the project's propagator
(:mod:`.tracking`); a drive that meets the wheel step limit is built again with the
tracker's margin to it (:mod:`.margin`). The :class:`Trajectory` holds timed poses
``(t, x, y, z, ψ, κ, v, a)`` (v signed: negative in reverse) and the tracking report.
"""

from ompl_terrain.trajectory.build import build_trajectory
from ompl_terrain.trajectory.tracking import TrackingReport
from ompl_terrain.trajectory.types import Trajectory, TrajectoryPiece

__all__ = ["Trajectory", "TrajectoryPiece", "TrackingReport", "build_trajectory"]
