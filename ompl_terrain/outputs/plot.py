"""Terrain and path figures (matplotlib, headless-safe).

Everything draws on :class:`matplotlib.figure.Figure` objects created directly (no
``pyplot``), so nothing touches pyplot's global state or needs a display. Maps are drawn in
**local metres** with the origin at the lower-left corner (``extent=[0, width, 0, height]``,
``origin='lower'``, matching the south-up grids of :class:`TerrainMap`). When the map has a
CRS, only the tick labels change: they read easting and northing (local + the map's origin),
at round map coordinates, so every artist stays in the planners' frame.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Required, TypedDict

import numpy as np
from matplotlib import colormaps, rcParams
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.colors import LightSource, ListedColormap, Normalize
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties
from matplotlib.image import AxesImage
from matplotlib.legend import Legend
from matplotlib.patches import Patch
from matplotlib.ticker import Formatter, MaxNLocator
from numpy.typing import ArrayLike

from ompl_terrain.errors import OmplTerrainError
from ompl_terrain.terrain.map import TerrainMap

_OBSTACLE_RGBA = (0.85, 0.1, 0.1, 0.6)
_OBSTACLE_CMAP = ListedColormap([(0.85, 0.1, 0.1, 0.0), _OBSTACLE_RGBA])
_NODATA_RGBA = colormaps["Greys"](0.5)  # as plot_terrain draws invalid cells (1 of 0..2)
REVERSE_COLOUR = "cyan"
"""Colour marking reverse travel (the band under a path, the fill in speed profiles): outside
the ``plasma`` speed map and the ``terrain`` tint, so it cannot read as a speed or a height."""


class PathDrawing(TypedDict, total=False):
    """One path for :func:`plot_paths` (local metres): its points, and how to draw it."""

    x: Required[ArrayLike]
    y: Required[ArrayLike]
    label: str
    speed: ArrayLike | None
    """m/s per point: colours the path by it (one shared colour bar)."""
    style: str
    lw: float
    color: str | None
    zorder: int
    outlines: list[np.ndarray]
    """``(n, 2)`` body polygons along the path."""
    closest: np.ndarray
    """The body polygon where it comes closest to an obstacle."""
    closest_label: str
    reverse: ArrayLike
    """One bool per segment ``k -> k+1``: driven in reverse."""
    cusps: ArrayLike
    """Vertex indices of the direction changes."""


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


class _OffsetLocator(MaxNLocator):
    """Ticks on an axis drawn in local metres, placed where ``local + offset_m`` is round
    (matplotlib's default steps), so map-coordinate labels read 500010, not 500013.7."""

    def __init__(self, offset_m: float) -> None:
        super().__init__(nbins="auto", steps=[1, 2, 2.5, 5, 10])
        self.offset_m = float(offset_m)

    def tick_values(self, vmin: float, vmax: float) -> np.ndarray:
        """Tick positions (local m) between ``vmin`` and ``vmax`` (local m)."""
        lo, hi = vmin + self.offset_m, vmax + self.offset_m
        n_fit = self._x_labels_that_fit(lo, hi)
        if n_fit is not None:  # recomputed at every call: the axis length changes on layout
            self.set_params(nbins=n_fit)
        return np.asarray(super().tick_values(lo, hi)) - self.offset_m

    def _x_labels_that_fit(self, lo: float, hi: float) -> int | None:
        """How many labels as wide as ``lo``..``hi`` (map m) written out fit side by side on
        the x axis (None on the y axis, where labels stack and the default spacing holds):
        matplotlib's spacing assumes short labels, and six-digit eastings overlapped."""
        axis = self.axis
        if axis is None or axis.axis_name != "x" or axis.axes is None:
            return None
        size_pt = FontProperties(size=rcParams["xtick.labelsize"]).get_size_in_points()
        chars = len(f"{max(abs(lo), abs(hi)):.0f}") + 1  # + a sign or a decimal point
        length_pt = axis.axes.bbox.width * 72.0 / axis.axes.figure.dpi
        # a digit is about 0.64 em in DejaVu Sans; one em between labels
        return max(2, int(length_pt // (0.65 * size_pt * chars + size_pt)))


class _OffsetFormatter(Formatter):
    """Labels a local-metre tick with its map coordinate ``local + offset_m`` (m), with as
    few decimals as the tick spacing needs (no scientific offset text: the full coordinate
    is what a reader compares with a GIS)."""

    def __init__(self, offset_m: float) -> None:
        self.offset_m = float(offset_m)
        self.decimals = 0

    def set_locs(self, locs: Sequence[float]) -> None:
        """Pick the decimals for this set of tick positions (local m)."""
        super().set_locs(locs)
        values = np.asarray(locs, dtype=np.float64) + self.offset_m
        # 1 µm: well above float64 rounding at 10^7 m, well below any tick spacing
        self.decimals = next((d for d in range(7)
                              if np.all(np.abs(np.round(values, d) - values) < 1e-6)), 6)

    def __call__(self, x: float, pos: int | None = None) -> str:
        """The map coordinate (m) of local position ``x`` (m)."""
        return f"{x + self.offset_m:.{self.decimals}f}"


def label_map_axes(ax: Axes, terrain: TerrainMap) -> None:
    """Axis and tick labels of a map drawn in local metres: easting/northing in the map's
    CRS (local + ``origin_x_m``/``origin_y_m``) when it has one, local metres otherwise."""
    if terrain.crs is None:
        ax.set_xlabel("x (m, local)")
        ax.set_ylabel("y (m, local)")
        return
    for axis, offset in ((ax.xaxis, terrain.origin_x_m), (ax.yaxis, terrain.origin_y_m)):
        axis.set_major_locator(_OffsetLocator(offset))
        axis.set_major_formatter(_OffsetFormatter(offset))
    crs = f"EPSG:{terrain.epsg}" if terrain.epsg else "map CRS"
    ax.set_xlabel(f"easting (m, {crs})")
    ax.set_ylabel("northing (m)")


def _new_axes(figsize: tuple[float, float] = (7.0, 6.0), layout: str | None = "constrained"
              ) -> Axes:
    fig = Figure(figsize=figsize, dpi=100, layout=layout)
    FigureCanvasAgg(fig)
    return fig.add_subplot()


def plot_terrain(terrain: TerrainMap, ax: Axes | None = None, *, show_obstacles: bool = True,
                 colorbar: bool = True) -> Axes:
    """Draw ``terrain``: elevation tint over a hillshade, obstacles in red, invalid cells grey.

    Axes are local metres, origin at the lower-left corner; with a CRS the tick labels read
    map coordinates (:func:`label_map_axes`). ``colorbar`` adds the elevation colour bar
    (``"elevation (m)"``). A new figure is made when ``ax`` is None (reach it with
    ``ax.figure``).
    """
    if ax is None:
        ax = _new_axes()
    im = _draw_terrain(ax, terrain, show_obstacles)
    if colorbar and ax.figure is not None:
        ax.figure.colorbar(im, ax=ax, label="elevation (m)", shrink=0.8)
    return ax


def _draw_terrain(ax: Axes, terrain: TerrainMap, show_obstacles: bool = True) -> AxesImage:
    """The images, limits and labels of :func:`plot_terrain`; returns the elevation image
    (the colour bar's mappable)."""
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
    if not terrain.valid.all():
        ax.imshow(np.where(terrain.valid, np.nan, 1.0), cmap="Greys", origin="lower",
                  extent=extent, vmin=0.0, vmax=2.0, interpolation="nearest")
    classes = _surface_classes_shown(terrain)
    if classes:
        # One RGBA image of the classes other than ground (which shows the terrain as is).
        codes = terrain.surfaces.codes
        rgba = np.zeros(codes.shape + (4,))
        for code, colour in classes.values():
            rgba[codes == code] = colour
        ax.imshow(rgba, origin="lower", extent=extent, interpolation="nearest")
    if show_obstacles and terrain.obstacle.any():
        ax.imshow(terrain.obstacle.astype(np.uint8), cmap=_OBSTACLE_CMAP, origin="lower",
                  extent=extent, vmin=0, vmax=1, interpolation="nearest")
    ax.set_xlim(0.0, terrain.width_m)
    ax.set_ylim(0.0, terrain.height_m)
    ax.set_aspect("equal")
    label_map_axes(ax, terrain)
    ax.set_title(terrain.name)
    return im


# Surface classes over the terrain (semi-transparent; ground is not tinted).
_SURFACE_RGBA = {"road": (0.25, 0.25, 0.28, 0.6), "gravel": (0.75, 0.65, 0.45, 0.6),
                 "grass": (0.35, 0.7, 0.25, 0.45), "low_vegetation": (0.45, 0.5, 0.1, 0.55),
                 "mud": (0.45, 0.28, 0.1, 0.6)}
_OTHER_SURFACE_RGBA = (0.55, 0.3, 0.7, 0.5)


def _surface_classes_shown(terrain: TerrainMap) -> dict[str, tuple[int, tuple]]:
    """The map's surface classes present other than ground: ``{name: (code, RGBA)}``."""
    layer = terrain.surfaces
    if layer is None:
        return {}
    present = np.flatnonzero(np.bincount(layer.codes.ravel(), minlength=len(layer.classes)))
    return {layer.classes[k].name: (int(k), _SURFACE_RGBA.get(layer.classes[k].name,
                                                              _OTHER_SURFACE_RGBA))
            for k in present if k != 0}


def plot_paths(terrain: TerrainMap, paths: Sequence[PathDrawing] = (),
               start: Sequence[float] | None = None, goal: Sequence[float] | None = None,
               expanded_xy: np.ndarray | None = None, path: str | os.PathLike[str] | None = None,
               title: str | None = None, elevation_colorbar: bool = False) -> Figure:
    """A figure of ``terrain`` with paths, start/goal and expanded states.

    Each entry of ``paths`` is a dict with ``x``, ``y`` (arrays, local m), optional
    ``label`` and optional ``speed`` (array, m/s, same length): paths with a speed are
    coloured by it (one shared colourbar), others drawn as plain lines (``style``, ``lw``,
    ``color`` and ``zorder`` optional, matplotlib's); optional
    ``outlines`` (a list of ``(n, 2)`` polygons, local m) draws the vehicle's body along it
    and ``closest`` (one polygon, with ``closest_label``) the body where it comes closest to
    an obstacle. Optional ``reverse`` (bools, one per segment ``k -> k+1``) lays a band of
    :data:`REVERSE_COLOUR` under the segments driven in reverse (legend ``"reverse"``), and
    ``cusps`` (vertex indices) marks the direction changes (legend ``"direction change"``);
    every path's bands are one artist, every path's marks another. ``start`` is
    ``(x, y)`` or ``(x, y, psi)`` (an arrow shows the heading), ``goal`` ``(x, y)``;
    ``expanded_xy`` (N x 2) is drawn as small dots. ``elevation_colorbar`` adds the
    terrain's elevation colour bar beside the speed one. The legend (under the map) also
    names obstacles and no-data cells when the map has any. ``path`` writes a PNG (via
    :func:`save_figure`).
    """
    # No layout engine: _place_map sets every position from a few measured sizes; the
    # constrained layout took half of the figure's time measuring every tick label twice.
    ax = _new_axes((8.0, 6.5), layout=None)
    fig = ax.figure
    elevation = _draw_terrain(ax, terrain)
    if expanded_xy is not None:
        e = np.asarray(expanded_xy, dtype=np.float64).reshape(-1, 2)
        if e.size:
            ax.plot(e[:, 0], e[:, 1], ",", color="tab:blue", alpha=0.5, label="expanded")
    norm = _speed_norm(paths)
    lc_last = None
    reverse_runs: list[np.ndarray] = []
    cusp_xy: list[np.ndarray] = []
    for k, p in enumerate(paths):
        x, y = _path_xy(p, k)
        label = p.get("label", f"path {k}")
        if p.get("speed") is not None and x.size >= 2:
            lc_last = _speed_line(ax, p, k, x, y, norm, label)
        else:
            ax.plot(x, y, p.get("style", "-"), lw=p.get("lw", 2.0), color=p.get("color"),
                    label=label, zorder=p.get("zorder", 3))
        if p.get("reverse") is not None:
            reverse_runs.append(_runs_xy(x, y, _segment_mask(p["reverse"], x.size, k)))
        if p.get("cusps") is not None and len(p["cusps"]):
            cusps = np.asarray(p["cusps"], dtype=np.intp)
            cusp_xy.append(np.column_stack([x[cusps], y[cusps]]))
        _draw_bodies(ax, p)
    _draw_reverse(ax, reverse_runs, cusp_xy)
    _draw_start_goal(ax, terrain, start, goal)
    if title is not None:
        ax.set_title(title)
    legend = None
    if paths or start is not None or goal is not None or expanded_xy is not None:
        legend = _legend(fig, ax, terrain)
    bars = [(elevation, "elevation (m)")] if elevation_colorbar else []
    if lc_last is not None:
        bars.append((lc_last, "speed (m/s)"))
    for cax, (mappable, bar_label) in zip(_place_map(fig, ax, terrain, legend, len(bars)),
                                          bars, strict=True):
        fig.colorbar(mappable, cax=cax, label=bar_label)
    if path is not None:
        save_figure(fig, path)
    return fig


def _path_xy(p: PathDrawing, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``x``, ``y`` arrays (local m) of ``paths[k]``, checked to match."""
    x = np.asarray(p["x"], dtype=np.float64).ravel()
    y = np.asarray(p["y"], dtype=np.float64).ravel()
    if x.shape != y.shape:
        raise OmplTerrainError(f"plot_paths: paths[{k}] x and y differ in length "
                               f"({x.size} vs {y.size})")
    return x, y


def _speed_norm(paths: Sequence[PathDrawing]) -> Normalize | None:
    """One colour scale, 0 to the fastest finite speed (m/s), shared by every coloured path."""
    speeds = [np.asarray(p["speed"], dtype=np.float64).ravel() for p in paths
              if p.get("speed") is not None]
    if not speeds:
        return None
    allv = np.concatenate(speeds)
    allv = allv[np.isfinite(allv)]
    vmax = float(allv.max()) if allv.size else 1.0
    return Normalize(0.0, max(vmax, 1e-6))


def _speed_line(ax: Axes, p: PathDrawing, k: int, x: np.ndarray, y: np.ndarray,
                norm: Normalize | None, label: str) -> LineCollection:
    """``paths[k]`` as one LineCollection coloured by its ``speed`` (m/s, per vertex; each
    segment gets the mean of its ends)."""
    v = np.asarray(p["speed"], dtype=np.float64).ravel()
    if v.size != x.size:
        raise OmplTerrainError(f"plot_paths: paths[{k}] speed has {v.size} values for "
                               f"{x.size} points")
    seg = np.stack([np.column_stack([x[:-1], y[:-1]]),
                    np.column_stack([x[1:], y[1:]])], axis=1)
    lc = LineCollection(seg, cmap="plasma", norm=norm, linewidths=2.5, label=label)
    lc.set_array(0.5 * (v[:-1] + v[1:]))
    ax.add_collection(lc)
    return lc


def _segment_mask(mask: ArrayLike, n_points: int, k: int) -> np.ndarray:
    """``paths[k]["reverse"]`` as bools, checked to hold one value per segment."""
    m = np.asarray(mask, dtype=bool).ravel()
    if m.size != max(n_points - 1, 0):
        raise OmplTerrainError(f"plot_paths: paths[{k}] reverse has {m.size} values for "
                               f"{max(n_points - 1, 0)} segments")
    return m


def _runs_xy(x: np.ndarray, y: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The runs of consecutive segments where ``mask`` is true, as ``(m, 2)`` points (local
    m) with a NaN row after each run, so that one Line2D draws them all (one artist
    whatever the number of reversals, and the band's joins are smooth along a run)."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    pieces = []
    for first, last in zip(edges[::2], edges[1::2], strict=True):  # segments first..last-1
        pieces.append(np.column_stack([x[first:last + 1], y[first:last + 1]]))
        pieces.append(np.full((1, 2), np.nan))
    return np.concatenate(pieces) if pieces else np.empty((0, 2))


def _draw_reverse(ax: Axes, reverse_runs: list[np.ndarray], cusp_xy: list[np.ndarray]
                  ) -> None:
    """The reverse bands (under the paths) and the direction-change marks (over them), one
    artist each for all paths; nothing, and no legend entry, when there are none."""
    runs = np.concatenate(reverse_runs) if reverse_runs else np.empty((0, 2))
    if np.isfinite(runs).any():
        ax.plot(runs[:, 0], runs[:, 1], "-", color=REVERSE_COLOUR, lw=7.0, alpha=0.85,
                solid_capstyle="butt", label="reverse", zorder=1.5)
    if cusp_xy:
        c = np.concatenate(cusp_xy)
        ax.plot(c[:, 0], c[:, 1], "X", ms=10, mfc="white", mec="k", mew=1.2, ls="none",
                label="direction change", zorder=7)


def _draw_bodies(ax: Axes, p: PathDrawing) -> None:
    """A path's body outlines and its closest approach, when it carries them."""
    if p.get("outlines"):
        ax.add_collection(PolyCollection(p["outlines"], facecolors="none",
                                         edgecolors="k", linewidths=0.6, alpha=0.7,
                                         label="vehicle body", zorder=4))
    if p.get("closest") is not None:
        ax.add_collection(PolyCollection([p["closest"]], facecolors=(1.0, 0.85, 0.0, 0.5),
                                         edgecolors="darkorange", linewidths=1.2,
                                         label=p.get("closest_label", "closest approach"),
                                         zorder=5))


def _draw_start_goal(ax: Axes, terrain: TerrainMap, start: Sequence[float] | None,
                     goal: Sequence[float] | None) -> None:
    """The start (with a heading arrow when it has a yaw, rad) and the goal (local m)."""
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


def _legend(fig: Figure, ax: Axes, terrain: TerrainMap) -> Legend:
    """The map's legend, under it (inside, a dozen entries would hide part of the path),
    plus proxy patches for the obstacle and no-data rasters (images have no legend entry of
    their own); :func:`_place_map` moves it to its place."""
    handles, labels = ax.get_legend_handles_labels()
    if terrain.obstacle.any():
        handles.append(Patch(facecolor=_OBSTACLE_RGBA, edgecolor="none"))
        labels.append("obstacle")
    if not terrain.valid.all():
        handles.append(Patch(facecolor=_NODATA_RGBA, edgecolor="none"))
        labels.append("no data")
    for name, (_code, colour) in _surface_classes_shown(terrain).items():
        handles.append(Patch(facecolor=colour, edgecolor="none"))
        labels.append(name.replace("_", " "))
    # grey, not white: the smoothed trajectory's white dashes must show in their entry
    style = {"loc": "upper center", "fontsize": 8, "facecolor": "0.82", "framealpha": 1.0}
    renderer = fig.canvas.get_renderer()
    width_in = fig.get_size_inches()[0] - 2 * _EDGE_IN
    for ncols in (4, 3, 2):  # the most columns that fit the figure (labels can be long)
        legend = fig.legend(handles, labels, ncols=ncols, **style)
        if legend.get_window_extent(renderer).width / fig.dpi <= width_in:
            return legend
        legend.remove()
    return fig.legend(handles, labels, ncols=1, **style)


# Margins of the map figure (inches): room for the tick labels and axis labels beside the
# map (7-digit northings included), the title above it, and each colour bar's slot.
_EDGE_IN = 0.1
_LEFT_IN = 0.95
_TOP_IN = 0.45
_XAXIS_IN = 0.6
_BAR_GAP_IN = 0.2
_BAR_WIDTH_IN = 0.15
_BAR_SLOT_IN = 1.05
_BAR_MIN_HEIGHT_IN = 2.0


def _place_map(fig: Figure, ax: Axes, terrain: TerrainMap, legend: Legend | None,
               n_bars: int) -> list[Axes]:
    """Position the map (equal aspect, as large as fits), ``n_bars`` colour-bar axes to its
    right (returned, nearest first) and the legend under it, centred as one block. Each bar
    spans 80 % of the map's height (at least ``_BAR_MIN_HEIGHT_IN``, so a long narrow map
    keeps a readable bar)."""
    fig_w, fig_h = (float(v) for v in fig.get_size_inches())
    legend_h = (legend.get_window_extent(fig.canvas.get_renderer()).height / fig.dpi + _EDGE_IN
                if legend is not None else 0.0)
    right = _BAR_GAP_IN + n_bars * _BAR_SLOT_IN if n_bars else 0.4  # last x tick label
    avail_w = max(fig_w - _LEFT_IN - right, 0.5)
    avail_h = max(fig_h - _TOP_IN - _XAXIS_IN - legend_h - _EDGE_IN, 0.5)
    aspect = terrain.height_m / terrain.width_m
    box_w = min(avail_w, avail_h / aspect)
    box_h = box_w * aspect
    x0 = _LEFT_IN + 0.5 * (avail_w - box_w)
    y0 = _EDGE_IN + legend_h + _XAXIS_IN + 0.5 * (avail_h - box_h)
    ax.set_position([x0 / fig_w, y0 / fig_h, box_w / fig_w, box_h / fig_h])
    if legend is not None:
        legend.set_bbox_to_anchor((0.5, (y0 - _XAXIS_IN) / fig_h), transform=fig.transFigure)
    bar_h = min(max(0.8 * box_h, _BAR_MIN_HEIGHT_IN), avail_h)
    bar_y = y0 + 0.5 * (box_h - bar_h)
    return [fig.add_axes([(x0 + box_w + _BAR_GAP_IN + k * _BAR_SLOT_IN) / fig_w, bar_y / fig_h,
                          _BAR_WIDTH_IN / fig_w, bar_h / fig_h]) for k in range(n_bars)]


def save_figure(fig: Figure, path: str | os.PathLike[str], *, dpi: int = 100) -> None:
    """Write ``fig`` to ``path`` (format from the extension, e.g. ``.png``)."""
    if fig.canvas is None or not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    fig.savefig(os.fspath(path), dpi=dpi)
