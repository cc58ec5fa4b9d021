"""Figures of plan results: paths over the hillshade, and speed/elevation profiles.

Both figures show reversing the same way: stretches where the signed speed ``v`` is negative
(a band of :data:`~ompl_terrain.outputs.plot.REVERSE_COLOUR`) and the direction changes
(cusps, :func:`direction_changes`).
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ompl_terrain.errors import ProblemError
from ompl_terrain.outputs.plot import REVERSE_COLOUR, PathDrawing, plot_paths, save_figure
from ompl_terrain.run.result import PlanResult
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle.footprint import body_polygon_m
from ompl_terrain.vehicle.params import VehicleParams


def distance_along_m(result: PlanResult) -> np.ndarray:
    """Cumulative horizontal distance (m) along a result's path."""
    d = np.hypot(np.diff(result.x), np.diff(result.y))
    return np.concatenate([[0.0], np.cumsum(d)])


def direction_changes(v: np.ndarray) -> np.ndarray:
    """Vertex indices of the direction changes (cusps) of a path with signed speed ``v``
    (m/s, per vertex, < 0 reversing): one per change of sign, zeros ignored (a stop that
    drives on the same way is no cusp). Each is the vertex of least ``|v|`` from the last
    vertex moving the old way to the first moving the new way, i.e. where the vehicle stops
    (a path re-timed to rest at the cusp holds a 0 there)."""
    v = np.asarray(v, dtype=np.float64).ravel()
    moving = np.flatnonzero(np.isfinite(v) & (v != 0.0))
    signs = np.sign(v[moving])
    change = np.flatnonzero(signs[1:] != signs[:-1])
    # one loop turn per cusp (a handful), not per vertex; both ends are finite, so nanargmin
    # always has a number to pick (an unknown speed is no stop)
    return np.array([a + int(np.nanargmin(np.abs(v[a:b + 1])))
                     for a, b in zip(moving[change], moving[change + 1], strict=True)],
                    dtype=np.intp)


def reverse_segments(v: np.ndarray) -> np.ndarray:
    """One bool per segment ``k -> k+1`` of a path with signed speed ``v`` (m/s, per vertex):
    true where it is driven in reverse, i.e. the mean of its ends' speeds is < 0 (the
    segment ending at a cusp's stop keeps the direction it arrived in)."""
    v = np.asarray(v, dtype=np.float64).ravel()
    return 0.5 * (v[:-1] + v[1:]) < 0.0


def _signed_speed(result: PlanResult) -> np.ndarray | None:
    """``result.v`` (m/s) when it gives one speed per path vertex, else None."""
    if result.v is None or result.x is None or len(result.v) != len(result.x):
        return None
    return np.asarray(result.v, dtype=np.float64)


def body_outlines(vehicle: VehicleParams, result: PlanResult, spacing_m: float
                  ) -> list[np.ndarray]:
    """The body's outline (``(n, 2)``, local m) every ``spacing_m`` of travel along a
    result's path, the last pose included."""
    s = distance_along_m(result)
    marks = np.arange(0.0, s[-1], spacing_m)
    rows = np.unique(np.append(np.searchsorted(s, marks), len(s) - 1))
    return [outline_at(vehicle, result.x[k], result.y[k], result.yaw[k]) for k in rows]


def outline_at(vehicle: VehicleParams, x: float, y: float, yaw: float) -> np.ndarray:
    """The body polygon (``(n, 2)``, local m) at a pose."""
    poly = body_polygon_m(vehicle)
    c, s = np.cos(yaw), np.sin(yaw)
    return np.column_stack([x + c * poly[:, 0] - s * poly[:, 1],
                            y + s * poly[:, 0] + c * poly[:, 1]])


