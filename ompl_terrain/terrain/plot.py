"""Terrain and path figures (matplotlib, headless-safe).

Everything draws on :class:`matplotlib.figure.Figure` objects created directly (no
``pyplot``), so nothing touches pyplot's global state or needs a display. Maps are drawn in
**local metres** with the origin at the lower-left corner (``extent=[0, width, 0, height]``,
``origin='lower'``, matching the south-up grids of :class:`TerrainMap`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.colors import LightSource, ListedColormap, Normalize
from matplotlib.figure import Figure

from ompl_terrain.errors import OmplTerrainError
from ompl_terrain.terrain.map import TerrainMap

_OBSTACLE_CMAP = ListedColormap([(0.85, 0.1, 0.1, 0.0), (0.85, 0.1, 0.1, 0.6)])


def hillshade(elevation_m: np.ndarray, resolution_m: float, azimuth_deg: float = 315.0,
              altitude_deg: float = 45.0) -> np.ndarray:
    """Hillshade intensity in [0, 1] of a south-up elevation grid (same shape).

    ``azimuth_deg`` is the light's compass direction (clockwise from north; 315 = NW),
    ``altitude_deg`` its angle above the horizon; the light direction comes from
    ``matplotlib.colors.LightSource``. The intensity is the cosine between the surface
    normal (central differences) and the light, clipped at 0 and *not* stretched to the
    grid's range (``LightSource.hillshade`` stretches, which makes a 1 m mound look like a
    crater): a flat cell is ``sin(altitude)``, equal slopes give equal shades on any map.
    """
    z = np.asarray(elevation_m, dtype=np.float64)
    if z.ndim != 2 or min(z.shape) < 2:
        raise OmplTerrainError(f"hillshade: elevation must be a 2-D grid of at least 2x2 "
                               f"cells, got shape {z.shape}")
    if not (math.isfinite(resolution_m) and resolution_m > 0):
        raise OmplTerrainError(f"hillshade: resolution_m must be > 0, got {resolution_m}")
    light = LightSource(azdeg=azimuth_deg, altdeg=altitude_deg).direction  # (east, north, up)
    dz_dy, dz_dx = np.gradient(z, resolution_m)  # rows run north (south-up grid)
    norm = np.sqrt(dz_dx * dz_dx + dz_dy * dz_dy + 1.0)
    shade = (-dz_dx * light[0] - dz_dy * light[1] + light[2]) / norm
    return np.ascontiguousarray(np.clip(shade, 0.0, 1.0))


def _new_axes(figsize: tuple[float, float] = (7.0, 6.0)) -> Axes:
    fig = Figure(figsize=figsize, dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    return fig.add_subplot()


def plot_terrain(terrain: TerrainMap, ax: Axes | None = None, *, show_obstacles: bool = True,
                 colorbar: bool = True) -> Axes:
    """Draw ``terrain``: elevation tint over a hillshade, obstacles in red, invalid cells grey.

    Axes are local metres, origin at the lower-left corner. A new figure is made when ``ax``
    is None (reach it with ``ax.figure``).
    """
    if ax is None:
        ax = _new_axes()
    z = terrain.elevation_m
    extent = (0.0, terrain.width_m, 0.0, terrain.height_m)
    shade = hillshade(z, terrain.resolution_m)
    ax.imshow(shade, cmap="gray", origin="lower", extent=extent, vmin=0.0, vmax=1.0,
              interpolation="nearest")
    zv = z[terrain.valid]
    lo, hi = float(zv.min()), float(zv.max())
    if hi - lo < 1e-9:
        lo, hi = lo - 1.0, hi + 1.0
    im = ax.imshow(z, cmap="terrain", origin="lower", extent=extent, alpha=0.45,
                   norm=Normalize(lo, hi), interpolation="nearest")
    if colorbar and ax.figure is not None:
        ax.figure.colorbar(im, ax=ax, label="elevation (m)", shrink=0.8)
    if not terrain.valid.all():
        ax.imshow(np.where(terrain.valid, np.nan, 1.0), cmap="Greys", origin="lower",
                  extent=extent, vmin=0.0, vmax=2.0, interpolation="nearest")
    if show_obstacles and terrain.obstacle.any():
        ax.imshow(terrain.obstacle.astype(np.uint8), cmap=_OBSTACLE_CMAP, origin="lower",
                  extent=extent, vmin=0, vmax=1, interpolation="nearest")
    ax.set_xlim(0.0, terrain.width_m)
    ax.set_ylim(0.0, terrain.height_m)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.set_title(terrain.name)
    return ax


def plot_paths(terrain: TerrainMap, paths: Sequence[dict[str, Any]] = (),
               start: Sequence[float] | None = None, goal: Sequence[float] | None = None,
               expanded_xy: np.ndarray | None = None, path: str | os.PathLike[str] | None = None,
               title: str | None = None) -> Figure:
    """A figure of ``terrain`` with paths, start/goal and expanded states.

    Each entry of ``paths`` is a dict with ``x``, ``y`` (arrays, local m), optional
    ``label`` and optional ``speed`` (array, m/s, same length): paths with a speed are
    coloured by it (one shared colourbar), others drawn as plain lines (``style``, ``lw``,
    ``color`` and ``zorder`` optional, matplotlib's); optional
    ``outlines`` (a list of ``(n, 2)`` polygons, local m) draws the vehicle's body along it
    and ``closest`` (one polygon, with ``closest_label``) the body where it comes closest to
    an obstacle. ``start`` is
    ``(x, y)`` or ``(x, y, psi)`` (an arrow shows the heading), ``goal`` ``(x, y)``;
    ``expanded_xy`` (N x 2) is drawn as small dots. ``path`` writes a PNG (via
    :func:`save_figure`).
    """
    ax = _new_axes((8.0, 6.5))
    plot_terrain(terrain, ax, colorbar=False)
    fig = ax.figure
    if expanded_xy is not None:
        e = np.asarray(expanded_xy, dtype=np.float64).reshape(-1, 2)
        if e.size:
            ax.plot(e[:, 0], e[:, 1], ",", color="tab:blue", alpha=0.5, label="expanded")
    speeds = [np.asarray(p["speed"], dtype=np.float64) for p in paths
              if p.get("speed") is not None]
    norm = None
    if speeds:
        allv = np.concatenate([s.ravel() for s in speeds])
        allv = allv[np.isfinite(allv)]
        vmax = float(allv.max()) if allv.size else 1.0
        norm = Normalize(0.0, max(vmax, 1e-6))
    lc_last = None
    for k, p in enumerate(paths):
        x = np.asarray(p["x"], dtype=np.float64).ravel()
        y = np.asarray(p["y"], dtype=np.float64).ravel()
        if x.shape != y.shape:
            raise OmplTerrainError(f"plot_paths: paths[{k}] x and y differ in length "
                                   f"({x.size} vs {y.size})")
        label = p.get("label", f"path {k}")
        if p.get("speed") is not None and x.size >= 2:
            v = np.asarray(p["speed"], dtype=np.float64).ravel()
            if v.size != x.size:
                raise OmplTerrainError(f"plot_paths: paths[{k}] speed has {v.size} values for "
                                       f"{x.size} points")
            seg = np.stack([np.column_stack([x[:-1], y[:-1]]),
                            np.column_stack([x[1:], y[1:]])], axis=1)
            lc = LineCollection(seg, cmap="plasma", norm=norm, linewidths=2.5, label=label)
            lc.set_array(0.5 * (v[:-1] + v[1:]))
            ax.add_collection(lc)
            lc_last = lc
        else:
            ax.plot(x, y, p.get("style", "-"), lw=p.get("lw", 2.0), color=p.get("color"),
                    label=label, zorder=p.get("zorder", 3))
        if p.get("outlines"):
            ax.add_collection(PolyCollection(p["outlines"], facecolors="none",
                                             edgecolors="k", linewidths=0.6, alpha=0.7,
                                             label="vehicle body", zorder=4))
        if p.get("closest") is not None:
            ax.add_collection(PolyCollection([p["closest"]], facecolors=(1.0, 0.85, 0.0, 0.5),
                                             edgecolors="darkorange", linewidths=1.2,
                                             label=p.get("closest_label", "closest approach"),
                                             zorder=5))
    if lc_last is not None:
        fig.colorbar(lc_last, ax=ax, label="speed (m/s)", shrink=0.8)
    if start is not None:
        ax.plot(start[0], start[1], "o", ms=9, mfc="lime", mec="k", label="start", zorder=5)
        if len(start) >= 3:
            arrow = 0.04 * max(terrain.width_m, terrain.height_m)
            ax.annotate("", xy=(start[0] + arrow * math.cos(start[2]),
                                start[1] + arrow * math.sin(start[2])),
                        xytext=(start[0], start[1]),
                        arrowprops={"arrowstyle": "->", "color": "k", "lw": 1.5}, zorder=6)
    if goal is not None:
        ax.plot(goal[0], goal[1], "*", ms=14, mfc="gold", mec="k", label="goal", zorder=5)
    if title is not None:
        ax.set_title(title)
    if paths or start is not None or goal is not None or expanded_xy is not None:
        ax.legend(loc="upper right", fontsize=8, framealpha=0.8)
    if path is not None:
        save_figure(fig, path)
    return fig


def save_figure(fig: Figure, path: str | os.PathLike[str], *, dpi: int = 100) -> None:
    """Write ``fig`` to ``path`` (format from the extension, e.g. ``.png``)."""
    if fig.canvas is None or not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    fig.savefig(os.fspath(path), dpi=dpi)
