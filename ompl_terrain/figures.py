"""Figures of plan results: paths over the hillshade, and speed/elevation profiles."""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from ompl_terrain.result import PlanResult
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.terrain.plot import plot_paths, save_figure


def distance_along_m(result: PlanResult) -> np.ndarray:
    """Cumulative horizontal distance (m) along a result's path."""
    d = np.hypot(np.diff(result.x), np.diff(result.y))
    return np.concatenate([[0.0], np.cumsum(d)])


def path_figure(terrain: TerrainMap, results: Sequence[PlanResult], *,
                start: Sequence[float], goal: Sequence[float],
                expanded_xy: np.ndarray | None = None, title: str | None = None,
                colour_by_speed: bool = True, path: str | os.PathLike[str] | None = None,
                labels: Sequence[str] | None = None) -> Figure:
    """Hillshade, obstacles, start, goal and every result's path (coloured by speed when
    there is one path), plus the expanded nodes when given. ``labels`` (one per result)
    replace the default legend entries ``"planner (status)"``."""
    if labels is not None and len(labels) != len(results):
        raise ValueError(f"{len(labels)} labels for {len(results)} results")
    paths = []
    for k, r in enumerate(results):
        if r.x is None:
            continue
        label = labels[k] if labels is not None else f"{r.planner} ({r.status})"
        paths.append({"x": r.x, "y": r.y, "label": label,
                      "speed": np.abs(r.v) if colour_by_speed and len(results) == 1 else None})
    return plot_paths(terrain, paths, start=start, goal=goal, expanded_xy=expanded_xy,
                      title=title, path=path)


def profile_figure(result: PlanResult, *, title: str | None = None,
                   path: str | os.PathLike[str] | None = None) -> Figure:
    """Speed and elevation against distance along the path."""
    fig = Figure(figsize=(8.0, 4.5))
    ax = fig.add_subplot(1, 1, 1)
    s = distance_along_m(result)
    ax.plot(s, np.abs(result.v), color="tab:red", label="speed")
    ax.set_xlabel("distance along path (m)")
    ax.set_ylabel("speed (m/s)", color="tab:red")
    ax2 = ax.twinx()
    ax2.plot(s, result.z, color="tab:green", label="elevation")
    ax2.set_ylabel("elevation (m)", color="tab:green")
    ax.set_title(title or f"{result.planner}: speed and elevation")
    ax.grid(alpha=0.3)
    if path is not None:
        save_figure(fig, path)
    return fig