def path_figure(terrain: TerrainMap, results: Sequence[PlanResult], *,
                start: Sequence[float], goal: Sequence[float],
                expanded_xy: np.ndarray | None = None, title: str | None = None,
                colour_by_speed: bool = True, path: str | os.PathLike[str] | None = None,
                labels: Sequence[str] | None = None,
                vehicle: VehicleParams | None = None) -> Figure:
    """Hillshade, obstacles, start, goal and every result's path (coloured by speed when
    there is one path), plus the expanded nodes when given, with the elevation colour bar.
    Reverse stretches (signed speed ``v`` < 0) lie on a band of
    :data:`~ompl_terrain.outputs.plot.REVERSE_COLOUR` and direction changes are marked
    (:func:`direction_changes`); both get a legend entry only when some path reverses.
    Ticks read map coordinates when the map has a CRS. ``labels`` (one per result)
    replace the default legend entries ``"planner (status)"``. With ``vehicle`` and one
    path, the body's outline is drawn at regular intervals (about 30 along the path, at
    least 2 m apart) and, filled, where it comes closest to an obstacle."""
    if labels is not None and len(labels) != len(results):
        raise ValueError(f"{len(labels)} labels for {len(results)} results")
    paths: list[PathDrawing] = []
    for k, r in enumerate(results):
        if r.x is None:
            continue
        label = labels[k] if labels is not None else f"{r.planner} ({r.status})"
        v = _signed_speed(r)
        entry: PathDrawing = {"x": r.x, "y": r.y, "label": label,
                 "speed": np.abs(v) if v is not None and colour_by_speed and len(results) == 1
                 else None}
        if v is not None and len(v) > 1:
            entry["reverse"] = reverse_segments(v)
            entry["cusps"] = direction_changes(v)
        if vehicle is not None and len(results) == 1 and len(r.x) > 1:
            length = float(distance_along_m(r)[-1])
            entry["outlines"] = body_outlines(vehicle, r, max(length / 30.0, 2.0))
            clear = r.body_clearance_m
            if clear is not None and len(clear) == len(r.x) and np.isfinite(clear).any():
                k_min = int(np.argmin(clear))
                entry["closest"] = outline_at(vehicle, r.x[k_min], r.y[k_min], r.yaw[k_min])
                entry["closest_label"] = f"closest approach, {clear[k_min]:.2f} m"
        paths.append(entry)
        traj = r.trajectory
        if traj is not None and len(results) == 1 and len(traj.x) > 1:
            paths.append({"x": traj.x, "y": traj.y, "label": "smoothed trajectory",
                          "style": "--", "lw": 1.2, "color": "white", "zorder": 6})
    return plot_paths(terrain, paths, start=start, goal=goal, expanded_xy=expanded_xy,
                      title=title, path=path, elevation_colorbar=True)


def profile_figure(result: PlanResult, *, title: str | None = None,
                   path: str | os.PathLike[str] | None = None) -> Figure:
    """Three panels against distance along the path (m): signed speed (m/s, < 0 reversing,
    reverse stretches filled in :data:`~ompl_terrain.outputs.plot.REVERSE_COLOUR` down to a
    zero line) with the arc's speed cap, shaded by the limit that bounds the speed (drive
    torque, traction, speed cap, side force, braking) when the result carries envelope
    margins; elevation (m); the slope along travel (deg, uphill > 0 in the direction of
    motion, whichever gear): the body's pitch and roll from the margins, or without them the
    path's grade ``atan(dz/ds)``. Direction changes are vertical lines on every panel."""
    if result.x is None or len(result.x) < 2:
        raise ProblemError(f"profile_figure needs a result with a path; this {result.planner} "
                           f"result has none (status {result.status}: {result.reason})")
    rows = result.margins if result.margins is not None and len(result.margins) else None
    fig = Figure(figsize=(10.0, 7.5))
    ax = fig.add_subplot(3, 1, 1)
    s = distance_along_m(result)
    cusps = direction_changes(result.v)
    _speed_panel(ax, result, s, rows)
    ax.set_title(title or f"{result.planner}: speed, elevation and attitude")
    ax2 = fig.add_subplot(3, 1, 2, sharex=ax)
    ax2.plot(s, result.z, color="tab:green", label="elevation")
    ax2.set_ylabel("elevation (m)", color="tab:green")
    ax3 = fig.add_subplot(3, 1, 3, sharex=ax)
    _slope_panel(ax3, result, s, rows)
    ax3.set_xlabel("distance along path (m)")
    for k, a in enumerate((ax, ax2, ax3)):
        if cusps.size:  # one LineCollection per panel, whatever the number of cusps
            a.vlines(s[cusps], 0.0, 1.0, transform=a.get_xaxis_transform(), colors="k",
                     linestyles=":", lw=1.2, label="direction change" if k == 0 else None)
        a.grid(alpha=0.3)
    _legends_beside(fig, (ax, ax3))
    if path is not None:
        save_figure(fig, path)
    return fig


