"""The trajectory of a plan in legs: each leg's own, joined at the rests between them.

A plan in legs (:mod:`ompl_terrain.run.mosaic_plan`) stops at every join, so its trajectory
is its legs' trajectories end to end: each built over its own window from rest to rest
(:func:`~ompl_terrain.trajectory.build.build_trajectory`, smoothed, profiled and tracked
closed loop to the leg's end), shifted into one frame and one clock. It passes when every
leg's passed: the joined tracking report reaches the goal only if every leg's drive reached
its end, and otherwise carries the first failing leg's reason. So a plan in legs gets the
same drivable verdict (:mod:`ompl_terrain.run.drivable`) as a whole-map plan, earned leg by
leg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ompl_terrain.trajectory.tracking import TrackingReport
from ompl_terrain.trajectory.types import Trajectory, TrajectoryPiece
from ompl_terrain.vehicle.status import OK


@dataclass
class LegTrajectory:
    """One leg's trajectory, in the local metres of its window at ``(dx, dy)`` from the
    joined frame's origin (m)."""

    trajectory: Trajectory
    dx: float
    dy: float


def join_trajectories(parts: list[LegTrajectory]) -> Trajectory:
    """The legs' trajectories as one, in the joined frame, each leg's clock after the last's
    (see the module doc)."""
    t0, times = 0.0, []
    for part in parts:
        times.append(t0)
        t0 += part.trajectory.travel_time_s if len(part.trajectory.t) else 0.0
    trajs = [p.trajectory for p in parts]

    def cat(name: str, shift: list[float] | None = None) -> np.ndarray:
        arrays = [np.asarray(getattr(tr, name), dtype=np.float64) + (0.0 if shift is None
                                                                     else shift[k])
                  for k, tr in enumerate(trajs)]
        return np.concatenate(arrays) if arrays else np.empty(0)

    dxs, dys = [p.dx for p in parts], [p.dy for p in parts]
    pieces = [_shifted(piece, p.dx, p.dy, times[k]) for k, p in enumerate(parts)
              for piece in p.trajectory.pieces]
    reports = [tr.tracking for tr in trajs]
    failed = [k for k, tr in enumerate(trajs) if not tr.passed]
    reason = ""
    if failed:
        k = failed[0]
        report = reports[k]
        why = trajs[k].reason or (report.reason if report is not None else "not tracked")
        reason = f"leg {k + 1}: {why or 'trajectory check failed'}"
    stats = {"legs": len(parts), "legs_passed": len(parts) - len(failed)}
    return Trajectory(
        t=cat("t", times), x=cat("x", dxs), y=cat("y", dys), z=cat("z"), yaw=cat("yaw"),
        kappa=cat("kappa"), v=cat("v"), a=cat("a"), cap_m_s=cat("cap_m_s"),
        limited_by=[lim for tr in trajs for lim in tr.limited_by], pieces=pieces,
        tracking=_joined_report(reports, times, dxs, dys),
        feasible=all(tr.feasible for tr in trajs), reason=reason, stats=stats)


def _shifted(piece: TrajectoryPiece, dx: float, dy: float, t0: float) -> TrajectoryPiece:
    return replace(piece, xy=np.asarray(piece.xy) + np.array([dx, dy]),
                   time_s=np.asarray(piece.time_s) + t0)


def _joined_report(reports: list[TrackingReport | None], times: list[float],
                   dxs: list[float], dys: list[float]) -> TrackingReport | None:
    """One report of the legs' drives: reached the goal when every leg reached its end."""
    if not reports or any(r is None for r in reports):
        return None
    done = [r for r in reports if r is not None]
    bad = next((k for k, r in enumerate(done) if not r.reached_goal), None)
    cross = np.concatenate([np.asarray(r.cross_track_m, dtype=np.float64) for r in done])
    last = done[-1]
    return TrackingReport(
        reached_goal=bad is None,
        reason="" if bad is None else f"leg {bad + 1}: {done[bad].reason}",
        arrival_time_s=times[-1] + last.arrival_time_s if bad is None else math.nan,
        max_cross_track_m=max(r.max_cross_track_m for r in done),
        rms_cross_track_m=float(np.sqrt(np.mean(cross ** 2))) if cross.size
        else max(r.rms_cross_track_m for r in done),
        simulator_status=OK if bad is None else done[bad].simulator_status,
        t=np.concatenate([np.asarray(r.t) + times[k] for k, r in enumerate(done)]),
        x=np.concatenate([np.asarray(r.x) + dxs[k] for k, r in enumerate(done)]),
        y=np.concatenate([np.asarray(r.y) + dys[k] for k, r in enumerate(done)]),
        yaw=np.concatenate([np.asarray(r.yaw) for r in done]),
        v=np.concatenate([np.asarray(r.v) for r in done]), cross_track_m=cross)
