"""The geometry of a path: its pieces between direction changes, resampled by arc length, and
their headings and curvatures.

A piece is a run of the re-simulated path driven in one direction (``+1`` forward, ``-1`` in
reverse); the pose where the direction changes (a cusp) ends one piece and starts the next,
so smoothing can keep it fixed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ompl_terrain.vehicle.kinematics import curvature_per_m


@dataclass
class Piece:
    """Points of one direction of travel, about ``ds_m`` apart along the ground."""

    xy: np.ndarray
    """``(n, 2)`` local metres."""
    direction: int
    """+1 forward, -1 reverse."""
    yaw_start_rad: float
    """Heading of the vehicle (not of travel) at the first point."""
    yaw_end_rad: float
    """Heading of the vehicle at the last point."""
    kappa_per_m: np.ndarray | None = None
    """Exact curvature of the travelled curve at each point (1/m) when known (the search's
    own steering, for the path as planned); None: estimate it from the points."""

    @property
    def length_m(self) -> float:
        return float(np.hypot(*np.diff(self.xy, axis=0).T).sum())


def split_pieces(x: np.ndarray, y: np.ndarray, yaw: np.ndarray, v: np.ndarray,
                 ds_m: float, steer: np.ndarray | None = None,
                 wheelbase_m: float = 1.5, rear_to_cg_m: float = 0.75) -> list[Piece]:
    """The path's samples ``(x, y, ψ, v)`` (v signed) as pieces of one direction each,
    resampled every ``ds_m`` of arc (the ends kept exactly). Samples at rest are skipped.
    With ``steer`` (the steering that drove into each sample, rad) each piece also gets its
    exact curvature."""
    x, y, yaw, v = (np.asarray(a, float) for a in (x, y, yaw, v))
    kappa_yaw = None
    if steer is not None:
        # Per distinct steering angle (a search path has a handful: its primitives').
        angles, which = np.unique(np.asarray(steer, float), return_inverse=True)
        kappa_yaw = np.array([curvature_per_m(wheelbase_m, rear_to_cg_m, float(d))
                              for d in angles])[which.ravel()]
    # The direction of each step: the sign of the speed it ends with, or of the motion along
    # the heading when that speed is zero (a brake to rest).
    step = np.hypot(np.diff(x), np.diff(y))
    along = np.cos(yaw[:-1]) * np.diff(x) + np.sin(yaw[:-1]) * np.diff(y)
    sign = np.where(v[1:] != 0.0, np.sign(v[1:]), np.sign(along))
    moving = step > 1e-9
    pieces: list[Piece] = []
    k = 0
    n = len(step)
    while k < n:
        if not moving[k]:
            k += 1
            continue
        d = int(sign[k]) or 1
        j = k
        while j + 1 < n and (not moving[j + 1] or int(sign[j + 1]) in (0, d)):
            j += 1
        idx = np.arange(k, j + 2)
        pieces.append(_resampled(x[idx], y[idx], d, float(yaw[k]), float(yaw[j + 1]), ds_m,
                                 None if kappa_yaw is None else kappa_yaw[idx] * d))
        k = j + 1
    return pieces


def _resampled(x: np.ndarray, y: np.ndarray, direction: int, yaw0: float, yaw1: float,
               ds_m: float, kappa: np.ndarray | None) -> Piece:
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    keep = np.concatenate([[True], np.diff(s) > 1e-9])
    s, x, y = s[keep], x[keep], y[keep]
    n = max(2, int(math.ceil(s[-1] / ds_m)) + 1)
    si = np.linspace(0.0, s[-1], n)
    k = None
    if kappa is not None:
        # The steering of the step a point lies on: that of the first sample at or past it.
        kappa = kappa[keep]
        k = kappa[np.clip(np.searchsorted(s, si, side="left"), 1, len(s) - 1)]
    return Piece(np.column_stack([np.interp(si, s, x), np.interp(si, s, y)]), direction, yaw0,
                 yaw1, k)


def headings(xy: np.ndarray, direction: int) -> np.ndarray:
    """The vehicle's heading (rad) at each point: the direction of travel, turned by π in
    reverse (central differences, one-sided at the ends)."""
    d = np.gradient(xy, axis=0)
    travel = np.arctan2(d[:, 1], d[:, 0])
    return travel if direction > 0 else np.arctan2(-d[:, 1], -d[:, 0])


def piece_headings(piece: Piece) -> np.ndarray:
    """The vehicle's heading (rad) at each of the piece's points: :func:`headings`, and at
    its two ends the piece's own (the plan's, or a shortcut curve's), which one-sided
    differences miss by half a step's turn (3° on a 2.4 m arc)."""
    yaw = headings(piece.xy, piece.direction)
    yaw[0], yaw[-1] = piece.yaw_start_rad, piece.yaw_end_rad
    return yaw


def piece_curvatures(piece: Piece) -> np.ndarray:
    """The travelled curve's curvature (1/m) at each of the piece's points: its own when it
    has one (the search's steering, a shortcut curve's arcs), else :func:`curvatures`."""
    return piece.kappa_per_m if piece.kappa_per_m is not None else curvatures(piece.xy)


def curvatures(xy: np.ndarray, span: int = 2) -> np.ndarray:
    """Signed curvature (1/m) of the travelled curve at each point: the circle through the
    points ``span`` before and after it (Menger curvature; ``span`` points of 0.25 m average
    over a metre, as the steering does, instead of reading each polyline corner as a kink).
    The vehicle's yaw rate per metre driven is ``direction`` times this. The ends repeat
    their neighbours' value."""
    n = len(xy)
    out = np.zeros(n)
    if n < 3:
        return out
    w = max(1, min(span, (n - 1) // 2))
    a, b, c = xy[:-2 * w], xy[w:n - w], xy[2 * w:]
    ab, bc, ca = b - a, c - b, a - c
    cross = ab[:, 0] * bc[:, 1] - ab[:, 1] * bc[:, 0]
    denom = np.hypot(*ab.T) * np.hypot(*bc.T) * np.hypot(*ca.T)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(denom > 1e-12, 2.0 * cross / denom, 0.0)
    out[w:n - w] = k
    out[:w] = k[0]
    out[n - w:] = k[-1]
    return out


@njit(cache=True)
def steering_for_curvature(wheelbase_m: float, rear_to_cg_m: float, kappa: float) -> float:
    """The steering angle (rad) whose bicycle curvature at the centre of gravity is ``kappa``
    (1/m), the inverse of :func:`~ompl_terrain.vehicle.kinematics.curvature_per_m`; beyond
    the largest curvature the geometry allows (1/l_r) it saturates at ±π/2."""
    if kappa == 0.0:
        return 0.0
    r_n = 1.0 / abs(kappa)
    if r_n <= rear_to_cg_m:
        return math.copysign(math.pi / 2.0, kappa)
    r_b = math.sqrt(r_n * r_n - rear_to_cg_m * rear_to_cg_m)
    return math.copysign(math.atan(wheelbase_m / r_b), kappa)


def max_curvature_per_m(wheelbase_m: float, rear_to_cg_m: float, max_steering_rad: float
                        ) -> float:
    """The tightest curvature (1/m) the steering allows."""
    return abs(curvature_per_m(wheelbase_m, rear_to_cg_m, max_steering_rad))
