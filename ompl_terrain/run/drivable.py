"""Drivable: a run's measure of success for a user who picks a planner from a comparison.

A planner *found* a path when it re-simulated into the goal (:attr:`PlanResult.success`). It
is *drivable* when, besides, its trajectory passed the closed-loop check
(:attr:`~ompl_terrain.trajectory.Trajectory.passed`: a feasible speed profile, and the
tracker reached the goal within the cross-track and envelope limits). ``compare`` and
``bench`` count drivable runs as their success rate and show the found rate beside it, each
over several runs with a 95 % Wilson score interval (:func:`rate_with_interval`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only
    from ompl_terrain.run.result import PlanResult

NOT_CHECKED = "not checked (no trajectory built: smoothing off)"
"""The reason of a found path whose trajectory was not built (``plan(..., smooth=False)``)."""


@dataclass(frozen=True)
class Drivable:
    """One run's verdict: found, drivable, why not, and the two travel times (s)."""

    found: bool
    """The re-simulated path reached the goal region (the planner's success)."""
    drivable: bool | None
    """Found and its trajectory passed the closed-loop check; None when found but not
    checked (no trajectory built)."""
    reason: str
    """"" when drivable; else why not (nothing found, or the trajectory's reason)."""
    path_travel_time_s: float | None
    """The re-simulated path's travel time (s): the plan's time, as the planner's cost."""
    trajectory_travel_time_s: float | None
    """The trajectory's travel time (s), the speed profile the tracker drove."""

    @property
    def success(self) -> bool:
        """What a success rate counts: drivable; a found path whose trajectory was not
        built (smoothing off) counts as found, with ``drivable`` None to say so."""
        return self.found if self.drivable is None else self.drivable

    def as_dict(self) -> dict[str, object]:
        return {"found": self.found, "drivable": self.drivable, "reason": self.reason,
                "path_travel_time_s": self.path_travel_time_s,
                "trajectory_travel_time_s": self.trajectory_travel_time_s}


def drivable_of(result: PlanResult) -> Drivable:
    """The verdict of one :class:`~ompl_terrain.run.result.PlanResult`."""
    found = bool(result.success)
    traj = result.trajectory
    traj_time = None if traj is None else float(traj.travel_time_s)
    if not found:
        return Drivable(False, False, f"not found: {result.reason}", result.resim_travel_time_s,
                        traj_time)
    if traj is None:
        return Drivable(True, None, NOT_CHECKED, result.resim_travel_time_s, None)
    if traj.passed:
        return Drivable(True, True, "", result.resim_travel_time_s, traj_time)
    tracking = traj.tracking
    why = traj.reason or (tracking.reason if tracking is not None else "not tracked")
    return Drivable(True, False, why or "trajectory check failed", result.resim_travel_time_s,
                    traj_time)


@dataclass(frozen=True)
class Rate:
    """``k`` of ``n`` runs, their share and its 95 % Wilson score interval (scipy)."""

    k: int
    n: int
    rate: float | None
    low: float | None
    high: float | None

    def as_dict(self) -> dict[str, object]:
        return {"k": self.k, "n": self.n, "rate": self.rate, "ci95_low": self.low,
                "ci95_high": self.high}

    def text(self) -> str:
        """``"75% [30-95] 3/4"``: the share, the interval (percent) and the counts."""
        if self.rate is None:
            return "-"
        return (f"{self.rate * 100:.0f}% [{self.low * 100:.0f}-{self.high * 100:.0f}] "
                f"{self.k}/{self.n}")


def rate_with_interval(k: int, n: int, confidence: float = 0.95) -> Rate:
    """``k`` successes in ``n`` runs with the Wilson score interval at ``confidence``
    (:func:`scipy.stats.binomtest`'s ``proportion_ci(method="wilson")``; no rate for
    ``n = 0``)."""
    from scipy.stats import binomtest  # (scipy.stats is slow to import: on first use)

    if n <= 0:
        return Rate(k, n, None, None, None)
    ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
    return Rate(k, n, k / n, float(ci.low), float(ci.high))
