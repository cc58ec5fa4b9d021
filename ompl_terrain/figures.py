"""Figures of plan results: paths over the hillshade, and speed/elevation profiles."""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from ompl_terrain.result import PlanResult
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.terrain.plot import plot_paths, save_figure
from ompl_terrain.vehicle.footprint import body_polygon_m
from ompl_terrain.vehicle.params import VehicleParams


def distance_along_m(result: PlanResult) -> np.ndarray:
    """Cumulative horizontal distance (m) along a result's path."""
    d = np.hypot(np.diff(result.x), np.diff(result.y))
    return np.concatenate([[0.0], np.cumsum(d)])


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
    there is one path), plus the expanded nodes when given. ``labels`` (one per result)
    replace the default legend entries ``"planner (status)"``. With ``vehicle`` and one
    path, the body's outline is drawn at regular intervals (about 30 along the path, at
    least 2 m apart) and, filled, where it comes closest to an obstacle."""
    if labels is not None and len(labels) != len(results):
        raise ValueError(f"{len(labels)} labels for {len(results)} results")
    paths = []
    for k, r in enumerate(results):
        if r.x is None:
            continue
        label = labels[k] if labels is not None else f"{r.planner} ({r.status})"
        entry = {"x": r.x, "y": r.y, "label": label,
                 "speed": np.abs(r.v) if colour_by_speed and len(results) == 1 else None}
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
                      title=title, path=path)


def profile_figure(result: PlanResult, *, title: str | None = None,
                   path: str | os.PathLike[str] | None = None) -> Figure:
    """Against distance along the path: signed speed with the arc's speed cap, shaded by the
    limit that bounds the speed (drive torque, traction, speed cap, side force, braking);
    elevation; body pitch along travel and roll (the last two panels when the result carries
    envelope margins)."""
    from ompl_terrain.vehicle import margins as mg
    from ompl_terrain.vehicle.envelope import LIMIT_NAMES

    rows = result.margins if result.margins is not None and len(result.margins) else None
    fig = Figure(figsize=(8.0, 7.5 if rows is not None else 4.5))
    n_axes = 3 if rows is not None else 1
    ax = fig.add_subplot(n_axes, 1, 1)
    s = distance_along_m(result)
    ax.plot(s, result.v, color="tab:red", label="speed (signed: < 0 reversing)")
    if rows is not None:
        cap = rows[:, mg.M_SPEED_CAP] * np.sign(np.where(result.v == 0, 1.0, result.v))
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
        s_traj = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(traj.x), np.diff(traj.y)))])
        ax.plot(s_traj, traj.v, color="tab:blue", lw=1.0,
                label="trajectory: time-optimal profile on the smoothed path")
    ax.axhline(0.0, color="0.5", lw=0.5)
    ax.set_ylabel("speed (m/s)")
    ax.set_title(title or f"{result.planner}: speed, elevation and attitude")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=7)
    ax2 = ax.twinx() if rows is None else fig.add_subplot(n_axes, 1, 2, sharex=ax)
    ax2.plot(s, result.z, color="tab:green", label="elevation")
    ax2.set_ylabel("elevation (m)", color="tab:green")
    if rows is not None:
        ax2.grid(alpha=0.3)
        ax3 = fig.add_subplot(n_axes, 1, 3, sharex=ax)
        ax3.plot(s, rows[:, mg.M_PITCH_DEG], color="tab:brown", label="pitch along travel")
        ax3.plot(s, rows[:, mg.M_ROLL_DEG], color="tab:cyan", label="roll")
        ax3.set_ylabel("deg")
        ax3.grid(alpha=0.3)
        ax3.legend(loc="upper right", fontsize=7)
        ax3.set_xlabel("distance along path (m)")
    else:
        ax.set_xlabel("distance along path (m)")
    if path is not None:
        save_figure(fig, path)
    return fig