def _legends_beside(fig: Figure, axes: Sequence[Axes]) -> None:
    """Legends to the right of the panels, not on them (inside they hid the speed cap and
    the path's ends), with the right margin set from the widest one: measured, not left to
    a layout engine, which would double the figure's time."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    legends = [a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7,
                        borderaxespad=0.0) for a in axes]
    renderer = canvas.get_renderer()
    width_in = max(leg.get_window_extent(renderer).width for leg in legends) / fig.dpi
    fig_w = float(fig.get_size_inches()[0])
    # 0.8 in for the y tick and axis labels; 0.25 in for the 1 % gap before the legends and
    # a margin after them
    fig.subplots_adjust(left=0.8 / fig_w, right=1.0 - (width_in + 0.25) / fig_w,
                        top=0.95, bottom=0.08, hspace=0.25)


def _speed_panel(ax: Axes, result: PlanResult, s: np.ndarray, rows: np.ndarray | None
                 ) -> None:
    """Signed speed (m/s) against distance ``s`` (m), the reverse fill, the zero line, the
    arc's speed cap and limit shading (with margins ``rows``) and the smoothed trajectory's
    profile (when the result has one)."""
    from ompl_terrain.vehicle import margins as mg
    from ompl_terrain.vehicle.envelope import LIMIT_NAMES

    v = np.asarray(result.v, dtype=np.float64)
    ax.plot(s, v, color="tab:red", label="speed (signed: < 0 reversing)")
    if (v < 0).any():
        ax.fill_between(s, v, 0.0, where=v < 0, interpolate=True, color=REVERSE_COLOUR,
                        alpha=0.5, lw=0, label="reverse")
    if rows is not None:
        cap = rows[:, mg.M_SPEED_CAP] * np.sign(np.where(v == 0, 1.0, v))
        ax.plot(s, cap, color="0.4", lw=0.8, ls="--", label="speed cap on the arc")
        colours = ("none", "tab:orange", "tab:blue", "tab:purple", "tab:gray")
        codes = rows[:, mg.M_LIMIT].astype(int)
        for k, name in enumerate(LIMIT_NAMES):
            if k == 0 or not (codes == k).any():
                continue
            ax.fill_between(s, 0, 1, where=codes == k, transform=ax.get_xaxis_transform(),
                            color=colours[k], alpha=0.15, lw=0, label=f"bound by {name}")
    traj = result.trajectory
    if traj is not None and len(traj.x) > 1:
        from ompl_terrain.trajectory.speed_profile import PLANNED_LATERAL_SHARE

        s_traj = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(traj.x), np.diff(traj.y)))])
        ax.plot(s_traj, traj.v, color="tab:blue", lw=1.0,
                label=f"trajectory (arc caps at {PLANNED_LATERAL_SHARE:.0%} of the lateral "
                      f"limit)")
    # black, over the fills: the line the speed crosses where the vehicle changes direction
    ax.axhline(0.0, color="k", lw=0.9)
    ax.set_ylabel("speed (m/s, < 0 reverse)")


def _slope_panel(ax: Axes, result: PlanResult, s: np.ndarray, rows: np.ndarray | None
                 ) -> None:
    """The slope along travel (deg, uphill > 0): the body's pitch along travel and its roll
    from the margins ``rows``, or the path's grade from its elevation without them."""
    from ompl_terrain.vehicle import margins as mg

    if rows is not None:
        ax.plot(s, rows[:, mg.M_PITCH_DEG], color="tab:brown",
                label="pitch along travel (uphill > 0)")
        ax.plot(s, rows[:, mg.M_ROLL_DEG], color="tab:cyan", label="roll (left side up > 0)")
    else:
        ax.plot(0.5 * (s[:-1] + s[1:]), path_grade_deg(result), color="tab:brown",
                label="slope along travel from the path's elevation (uphill > 0)")
    ax.axhline(0.0, color="0.5", lw=0.5)
    ax.set_ylabel("deg")


def path_grade_deg(result: PlanResult) -> np.ndarray:
    """The grade of each segment ``k -> k+1`` along the direction of motion (deg,
    ``atan(dz/ds)``, uphill > 0 whether driven forward or in reverse); NaN on a segment of
    no horizontal length (a turn on the spot, a cusp's repeated vertex)."""
    ds = np.diff(distance_along_m(result))
    dz = np.diff(np.asarray(result.z, dtype=np.float64))
    grade = np.divide(dz, ds, out=np.full(ds.shape, np.nan), where=ds > 1e-9)
    return np.degrees(np.arctan(grade))
