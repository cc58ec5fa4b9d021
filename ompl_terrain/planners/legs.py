"""Windows along a coarse route: where the fine search of an out-of-core plan reads the map.

A map window is a rectangle, so a dense fine map over the bounding box of a long diagonal
route would be the whole region. :func:`route_window` is the box of a stretch of the route,
padded by ``pad_m`` on each side (the fine search's room to leave the coarse line: the
corridor's half width, the body and the wheel contacts), clipped to the mosaic. When the
whole route's window is too big, the route is planned leg by leg (receding horizon,
:mod:`ompl_terrain.run.mosaic_plan`): a leg starts where the last one's committed part ended,
aims at the route ``commit_m + lookahead_m`` further on (so the path near the commit point
is not bent toward a goal there), and commits up to ``commit_m``; its window covers that
stretch of the route.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

Bounds = tuple[float, float, float, float]
"""``(xmin, ymin, xmax, ymax)`` (m, the mosaic's CRS)."""


def window_cells(bounds: Bounds, resolution_m: float) -> int:
    """Cells of a window (whole cells, rounded up on each axis)."""
    xmin, ymin, xmax, ymax = bounds
    return math.ceil((xmax - xmin) / resolution_m - 1e-9) * \
        math.ceil((ymax - ymin) / resolution_m - 1e-9)


def padded_box(points_xy: np.ndarray, pad_m: float, clip: Bounds,
               resolution_m: float) -> Bounds:
    """The bounding box of ``points_xy`` widened by ``pad_m``, snapped outward to the
    mosaic's cells (its lattice starts at ``clip``'s corner) and clipped to ``clip``."""
    pts = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    x0, y0 = clip[0], clip[1]

    def down(v: float, origin: float) -> float:
        return origin + math.floor((v - origin) / resolution_m) * resolution_m

    def up(v: float, origin: float) -> float:
        return origin + math.ceil((v - origin) / resolution_m) * resolution_m

    return (max(down(float(pts[:, 0].min()) - pad_m, x0), clip[0]),
            max(down(float(pts[:, 1].min()) - pad_m, y0), clip[1]),
            min(up(float(pts[:, 0].max()) + pad_m, x0), clip[2]),
            min(up(float(pts[:, 1].max()) + pad_m, y0), clip[3]))


def point_at(route_xy: np.ndarray, s_m: np.ndarray, at_m: float) -> np.ndarray:
    """The point ``at_m`` along the route (clamped to its ends), interpolated linearly."""
    at = min(max(at_m, 0.0), float(s_m[-1]))
    return np.array([np.interp(at, s_m, route_xy[:, 0]), np.interp(at, s_m, route_xy[:, 1])])


def stretch(route_xy: np.ndarray, s_m: np.ndarray, from_m: float, to_m: float) -> np.ndarray:
    """The route's points from ``from_m`` to ``to_m`` along it, ends interpolated."""
    inside = (s_m > from_m) & (s_m < to_m)
    return np.vstack([point_at(route_xy, s_m, from_m), route_xy[inside],
                      point_at(route_xy, s_m, to_m)])


def project(route_xy: np.ndarray, s_m: np.ndarray, xy: np.ndarray, near_m: float,
            within_m: float) -> np.ndarray:
    """Distance along the route (m) of the route point nearest each of ``xy (k, 2)``,
    searched among the route's points within ``within_m`` of ``near_m`` along it (a
    route may pass near itself; the leg's stretch is the one meant)."""
    sel = np.flatnonzero(np.abs(s_m - near_m) <= within_m)
    if sel.size == 0:
        sel = np.arange(len(s_m))
    pts = route_xy[sel]
    d = np.hypot(xy[:, None, 0] - pts[None, :, 0], xy[:, None, 1] - pts[None, :, 1])
    return s_m[sel][np.argmin(d, axis=1)]


@dataclass(frozen=True)
class LegPlan:
    """Where one leg's fine search reads the map and aims."""

    from_m: float
    """Where along the route the leg starts (m)."""
    commit_m: float
    """Where along the route the leg's committed part ends (m; the route's end for the
    last leg)."""
    goal_xy: tuple[float, float]
    """The leg's goal (m, CRS): the route ``lookahead`` beyond ``commit_m``, or the goal."""
    window: Bounds
    last: bool
    """The leg reaches the plan's goal."""


def leg_plan(route_xy: np.ndarray, s_m: np.ndarray, start_xy: tuple[float, float],
             from_m: float, commit_m: float, lookahead_m: float, pad_m: float,
             clip: Bounds, resolution_m: float) -> LegPlan:
    """The leg from ``start_xy`` (at ``from_m`` along the route) that commits up to
    ``from_m + commit_m`` and aims ``lookahead_m`` beyond; the last leg when that reaches
    the route's end."""
    total = float(s_m[-1])
    end_m = from_m + commit_m + lookahead_m
    last = end_m >= total
    to_m = total if last else end_m
    pts = np.vstack([stretch(route_xy, s_m, from_m, to_m), np.array(start_xy)[None, :]])
    goal = route_xy[-1] if last else point_at(route_xy, s_m, to_m)
    return LegPlan(from_m, total if last else from_m + commit_m,
                   (float(goal[0]), float(goal[1])),
                   padded_box(pts, pad_m, clip, resolution_m), last)
