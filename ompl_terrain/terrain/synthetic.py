"""Procedural, seeded, deterministic test terrains (returned as :class:`TerrainMap`).

Every generator is a plain function with keyword parameters whose names carry their units.
Bad values raise :class:`~ompl_terrain.errors.TerrainError` naming the parameter and its
allowed range. The same parameters and the same ``seed`` always give bit-identical grids.

Conventions (those of :class:`TerrainMap`):

* grids are south-up (row 0 is the south edge) at ``resolution_m`` (1 m by default);
* all coordinates below are **local metres** from the lower-left (south-west) corner, x east,
  y north; headings ``psi`` are radians counter-clockwise from east;
* obstacles (trees, boulders, sheds, walls) are heights above the bare ground stored in the
  DSM ``surface_m``; a cell is an obstacle where ``surface_m - elevation_m > 0.5`` m.

Each generator has a companion ``<name>_poses(**same parameters)`` (also reachable as
``poses(name, **params)``) returning a dict with a suggested ``start`` ``(x, y, psi)``, a
suggested ``goal`` ``(x, y)`` and the coordinates of the key features, computed from the
same layout code as the terrain itself, so scenario files can place start and goal without
hard-coding numbers. ``GENERATORS`` / :func:`generate` give name-based access for scenario
files; :func:`scatter_obstacles` adds obstacles to any map.

The scenario terrains mimic the experiments of Adámek et al. (section 3): ``quarry``
(Dolní Kounice: a pit whose only way out is a side haul road, obstacles near the start),
``two_pits`` (Mokrá-Horákov: two pits joined by a narrow bending passage) and
``switchback_hill`` (Jakubčovice torque sweep: a forested, gullied hill whose direct line
up a firebreak is too steep for the default vehicle but not for a >2x torque one, a 7° haul
road the default vehicle takes and a 5° switchback road, the long zigzag of a weak one).

Planners that only limit the slope along the direction of travel (the paper's model, no
roll limit) can climb any smooth steep face by traversing it along its contour. The terrains
guard against that by geometry (rough, wiggling 75° quarry faces; gullies and a closed
forest canopy on the hill), which the paper-mode Hybrid A* respects; a steepest-slope /
roll limit in the planner makes the walls impassable regardless.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from ompl_terrain.errors import TerrainError
from ompl_terrain.terrain import queries
from ompl_terrain.terrain.map import TerrainMap

OBSTACLE_MIN_HEIGHT_M = 0.5
"""A cell is an obstacle where DSM - DTM exceeds this (m)."""

_RES_RANGE = (0.25, 5.0)

# Independent random streams per purpose, so e.g. changing an obstacle count never changes
# the ground noise of the same seed.
_S_GROUND, _S_WALL, _S_RIM, _S_FLOOR, _S_OBST, _S_OBST2 = range(6)


# --------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------
def _num(func: str, name: str, value: Any, lo: float, hi: float, *,
         lo_open: bool = False, hi_open: bool = False) -> float:
    """A finite real in ``[lo, hi]`` (bounds optionally open), else TerrainError."""
    lb = "(" if lo_open else "["
    rb = ")" if hi_open else "]"
    rng = f"{lb}{lo:g}, {hi:g}{rb}"
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TerrainError(f"{func}: {name} must be a number in {rng}, got {value!r}")
    v = float(value)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        raise TerrainError(f"{func}: {name} must be in {rng}, got {value!r}")
    return v


def _int(func: str, name: str, value: Any, lo: int, hi: int) -> int:
    """An integer in ``[lo, hi]``, else TerrainError."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) \
            or not lo <= int(value) <= hi:
        raise TerrainError(f"{func}: {name} must be an integer in [{lo}, {hi}], got {value!r}")
    return int(value)


def _seed(func: str, value: Any) -> int:
    return _int(func, "seed", value, 0, 2**63 - 1)


def _bool(func: str, name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise TerrainError(f"{func}: {name} must be true or false, got {value!r}")
    return bool(value)


def _range_pair(func: str, name: str, value: Any, lo: float, hi: float) -> tuple[float, float]:
    """A number or a ``(min, max)`` pair within ``[lo, hi]``."""
    if isinstance(value, (list, tuple)):
        if len(value) != 2:
            raise TerrainError(f"{func}: {name} must be a number or a (min, max) pair in "
                               f"[{lo:g}, {hi:g}], got {value!r}")
        a = _num(func, f"{name}[0]", value[0], lo, hi)
        b = _num(func, f"{name}[1]", value[1], lo, hi)
        if a > b:
            raise TerrainError(f"{func}: {name} must be (min, max) with min <= max, got {value!r}")
        return a, b
    v = _num(func, name, value, lo, hi)
    return v, v


def _rng(seed: int, stream: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, stream]))


# --------------------------------------------------------------------------------------------
# grid / geometry helpers
# --------------------------------------------------------------------------------------------
def _grid(func: str, width_m: float, height_m: float, res: float) -> tuple[np.ndarray, np.ndarray]:
    """Cell-centre coordinate grids ``X[i, j], Y[i, j]`` (south-up)."""
    ncols = int(round(width_m / res))
    nrows = int(round(height_m / res))
    if ncols < 2 or nrows < 2:
        raise TerrainError(f"{func}: the map must be at least 2x2 cells; width_m={width_m:g}, "
                           f"height_m={height_m:g} at resolution_m={res:g}")
    xc = (np.arange(ncols) + 0.5) * res
    yc = (np.arange(nrows) + 0.5) * res
    return np.meshgrid(xc, yc)


def _make_map(name: str, dtm: np.ndarray, res: float,
              heights: np.ndarray | None = None) -> TerrainMap:
    """A fully valid TerrainMap; ``heights`` (m above DTM) become the DSM and obstacle mask."""
    dtm = np.ascontiguousarray(dtm, dtype=np.float64)
    if heights is None or not np.any(heights > 0):
        surface = None
        obstacle = np.zeros(dtm.shape, dtype=bool)
    else:
        surface = np.ascontiguousarray(dtm + heights, dtype=np.float64)
        surface.setflags(write=False)
        obstacle = heights > OBSTACLE_MIN_HEIGHT_M
    return TerrainMap(elevation_m=dtm, obstacle=obstacle, valid=np.ones(dtm.shape, dtype=bool),
                      resolution_m=res, surface_m=surface, name=name)


def _smoothstep(t: np.ndarray | float) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _noise(rng: np.random.Generator, shape: tuple[int, ...], sigma_cells: float) -> np.ndarray:
    """Smooth noise (Gaussian-filtered white noise) scaled to a maximum magnitude of 1."""
    n = ndimage.gaussian_filter(rng.standard_normal(shape), max(sigma_cells, 0.5), mode="reflect")
    peak = float(np.abs(n).max())
    return n / peak if peak > 0 else n


def _rrect_sdf(X: np.ndarray, Y: np.ndarray, rect: tuple[float, ...]) -> np.ndarray:
    """Signed distance (m, negative inside) to a rounded rectangle ``(x0, y0, x1, y1, r)``."""
    x0, y0, x1, y1, r = rect
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    hx, hy = 0.5 * (x1 - x0) - r, 0.5 * (y1 - y0) - r
    qx = np.abs(X - cx) - hx
    qy = np.abs(Y - cy) - hy
    outside = np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0))
    inside = np.minimum(np.maximum(qx, qy), 0.0)
    return outside + inside - r


def _rrect_perimeter(u: np.ndarray, rect: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Points and outward normals on a rounded rectangle's edge at arc length ``u``.

    ``u = 0`` is the west end of the straight south edge, ``(x0 + r, y0)``; ``u`` grows
    counter-clockwise (east along the south edge first) and wraps around the perimeter.
    """
    x0, y0, x1, y1, r = rect
    w, h = x1 - x0 - 2 * r, y1 - y0 - 2 * r
    q = 0.5 * math.pi * r
    lengths = [w, q, h, q, w, q, h, q]
    edges = np.concatenate([[0.0], np.cumsum(lengths)])
    u = np.mod(np.asarray(u, dtype=np.float64), edges[-1])
    pts = np.empty((u.size, 2))
    nrm = np.empty((u.size, 2))
    # (kind, data): straight edges (start point, direction, normal) or corner (centre, angle0)
    spec = [
        ("s", (x0 + r, y0), (1, 0), (0, -1)),
        ("c", (x1 - r, y0 + r), -0.5 * math.pi),
        ("s", (x1, y0 + r), (0, 1), (1, 0)),
        ("c", (x1 - r, y1 - r), 0.0),
        ("s", (x1 - r, y1), (-1, 0), (0, 1)),
        ("c", (x0 + r, y1 - r), 0.5 * math.pi),
        ("s", (x0, y1 - r), (0, -1), (-1, 0)),
        ("c", (x0 + r, y0 + r), math.pi),
    ]
    for k, item in enumerate(spec):
        hi = (u <= edges[k + 1]) if k == 7 else (u < edges[k + 1])
        m = (u >= edges[k]) & hi
        t = u[m] - edges[k]
        if item[0] == "s":
            (px, py), (dx, dy), (nx, ny) = item[1], item[2], item[3]
            pts[m, 0] = px + dx * t
            pts[m, 1] = py + dy * t
            nrm[m] = (nx, ny)
        else:
            (cx, cy), a0 = item[1], item[2]
            a = a0 + (t / r if r > 0 else 0.0)
            nrm[m, 0] = np.cos(a)
            nrm[m, 1] = np.sin(a)
            pts[m, 0] = cx + r * nrm[m, 0]
            pts[m, 1] = cy + r * nrm[m, 1]
    return pts, nrm


def _resample(xy: np.ndarray, z: np.ndarray, step_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Resample a polyline (and a value along it) uniformly by arc length."""
    seg = np.hypot(*np.diff(xy, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(int(s[-1] / step_m) + 1, 2)
    si = np.linspace(0.0, s[-1], n)
    out = np.column_stack([np.interp(si, s, xy[:, 0]), np.interp(si, s, xy[:, 1])])
    return out, np.interp(si, s, z)


def _carve_road(z: np.ndarray, X: np.ndarray, Y: np.ndarray, centre_xy: np.ndarray,
                centre_z: np.ndarray, half_width_m: float, cut_slope: float,
                fill_slope: float | None) -> np.ndarray:
    """Earthwork a road into ``z``: flat cross-section at the centreline's design elevation.

    Within ``half_width_m`` of the centreline the surface is the design elevation of the
    nearest centreline point; beyond, the ground is clamped into the cone
    ``[z_c - fill_slope*e, z_c + cut_slope*e]`` (``e`` = distance past the road edge): cut
    faces rise at ``cut_slope`` (m/m), fill embankments drop at ``fill_slope`` (None: no
    fill, the road only cuts).
    """
    tree = cKDTree(centre_xy)
    dist, idx = tree.query(np.column_stack([X.ravel(), Y.ravel()]), k=1)
    dist = dist.reshape(z.shape)
    zc = centre_z[idx].reshape(z.shape)
    e = np.maximum(dist - half_width_m, 0.0)
    out = np.minimum(z, zc + cut_slope * e)
    if fill_slope is not None:
        out = np.maximum(out, zc - fill_slope * e)
    return out


# --------------------------------------------------------------------------------------------
# benched pit walls
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Benches:
    """A benched quarry wall: faces of ``height_m`` at ``face_deg`` separated by flat berms.

    ``rise(d)`` is the height above the pit floor at distance ``d`` (m) outside the floor
    edge; it keeps rising at the face angle past the last bench (the rim caps it).
    """

    height_m: float
    width_m: float
    face_deg: float
    depth_m: float

    @property
    def n(self) -> int:
        return max(1, math.ceil(self.depth_m / self.height_m - 1e-9))

    @property
    def tan_face(self) -> float:
        return math.tan(math.radians(self.face_deg))

    @property
    def face_run_m(self) -> float:
        return self.height_m / self.tan_face

    @property
    def period_m(self) -> float:
        return self.face_run_m + self.width_m

    @property
    def top_offset_m(self) -> float:
        """Distance outside the floor edge where the wall reaches the rim (``depth_m``)."""
        return (self.n - 1) * self.period_m + (self.depth_m - (self.n - 1) * self.height_m) \
            / self.tan_face

    def rise(self, d: np.ndarray) -> np.ndarray:
        d = np.maximum(np.asarray(d, dtype=np.float64), 0.0)
        k = np.minimum(np.floor(d / self.period_m), self.n - 1)
        frac = d - k * self.period_m
        last = k >= self.n - 1
        climb = np.where(last, frac, np.minimum(frac, self.face_run_m))
        return k * self.height_m + climb * self.tan_face

    def inv_envelope(self, rise: np.ndarray) -> np.ndarray:
        """Largest distance ``d`` with ``rise(d) <= rise`` (the outer edge of a berm)."""
        dg = np.arange(0.0, self.top_offset_m + 60.0, 0.02)
        rg = self.rise(dg)
        i = np.searchsorted(rg, np.asarray(rise, dtype=np.float64), side="right") - 1
        return dg[np.clip(i, 0, dg.size - 1)]


def _perimeter_ramp(func: str, rect: tuple[float, ...], u_foot: float, direction: int,
                    benches: _Benches, floor_z: float, grade_deg: float, width_m: float,
                    margin_m: float, lead_m: float, end_z: float) -> dict[str, Any]:
    """A haul road cut into a pit wall, climbing from the floor along the pit's perimeter.

    The centreline follows the floor edge (rounded rectangle ``rect``) at an offset that
    grows with the road's elevation, so the road is always a shelf cut into rock (the pit
    side never drops below the road surface). It starts with a ``lead_m`` lead-in on the
    floor at floor level, reaches the wall at perimeter arc length ``u_foot`` and climbs at
    ``grade_deg`` in the perimeter direction ``direction`` (+1 counter-clockwise, -1
    clockwise) until its design elevation reaches ``end_z`` (above the rim, so it daylights).
    """
    hw = 0.5 * width_m
    du = 0.25
    x0, y0, x1, y1, r = rect
    perim = 2 * (x1 - x0 - 2 * r) + 2 * (y1 - y0 - 2 * r) + 2 * math.pi * r
    u_rel = np.arange(-lead_m, 0.9 * perim, du)
    i_foot = int(round(lead_m / du))
    pts0, nrm = _rrect_perimeter(u_foot + direction * u_rel, rect)
    g = math.tan(math.radians(grade_deg))
    base = hw + margin_m
    d_r = np.full(u_rel.size, base)
    win = int(round(12.0 / du))
    lead_w = _smoothstep(-u_rel[:i_foot] / lead_m)
    inset = -(hw + 4.0)
    for _ in range(5):
        xy = pts0 + d_r[:, None] * nrm
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
        z = floor_z + g * np.maximum(s - s[i_foot], 0.0)
        req = base + benches.inv_envelope(z - floor_z)
        req = ndimage.maximum_filter1d(req, size=2 * win + 1, mode="nearest")
        req = ndimage.gaussian_filter1d(req, sigma=win / 3.0, mode="nearest")
        d_new = req.copy()
        d_new[:i_foot] = req[i_foot] * (1.0 - lead_w) + inset * lead_w
        d_r = d_new
    xy = pts0 + d_r[:, None] * nrm
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    z = floor_z + g * np.maximum(s - s[i_foot], 0.0)
    top = np.nonzero(z >= end_z)[0]
    if top.size == 0:
        raise TerrainError(
            f"{func}: the ramp cannot reach the rim within the pit's perimeter; lower "
            f"pit_depth_m or raise ramp_grade_deg or size_m")
    i_end = int(top[0])
    xy, z = xy[: i_end + 1], z[: i_end + 1]
    xy_r, z_r = _resample(xy, z, 0.25)
    s_r = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy_r, axis=0).T))])
    s_foot = float(s[i_foot])
    rim_idx = int(np.searchsorted(z_r, floor_z + benches.depth_m))
    return {
        "xy": xy_r,
        "z": z_r,
        "s": s_r,
        "foot_xy": tuple(float(v) for v in xy[i_foot]),
        "lead_start_xy": tuple(float(v) for v in xy[0]),
        "top_xy": tuple(float(v) for v in xy_r[min(rim_idx, len(xy_r) - 1)]),
        "climb_length_m": float(s_r[min(rim_idx, len(s_r) - 1)] - s_foot),
        "half_width_m": hw,
        "s_foot_m": s_foot,
    }


def _check_inside(func: str, what: str, xy: np.ndarray, pad_m: float, width_m: float,
                  height_m: float, hint: str) -> None:
    xy = np.atleast_2d(np.asarray(xy, dtype=np.float64))
    if (xy[:, 0].min() - pad_m < 0 or xy[:, 1].min() - pad_m < 0
            or xy[:, 0].max() + pad_m > width_m or xy[:, 1].max() + pad_m > height_m):
        raise TerrainError(f"{func}: the {what} does not fit in the {width_m:g} m x "
                           f"{height_m:g} m map; {hint}")


# --------------------------------------------------------------------------------------------
# obstacles
# --------------------------------------------------------------------------------------------
def _place_obstacles(func: str, X: np.ndarray, Y: np.ndarray, allowed: np.ndarray, count: int,
                     radius: tuple[float, float], height: tuple[float, float],
                     rng: np.random.Generator, keep_clear: list[tuple[float, float, float]],
                     min_gap_m: float, shape: str,
                     existing: list[tuple[float, float, float]] | None = None,
                     strict: bool = True,
                     ) -> tuple[np.ndarray, list[dict[str, float]]]:
    """Rejection-sample ``count`` obstacles; returns (heights above DTM, obstacle list).

    Centres are drawn uniformly among ``allowed`` cells; an obstacle is rejected when its
    bounding circle comes within ``min_gap_m`` of another obstacle or overlaps a keep-clear
    disc. Discs are flat-topped cylinders (trees, boulders); boxes are rotated rectangles
    (sheds, buildings). When ``count`` do not fit, ``strict`` raises, else as many as fit stay.
    """
    heights = np.zeros(X.shape)
    placed: list[dict[str, float]] = []
    if count == 0:
        return heights, placed
    cand = np.flatnonzero(allowed.ravel())
    if cand.size == 0:
        raise TerrainError(f"{func}: no cell is allowed for obstacles (region/slope too strict)")
    res = float(X[0, 1] - X[0, 0]) if X.shape[1] > 1 else 1.0
    circles = list(existing or [])
    kc = np.array(keep_clear, dtype=np.float64).reshape(-1, 3)
    attempts = 0
    while len(placed) < count:
        attempts += 1
        if attempts > 300 * count + 1000:
            if not strict:
                break
            raise TerrainError(
                f"{func}: could place only {len(placed)} of count={count} obstacles; lower "
                f"count, radius_m or min_gap_m, or widen the region")
        k = int(cand[rng.integers(cand.size)])
        cx = float(X.ravel()[k] + (rng.random() - 0.5) * res)
        cy = float(Y.ravel()[k] + (rng.random() - 0.5) * res)
        rad = float(rng.uniform(*radius)) if radius[1] > radius[0] else radius[0]
        hgt = float(rng.uniform(*height)) if height[1] > height[0] else height[0]
        this_shape = shape if shape != "mixed" else ("box" if rng.random() < 0.3 else "disc")
        if this_shape == "box":
            hx, hy = rad, rad * float(rng.uniform(0.5, 1.0))
            ang = float(rng.uniform(0.0, math.pi))
            bound = math.hypot(hx, hy)
        else:
            hx = hy = rad
            ang = 0.0
            bound = rad
        if kc.size and np.any(np.hypot(kc[:, 0] - cx, kc[:, 1] - cy) < kc[:, 2] + bound):
            continue
        if any(math.hypot(ox - cx, oy - cy) < orad + bound + min_gap_m
               for ox, oy, orad in circles):
            continue
        dx, dy = X - cx, Y - cy
        if this_shape == "box":
            c, s = math.cos(ang), math.sin(ang)
            cells = (np.abs(c * dx + s * dy) <= hx) & (np.abs(-s * dx + c * dy) <= hy)
        else:
            cells = np.hypot(dx, dy) <= rad
        if not cells.any():  # smaller than a cell: mark the cell holding the centre
            i = min(max(int(cy / res), 0), X.shape[0] - 1)
            j = min(max(int(cx / res), 0), X.shape[1] - 1)
            cells = np.zeros(X.shape, dtype=bool)
            cells[i, j] = True
        heights = np.where(cells, np.maximum(heights, hgt), heights)
        circles.append((cx, cy, bound))
        placed.append({"x_m": cx, "y_m": cy, "radius_m": bound, "height_m": hgt,
                       "shape": this_shape})
    return heights, placed


def scatter_obstacles(terrain: TerrainMap, count: int = 20, *,
                      radius_m: float | tuple[float, float] = (1.0, 3.0),
                      height_m: float | tuple[float, float] = (3.0, 10.0),
                      seed: int = 0,
                      keep_clear: Iterable[tuple[float, float, float]] = (),
                      region_m: tuple[float, float, float, float] | None = None,
                      min_gap_m: float = 0.0,
                      max_slope_deg: float | None = None,
                      shape: str = "disc") -> TerrainMap:
    """A copy of ``terrain`` with ``count`` obstacles (trees, boulders, buildings) added.

    Obstacles are heights above the bare ground written into the DSM (``surface_m``; a
    missing DSM starts as the DTM), and every cell where DSM - DTM > 0.5 m joins the
    obstacle mask (existing obstacles are kept). Parameters:

    * ``radius_m``: obstacle radius, a number or a ``(min, max)`` range in [0.1, 50] m
      (a box's half-length; its half-width is 0.5-1 times that);
    * ``height_m``: height above ground, a number or range in [0.6, 100] m;
    * ``keep_clear``: discs ``(x_m, y_m, r_m)`` no obstacle may touch (start, goal, roads);
    * ``region_m``: optional ``(xmin, ymin, xmax, ymax)`` box (local m) for the centres;
    * ``min_gap_m``: minimum free gap between two obstacles' bounding circles (m), so the
      vehicle can pass between any two;
    * ``max_slope_deg``: only place where the ground's steepest slope is at most this;
    * ``shape``: ``"disc"``, ``"box"`` or ``"mixed"`` (30 % boxes).

    Placement is rejection sampling from ``seed``; TerrainError if ``count`` do not fit.
    """
    func = "scatter_obstacles"
    if not isinstance(terrain, TerrainMap):
        raise TerrainError(f"{func}: terrain must be a TerrainMap, got {type(terrain).__name__}")
    count = _int(func, "count", count, 0, 10_000)
    radius = _range_pair(func, "radius_m", radius_m, 0.1, 50.0)
    height = _range_pair(func, "height_m", height_m, 0.6, 100.0)
    seed = _seed(func, seed)
    min_gap = _num(func, "min_gap_m", min_gap_m, 0.0, 1000.0)
    if shape not in ("disc", "box", "mixed"):
        raise TerrainError(f"{func}: shape must be one of 'disc', 'box', 'mixed', got {shape!r}")
    kc: list[tuple[float, float, float]] = []
    for n, item in enumerate(keep_clear):
        if not isinstance(item, (list, tuple)) or len(item) != 3:
            raise TerrainError(f"{func}: keep_clear[{n}] must be (x_m, y_m, r_m), got {item!r}")
        kc.append((_num(func, f"keep_clear[{n}].x_m", item[0], -1e9, 1e9),
                   _num(func, f"keep_clear[{n}].y_m", item[1], -1e9, 1e9),
                   _num(func, f"keep_clear[{n}].r_m", item[2], 0.0, 1e9)))
    rows, cols = terrain.shape
    res = terrain.resolution_m
    X, Y = np.meshgrid((np.arange(cols) + 0.5) * res, (np.arange(rows) + 0.5) * res)
    allowed = terrain.valid.copy()
    if region_m is not None:
        if not isinstance(region_m, (list, tuple)) or len(region_m) != 4:
            raise TerrainError(f"{func}: region_m must be (xmin, ymin, xmax, ymax), "
                               f"got {region_m!r}")
        xmin, ymin, xmax, ymax = (_num(func, f"region_m[{k}]", v, -1e9, 1e9)
                                  for k, v in enumerate(region_m))
        if xmin >= xmax or ymin >= ymax:
            raise TerrainError(f"{func}: region_m must have xmin < xmax and ymin < ymax, "
                               f"got {region_m!r}")
        allowed &= (X >= xmin) & (X <= xmax) & (Y >= ymin) & (Y <= ymax)
    if max_slope_deg is not None:
        msd = _num(func, "max_slope_deg", max_slope_deg, 0.0, 90.0)
        allowed &= terrain.slope_grid_deg() <= msd
    heights, _ = _place_obstacles(func, X, Y, allowed, count, radius, height,
                                  _rng(seed, _S_OBST), kc, min_gap, shape)
    return _with_heights(terrain, heights)


def _with_heights(terrain: TerrainMap, heights: np.ndarray) -> TerrainMap:
    """``terrain`` with extra obstacle heights (m above DTM) merged into its DSM and mask."""
    dtm = terrain.elevation_m
    old = terrain.surface_m if terrain.surface_m is not None else dtm
    surface = np.maximum(old, dtm + heights)
    surface.setflags(write=False)
    obstacle = terrain.obstacle | ((surface - dtm) > OBSTACLE_MIN_HEIGHT_M)
    return TerrainMap(elevation_m=dtm, obstacle=obstacle, valid=terrain.valid,
                      resolution_m=terrain.resolution_m, origin_x_m=terrain.origin_x_m,
                      origin_y_m=terrain.origin_y_m, crs=terrain.crs, surface_m=surface,
                      name=terrain.name, surfaces=terrain.surfaces)


# --------------------------------------------------------------------------------------------
# 1. flat and tilted planes
# --------------------------------------------------------------------------------------------
def _check_box(func: str, width_m: Any, height_m: Any, resolution_m: Any,
               lo: float = 2.0, hi: float = 5000.0) -> tuple[float, float, float]:
    res = _num(func, "resolution_m", resolution_m, *_RES_RANGE)
    w = _num(func, "width_m", width_m, max(lo, 2 * res), hi)
    h = _num(func, "height_m", height_m, max(lo, 2 * res), hi)
    return w, h, res


def flat(*, width_m: float = 200.0, height_m: float = 200.0, elevation_m: float = 0.0,
         resolution_m: float = 1.0) -> TerrainMap:
    """A flat field at ``elevation_m`` (m, in [-10000, 10000]); width/height in [2, 5000] m.

    No obstacles. Poses: start ``(0.2 W, 0.5 H, 0)``, goal ``(0.8 W, 0.5 H)``.
    """
    func = "flat"
    w, h, res = _check_box(func, width_m, height_m, resolution_m)
    z0 = _num(func, "elevation_m", elevation_m, -10000.0, 10000.0)
    X, _ = _grid(func, w, h, res)
    return _make_map("flat", np.full(X.shape, z0), res)


def flat_poses(*, width_m: float = 200.0, height_m: float = 200.0, elevation_m: float = 0.0,
               resolution_m: float = 1.0) -> dict[str, Any]:
    """Start/goal for :func:`flat`: across the middle, west to east."""
    w, h, _ = _check_box("flat", width_m, height_m, resolution_m)
    return {"start": (0.2 * w, 0.5 * h, 0.0), "goal": (0.8 * w, 0.5 * h)}


def tilted_plane(*, width_m: float = 200.0, height_m: float = 200.0, slope_x_deg: float = 0.0,
                 slope_y_deg: float = 0.0, resolution_m: float = 1.0) -> TerrainMap:
    """A plane ``z = x tan(slope_x_deg) + y tan(slope_y_deg)`` (0 at the lower-left corner).

    Slopes in (-80, 80) deg; positive rises to the east / north. Exact: the bilinear gradient
    is ``(tan(slope_x), tan(slope_y))`` everywhere. Poses as :func:`flat`.
    """
    func = "tilted_plane"
    w, h, res = _check_box(func, width_m, height_m, resolution_m)
    sx = _num(func, "slope_x_deg", slope_x_deg, -80.0, 80.0, lo_open=True, hi_open=True)
    sy = _num(func, "slope_y_deg", slope_y_deg, -80.0, 80.0, lo_open=True, hi_open=True)
    X, Y = _grid(func, w, h, res)
    z = X * math.tan(math.radians(sx)) + Y * math.tan(math.radians(sy))
    return _make_map(f"tilted_plane({sx:g},{sy:g})", z, res)


def tilted_plane_poses(*, width_m: float = 200.0, height_m: float = 200.0,
                       slope_x_deg: float = 0.0, slope_y_deg: float = 0.0,
                       resolution_m: float = 1.0) -> dict[str, Any]:
    """Start/goal for :func:`tilted_plane`: across the middle, west to east."""
    w, h, _ = _check_box("tilted_plane", width_m, height_m, resolution_m)
    return {"start": (0.2 * w, 0.5 * h, 0.0), "goal": (0.8 * w, 0.5 * h)}


# --------------------------------------------------------------------------------------------
# 2. wall with a gap
# --------------------------------------------------------------------------------------------
def _wall_params(width_m: Any, height_m: Any, wall_x_m: Any, gap_centre_y_m: Any,
                 gap_width_m: Any, wall_thickness_m: Any, wall_height_m: Any,
                 resolution_m: Any) -> dict[str, float]:
    func = "wall_with_gap"
    w, h, res = _check_box(func, width_m, height_m, resolution_m, lo=10.0)
    t = _num(func, "wall_thickness_m", wall_thickness_m, max(res, 0.5), 0.25 * w)
    x = _num(func, "wall_x_m", wall_x_m, t, w - t)
    gw = _num(func, "gap_width_m", gap_width_m, res, h - 2 * res)
    gc = 0.75 * h if gap_centre_y_m is None else gap_centre_y_m
    gc = _num(func, "gap_centre_y_m", gc, 0.5 * gw, h - 0.5 * gw)
    wh = _num(func, "wall_height_m", wall_height_m, 0.6, 100.0)
    return {"w": w, "h": h, "res": res, "t": t, "x": x, "gw": gw, "gc": gc, "wh": wh}


def wall_with_gap(*, width_m: float = 200.0, height_m: float = 200.0, wall_x_m: float = 100.0,
                  gap_centre_y_m: float | None = None, gap_width_m: float = 10.0,
                  wall_thickness_m: float = 4.0, wall_height_m: float = 3.0,
                  resolution_m: float = 1.0) -> TerrainMap:
    """A flat field (z = 0) crossed north-south by an obstacle wall with one gap.

    The wall occupies ``|x - wall_x_m| < wall_thickness_m / 2`` (``wall_thickness_m`` in
    [1 cell, W/4]; ``wall_x_m`` in [thickness, W - thickness]) over the full height except
    cells whose centre has ``|y - gap_centre_y_m| <= gap_width_m / 2``; ``gap_centre_y_m``
    defaults to 0.75 H, so the
    straight line between the suggested poses (at y = H/2) is blocked. The wall is
    ``wall_height_m`` (default 3 m) of DSM above the DTM.

    Poses: start ``(wall_x - 0.3 W, H/2, 0)`` (clamped to >= 0.1 W), goal
    ``(wall_x + 0.3 W, H/2)`` (clamped to <= 0.9 W), gap centre ``(wall_x, gap_centre_y)``.
    Defaults: start (40, 100, 0), goal (160, 100), gap (100, 150), 10 m wide.
    """
    p = _wall_params(width_m, height_m, wall_x_m, gap_centre_y_m, gap_width_m,
                     wall_thickness_m, wall_height_m, resolution_m)
    X, Y = _grid("wall_with_gap", p["w"], p["h"], p["res"])
    wall = (np.abs(X - p["x"]) < 0.5 * p["t"]) & ~(np.abs(Y - p["gc"]) <= 0.5 * p["gw"])
    return _make_map("wall_with_gap", np.zeros(X.shape), p["res"], np.where(wall, p["wh"], 0.0))


def wall_with_gap_poses(*, width_m: float = 200.0, height_m: float = 200.0,
                        wall_x_m: float = 100.0, gap_centre_y_m: float | None = None,
                        gap_width_m: float = 10.0, wall_thickness_m: float = 4.0,
                        wall_height_m: float = 3.0, resolution_m: float = 1.0) -> dict[str, Any]:
    """Start/goal either side of the wall of :func:`wall_with_gap`, and the gap centre."""
    p = _wall_params(width_m, height_m, wall_x_m, gap_centre_y_m, gap_width_m,
                     wall_thickness_m, wall_height_m, resolution_m)
    w, h = p["w"], p["h"]
    return {"start": (max(p["x"] - 0.3 * w, 0.1 * w), 0.5 * h, 0.0),
            "goal": (min(p["x"] + 0.3 * w, 0.9 * w), 0.5 * h),
            "gap_xy": (p["x"], p["gc"]), "gap_width_m": p["gw"]}


# --------------------------------------------------------------------------------------------
# 3. quarry (Dolní Kounice)
# --------------------------------------------------------------------------------------------
_QUARRY_WALL_SHORT_M = 2.0  # wall-foot wiggle, ~5-10 m wavelength (rough faces)
_QUARRY_WALL_LONG_M = 1.0  # wall-foot wander, tens of metres
_QUARRY_WALL_NOISE_M = _QUARRY_WALL_SHORT_M + _QUARRY_WALL_LONG_M
_QUARRY_RIM_NOISE_M = 1.0
_QUARRY_FLOOR_NOISE_M = 0.4


def _wall_wiggle(seed: int, shape: tuple[int, int], res: float) -> np.ndarray:
    """Horizontal displacement (m, |.| <= _QUARRY_WALL_NOISE_M) of the benched wall profile.

    The short-wavelength part makes the contours of a wall face wiggle by a metre or two
    every few metres, tighter than the vehicle can turn, so no heading runs along a face
    for long: a vehicle model without a roll limit could otherwise climb a smooth steep face
    by traversing it almost along its contour.
    """
    rng = _rng(seed, _S_WALL)
    return _QUARRY_WALL_SHORT_M * _noise(rng, shape, 1.5 / res) \
        + _QUARRY_WALL_LONG_M * _noise(rng, shape, 8.0 / res)


def _quarry_layout(size_m: Any, pit_depth_m: Any, bench_height_m: Any, bench_width_m: Any,
                   wall_angle_deg: Any, ramp_grade_deg: Any, ramp_width_m: Any,
                   with_ramp: Any, resolution_m: Any) -> dict[str, Any]:
    func = "quarry"
    size = _num(func, "size_m", size_m, 240.0, 1500.0)
    res = _num(func, "resolution_m", resolution_m, *_RES_RANGE)
    depth = _num(func, "pit_depth_m", pit_depth_m, 5.0, 60.0)
    bh = _num(func, "bench_height_m", bench_height_m, 3.0, 30.0)
    bw = _num(func, "bench_width_m", bench_width_m, 0.0, 20.0)
    face = _num(func, "wall_angle_deg", wall_angle_deg, 30.0, 80.0)
    grade = _num(func, "ramp_grade_deg", ramp_grade_deg, 2.0, 9.0)
    rw = _num(func, "ramp_width_m", ramp_width_m, 8.0, 30.0)
    ramp = _bool(func, "with_ramp", with_ramp)
    f = size / 300.0
    benches = _Benches(bh, bw, face, depth)
    rect = (80 * f, 110 * f, 250 * f, 185 * f, 20 * f)
    x0, y0, x1, y1, r = rect
    lay: dict[str, Any] = {
        "size": size, "res": res, "depth": depth, "benches": benches, "rect": rect,
        "with_ramp": ramp, "floor_z": -depth,
        "start": (x1 - 14 * f, 0.5 * (y0 + y1), math.pi),
        "goal": (x1 - 15 * f, y1 + benches.top_offset_m + 25 * f),
    }
    _check_inside(func, "layout of the pit and its walls",
                  np.array([[x0 - benches.top_offset_m, y0 - benches.top_offset_m],
                            [x1 + benches.top_offset_m, y1 + benches.top_offset_m]]),
                  5.0, size, size, "raise size_m or lower pit_depth_m/bench_width_m")
    _check_inside(func, "goal", np.array([lay["goal"][:2]]), 5.0, size, size,
                  "raise size_m or lower pit_depth_m")
    x_foot = 160 * f
    lead = 30 * f
    rmp = _perimeter_ramp(func, rect, u_foot=x_foot - (x0 + r), direction=-1, benches=benches,
                          floor_z=-depth, grade_deg=grade, width_m=rw,
                          margin_m=_QUARRY_WALL_NOISE_M + _QUARRY_FLOOR_NOISE_M + 0.5,
                          lead_m=lead, end_z=_QUARRY_RIM_NOISE_M + 2.0)
    _check_inside(func, "ramp", rmp["xy"], rmp["half_width_m"] + 3.0, size, size,
                  "raise size_m, ramp_grade_deg or lower pit_depth_m")
    lay["ramp"] = rmp
    # obstacles: a band across the floor between the ramp's lead-in and the start
    lx = rmp["lead_start_xy"][0]
    lay["obstacle_region"] = (lx + 6 * f, y0 + 3, lay["start"][0] - 8 * f, y1 - 3)
    return lay


def quarry(*, size_m: float = 300.0, seed: int = 0, pit_depth_m: float = 20.0,
           bench_height_m: float = 10.0, bench_width_m: float = 6.0,
           wall_angle_deg: float = 75.0, ramp_grade_deg: float = 6.0, ramp_width_m: float = 12.0,
           with_ramp: bool = True, obstacle_count: int = 14, rim_tree_count: int = 10,
           resolution_m: float = 1.0) -> TerrainMap:
    """An open-pit quarry whose only way out is a side haul road (the paper's Dolní Kounice).

    Geometry for ``size_m = S`` (default 300 m, range [240, 1500]); ``f = S / 300``:

    * the rim (surrounding ground) is at z ≈ 0 (±1 m smooth undulation);
    * the pit floor is the rounded rectangle x ∈ [80f, 250f], y ∈ [110f, 185f] (corner radius
      20f) at z = -``pit_depth_m`` (default 20 m, ±0.4 m undulation, slopes of a few deg);
    * the walls are benched: faces of ``bench_height_m`` (10 m) at ``wall_angle_deg`` (75°,
      range [30, 80]) separated by flat berms ``bench_width_m`` (6 m) wide; with the
      defaults the wall is 11.4 m wide and 20 m high (overall ≈ 60°), far beyond the 9.58°
      the default vehicle can climb. The wall profile is displaced by up to ±3 m (rough,
      wiggling faces). Both matter for planners without a roll / steepest-slope limit,
      which only see the slope along the direction of travel: they can climb a smooth steep
      face by traversing it almost along its contour (the paper-mode Hybrid A* did so on
      60° faces with a gentler wiggle; it takes the ramp with these defaults);
    * the haul road (ramp) is a shelf ``ramp_width_m`` (12 m, >= 8) wide cut into the wall at
      ``ramp_grade_deg`` (6°, range [2, 9]) along its centreline: a 30f m lead-in on the
      floor from about (190f, 118f), the foot at x = 160f on the south wall, climbing west
      along the south wall, around the south-west corner and north up the west ("left")
      wall to the rim near the north-west corner (about 190 m of climb by default);
      cut faces rise at 50°. ``with_ramp=False`` leaves the pit closed (for tests);
    * up to ``obstacle_count`` (14; fewer if they do not fit) boulders/trees/sheds (DSM
      1.5-8 m high, radius 1-3.5 m, a third of them boxes) on the floor in the band
      x ∈ [lead-in + 6f, start - 8f] between the start and the ramp, at least 6 m apart so
      the way out passes between them;
      ``rim_tree_count`` (10) trees on the rim away from the goal and the road.

    The start (east end of the floor) has walls north, east and south of it. Poses
    (:func:`quarry_poses`): start ``(250f - 14f, 147.5f, pi)`` facing west, goal on the rim
    north of the start ``(235f, 185f + wall width + 25f)`` — with the defaults start
    (236, 147.5, π), goal (235, 221.4); the straight line is blocked by the north wall, the
    way is west between the obstacles, up the ramp and back east along the rim.
    """
    func = "quarry"
    seed = _seed(func, seed)
    oc = _int(func, "obstacle_count", obstacle_count, 0, 200)
    tc_count = _int(func, "rim_tree_count", rim_tree_count, 0, 500)
    lay = _quarry_layout(size_m, pit_depth_m, bench_height_m, bench_width_m, wall_angle_deg,
                         ramp_grade_deg, ramp_width_m, with_ramp, resolution_m)
    size, res, depth, benches, rect = (lay[k] for k in ("size", "res", "depth", "benches",
                                                        "rect"))
    X, Y = _grid(func, size, size, res)
    shape = X.shape
    sdf = _rrect_sdf(X, Y, rect)
    rim = _QUARRY_RIM_NOISE_M * _noise(_rng(seed, _S_RIM), shape, 25.0 / res)
    wall_shift = _wall_wiggle(seed, shape, res)
    floor_n = _QUARRY_FLOOR_NOISE_M * _noise(_rng(seed, _S_FLOOR), shape, 10.0 / res)
    rmp = lay["ramp"]
    if lay["with_ramp"]:
        # keep the floor exactly at the road's level around the ramp's foot and lead-in
        lead = rmp["xy"][rmp["s"] <= rmp["s_foot_m"] + 5.0]
        d_lead, _ = cKDTree(lead).query(np.column_stack([X.ravel(), Y.ravel()]))
        floor_n *= _smoothstep((d_lead.reshape(shape) - 10.0) / 25.0)
    z = np.minimum(rim, -depth + floor_n + benches.rise(sdf + wall_shift))
    if lay["with_ramp"]:
        z = _carve_road(z, X, Y, rmp["xy"], rmp["z"], rmp["half_width_m"],
                        math.tan(math.radians(50.0)), None)
    hw = rmp["half_width_m"]
    start, goal = lay["start"], lay["goal"]
    lx, ly = rmp["lead_start_xy"]
    keep = [(start[0], start[1], 8.0), (lx, ly, hw + 6.0)]
    keep += [(float(x), float(y), hw + 3.0) for x, y in rmp["xy"][::20]]
    xmin, ymin, xmax, ymax = lay["obstacle_region"]
    allowed = (X >= xmin) & (X <= xmax) & (Y >= ymin) & (Y <= ymax) & (sdf < -3.0)
    heights, placed = _place_obstacles(func, X, Y, allowed, oc, (1.0, 3.5), (1.5, 8.0),
                                       _rng(seed, _S_OBST), keep, 6.0, "mixed", strict=False)
    existing = [(p["x_m"], p["y_m"], p["radius_m"]) for p in placed]
    rim_ok = sdf > benches.top_offset_m + 6.0
    h2, _ = _place_obstacles(func, X, Y, rim_ok, tc_count, (1.5, 3.0), (5.0, 12.0),
                             _rng(seed, _S_OBST2), keep + [(goal[0], goal[1], 10.0)], 4.0,
                             "disc", existing, strict=False)
    return _make_map(f"quarry(seed={seed})", z, res, np.maximum(heights, h2))


def quarry_poses(*, size_m: float = 300.0, seed: int = 0, pit_depth_m: float = 20.0,
                 bench_height_m: float = 10.0, bench_width_m: float = 6.0,
                 wall_angle_deg: float = 75.0, ramp_grade_deg: float = 6.0,
                 ramp_width_m: float = 12.0, with_ramp: bool = True, obstacle_count: int = 14,
                 rim_tree_count: int = 10, resolution_m: float = 1.0) -> dict[str, Any]:
    """Start, goal and features of :func:`quarry` (same parameters; the layout ignores seed).

    Keys: ``start`` (x, y, psi) on the floor's east end facing west; ``goal`` (x, y) on the
    rim north of the start; ``floor_rect_m`` (x0, y0, x1, y1, corner r); ``floor_z_m``;
    ``rim_z_m`` (0); ``wall_width_m``; ``ramp_foot_xy`` (where the climb starts),
    ``ramp_lead_in_xy`` (floor end of the lead-in), ``ramp_top_xy`` (where the road reaches
    rim level), ``ramp_centreline_xy`` (N x 2 array, lead-in to daylight),
    ``ramp_centreline_z_m`` (design elevations), ``ramp_width_m``, ``ramp_climb_length_m``,
    ``obstacle_region_m`` (xmin, ymin, xmax, ymax).
    """
    lay = _quarry_layout(size_m, pit_depth_m, bench_height_m, bench_width_m, wall_angle_deg,
                         ramp_grade_deg, ramp_width_m, with_ramp, resolution_m)
    _seed("quarry", seed)
    rmp = lay["ramp"]
    return {
        "start": lay["start"], "goal": lay["goal"],
        "floor_rect_m": lay["rect"], "floor_z_m": lay["floor_z"], "rim_z_m": 0.0,
        "wall_width_m": lay["benches"].top_offset_m,
        "ramp_foot_xy": rmp["foot_xy"], "ramp_lead_in_xy": rmp["lead_start_xy"],
        "ramp_top_xy": rmp["top_xy"], "ramp_centreline_xy": rmp["xy"].copy(),
        "ramp_centreline_z_m": rmp["z"].copy(), "ramp_width_m": 2 * rmp["half_width_m"],
        "ramp_climb_length_m": rmp["climb_length_m"],
        "obstacle_region_m": lay["obstacle_region"],
    }


# --------------------------------------------------------------------------------------------
# 4. two pits joined by a narrow passage (Mokrá-Horákov)
# --------------------------------------------------------------------------------------------
def _two_pits_layout(size_m: Any, passage_width_m: Any, passage_bend_m: Any, pit_depth_m: Any,
                     floor_step_m: Any, exit_ramp: Any, resolution_m: Any) -> dict[str, Any]:
    func = "two_pits"
    size = _num(func, "size_m", size_m, 280.0, 1500.0)
    res = _num(func, "resolution_m", resolution_m, *_RES_RANGE)
    pw = _num(func, "passage_width_m", passage_width_m, max(4.0, 3 * res), 20.0)
    depth = _num(func, "pit_depth_m", pit_depth_m, 8.0, 40.0)
    step = _num(func, "floor_step_m", floor_step_m, 0.0, 0.5 * depth)
    ramp = _bool(func, "exit_ramp", exit_ramp)
    f = size / 300.0
    rect_a = (25 * f, 90 * f, 105 * f, 210 * f, 20 * f)
    rect_b = (175 * f, 90 * f, 245 * f, 210 * f, 20 * f)
    gap0, gap1 = rect_a[2], rect_b[0]
    gap = gap1 - gap0
    bend = 12.0 * f if passage_bend_m is None else passage_bend_m
    bend = _num(func, "passage_bend_m", bend, 0.0, 0.3 * gap)
    # S-bend: one full sine period across the gap, so the passage turns left, right, left
    curv = bend * (2 * math.pi / gap) ** 2
    if curv > 0 and 1.0 / curv < 0.5 * pw + 3.0:
        raise TerrainError(f"{func}: passage_bend_m={bend:g} bends the passage tighter than its "
                           f"width allows (radius {1 / curv:.1f} m); lower passage_bend_m "
                           f"or passage_width_m")
    yc = 0.5 * (rect_a[1] + rect_a[3])
    xs = np.arange(gap0 - 10 * f, gap1 + 10 * f + 0.125, 0.25)
    t = np.clip((xs - gap0) / gap, 0.0, 1.0)
    ys = yc + bend * np.sin(2 * math.pi * t)
    centre = np.column_stack([xs, ys])
    benches = _Benches(10.0, 6.0, 75.0, depth)
    floor_a, floor_b = -depth, -depth + step
    lay: dict[str, Any] = {
        "size": size, "res": res, "pw": pw, "depth": depth, "benches": benches,
        "rect_a": rect_a, "rect_b": rect_b, "floor_a": floor_a, "floor_b": floor_b,
        "passage_xy": centre, "passage_t": t, "exit_ramp": ramp,
        "start": (rect_a[0] + 20 * f, yc, 0.0),
        "goal": (rect_b[2] - 25 * f, rect_b[3] - 25 * f),
    }
    _check_inside(func, "layout of the pits and their walls",
                  np.array([[rect_a[0] - benches.top_offset_m, rect_a[1] - benches.top_offset_m],
                            [rect_b[2] + benches.top_offset_m, rect_b[3] + benches.top_offset_m]]),
                  3.0, size, size, "raise size_m or lower pit_depth_m")
    if ramp:
        x0, _, x1, _, r = rect_b
        w = x1 - x0 - 2 * r
        # foot on pit B's east wall 15f above its south-east corner, climbing north (ccw)
        rmp = _perimeter_ramp(func, rect_b, u_foot=w + 0.5 * math.pi * r + 15 * f, direction=1,
                              benches=benches, floor_z=floor_b, grade_deg=6.0, width_m=10.0,
                              margin_m=_QUARRY_WALL_NOISE_M + _QUARRY_FLOOR_NOISE_M + 0.5,
                              lead_m=25 * f, end_z=_QUARRY_RIM_NOISE_M + 2.0)
        _check_inside(func, "exit ramp", rmp["xy"], rmp["half_width_m"] + 3.0, size, size,
                      "raise size_m or lower pit_depth_m")
        lay["ramp"] = rmp
    return lay


def two_pits(*, size_m: float = 300.0, seed: int = 0, passage_width_m: float = 8.0,
             passage_bend_m: float | None = None, pit_depth_m: float = 20.0,
             floor_step_m: float = 3.0, exit_ramp: bool = True,
             resolution_m: float = 1.0) -> TerrainMap:
    """Two quarry pits joined only by a narrow bending passage (the paper's Mokrá-Horákov).

    Geometry for ``size_m = S`` (default 300, range [280, 1500]); ``f = S / 300``:

    * rim at z ≈ 0 (±1 m undulation);
    * pit A (west): floor x ∈ [25f, 105f], y ∈ [90f, 210f] (corner radius 20f) at
      z = -``pit_depth_m`` (20 m, ±0.4 m undulation);
    * pit B (east): floor x ∈ [175f, 245f], y ∈ [90f, 210f] at z = -pit_depth_m +
      ``floor_step_m`` (3 m higher);
    * walls: two benches (10 m faces at 75°, 6 m berms), too steep for any vehicle, with
      rough wiggling faces as in :func:`quarry` (11.4 m wide);
    * the passage: ``passage_width_m`` (8 m, range [4, 20]) wide at floor level, running from
      A's east edge (x = 105f, y = 150f) to B's west edge (x = 175f, y = 150f) along an S-bend
      ``y = 150f + passage_bend_m sin(2 pi (x - 105f) / 70f)`` (amplitude default 12f m,
      range [0, 21f]; curve radius >= 10 m by default: the vehicle must turn left, right,
      left). On the 1 m grid the cells touching the walls show steep slopes, so the strip
      of cells with slope <= 9° is about ``passage_width_m - 2`` m wide. Its floor ramps
      linearly from A's to B's level. The passage's walls are rock to the rim: it is the
      only drivable link between the pits;
    * ``exit_ramp`` (default on): a 10 m wide, 6° haul road from pit B's floor, with its
      foot on B's east wall near (250f, 125f), climbing north along the east wall and west
      along the north wall to the rim (pit A has no way out).

    Poses (:func:`two_pits_poses`): start in pit A ``(45f, 150f, 0)`` facing east; goal on
    the rim 15 m past the exit ramp's end (defaults: (152.1, 205.5), north of the passage:
    the way is through the passage, across pit B and up its ramp, as in the paper's Fig. 8;
    planned with the paper-mode Hybrid A* at 65 N·m: 135 s); ``goal_floor`` on pit B's floor
    ``(220f, 185f)`` (planned: 53 s through the passage).
    """
    func = "two_pits"
    seed = _seed(func, seed)
    lay = _two_pits_layout(size_m, passage_width_m, passage_bend_m, pit_depth_m, floor_step_m,
                           exit_ramp, resolution_m)
    size, res, benches = lay["size"], lay["res"], lay["benches"]
    X, Y = _grid(func, size, size, res)
    shape = X.shape
    pts = np.column_stack([X.ravel(), Y.ravel()])
    rim = _QUARRY_RIM_NOISE_M * _noise(_rng(seed, _S_RIM), shape, 25.0 / res)
    wall_shift = _wall_wiggle(seed, shape, res)
    floor_n = _QUARRY_FLOOR_NOISE_M * _noise(_rng(seed, _S_FLOOR), shape, 10.0 / res)
    d_pass, i_pass = cKDTree(lay["passage_xy"]).query(pts)
    d_pass = d_pass.reshape(shape)
    t_pass = lay["passage_t"][i_pass].reshape(shape)
    quiet = _smoothstep((d_pass - 0.5 * lay["pw"] - 8.0) / 20.0)  # no noise near the passage
    rmp = lay.get("ramp")
    if rmp is not None:
        lead = rmp["xy"][rmp["s"] <= rmp["s_foot_m"] + 5.0]
        d_lead, _ = cKDTree(lead).query(pts)
        quiet = quiet * _smoothstep((d_lead.reshape(shape) - 10.0) / 25.0)
    floor_n *= quiet
    z_a = lay["floor_a"] + floor_n + benches.rise(_rrect_sdf(X, Y, lay["rect_a"]) + wall_shift)
    z_b = lay["floor_b"] + floor_n + benches.rise(_rrect_sdf(X, Y, lay["rect_b"]) + wall_shift)
    level_p = lay["floor_a"] + (lay["floor_b"] - lay["floor_a"]) * t_pass
    # the passage's walls wiggle too, but only away from the passage, so its floor keeps
    # exactly passage_width_m
    e = d_pass - 0.5 * lay["pw"]
    z_p = level_p + benches.rise(e + np.abs(wall_shift) * _smoothstep(e / 2.0))
    z = np.minimum(np.minimum(rim, z_a), np.minimum(z_b, z_p))
    if rmp is not None:
        z = _carve_road(z, X, Y, rmp["xy"], rmp["z"], rmp["half_width_m"],
                        math.tan(math.radians(50.0)), None)
    return _make_map(f"two_pits(seed={seed})", z, res)


def two_pits_poses(*, size_m: float = 300.0, seed: int = 0, passage_width_m: float = 8.0,
                   passage_bend_m: float | None = None, pit_depth_m: float = 20.0,
                   floor_step_m: float = 3.0, exit_ramp: bool = True,
                   resolution_m: float = 1.0) -> dict[str, Any]:
    """Start, goal and features of :func:`two_pits` (same parameters; layout ignores seed).

    Keys: ``start`` (x, y, psi) in pit A; ``goal`` (x, y): ``goal_rim`` with the exit ramp,
    else ``goal_floor``; ``goal_floor`` (x, y) on pit B's floor; ``goal_rim`` (x, y) on the
    rim 15 m past the end of the exit ramp (only with ``exit_ramp``); ``pit_a_rect_m``,
    ``pit_b_rect_m`` (x0, y0, x1, y1, r); ``pit_a_floor_z_m``, ``pit_b_floor_z_m``;
    ``passage_entry_xy`` / ``passage_exit_xy`` (passage ends at A's and B's floor edges);
    ``passage_centreline_xy`` (N x 2, including 10f m into each pit); ``passage_width_m``;
    ``ramp_foot_xy``, ``ramp_top_xy``, ``ramp_centreline_xy`` (with ``exit_ramp``).
    """
    lay = _two_pits_layout(size_m, passage_width_m, passage_bend_m, pit_depth_m, floor_step_m,
                           exit_ramp, resolution_m)
    _seed("two_pits", seed)
    c = lay["passage_xy"]
    t = lay["passage_t"]
    out: dict[str, Any] = {
        "start": lay["start"], "goal": lay["goal"], "goal_floor": lay["goal"],
        "pit_a_rect_m": lay["rect_a"], "pit_b_rect_m": lay["rect_b"],
        "pit_a_floor_z_m": lay["floor_a"], "pit_b_floor_z_m": lay["floor_b"],
        "passage_entry_xy": tuple(float(v) for v in c[np.argmax(t > 0)]),
        "passage_exit_xy": tuple(float(v) for v in c[np.argmax(t >= 1.0)]),
        "passage_centreline_xy": c.copy(), "passage_width_m": lay["pw"],
    }
    rmp = lay.get("ramp")
    if rmp is not None:
        xy = rmp["xy"]
        direction = xy[-1] - xy[-40]
        direction = direction / max(float(np.hypot(*direction)), 1e-9)
        out.update({
            "ramp_foot_xy": rmp["foot_xy"], "ramp_top_xy": rmp["top_xy"],
            "ramp_centreline_xy": xy.copy(),
            "goal_rim": tuple(float(v) for v in xy[-1] + 15.0 * direction),
        })
        out["goal"] = out["goal_rim"]
    return out


# --------------------------------------------------------------------------------------------
# 5. gullied hill with a haul road and a switchback road (Jakubčovice torque sweep)
# --------------------------------------------------------------------------------------------
_HILL_NOISE_M = 0.3
_HILL_ROUND_M = 12.0  # length of the smooth slope onset at the top and the foot of the face
_GULLY_WAVELENGTH_M = 16.0
_GULLY_FADE_M = 20.0
_HAIRPIN_R_M = 9.0


def _hill_profile(d: np.ndarray, height: float, k: float) -> np.ndarray:
    """Height (m) at distance ``d`` (m) outside the summit plateau: the slope ramps from 0 to
    ``k`` over the first ``_HILL_ROUND_M``, stays ``k``, and ramps back to 0 at the foot."""
    rr = _HILL_ROUND_M
    plain = height / k - rr  # length of the constant-slope part
    dg = np.arange(0.0, plain + 2 * rr + 0.01, 0.01)
    slope = k * np.minimum.reduce([np.ones_like(dg), dg / rr, np.maximum(plain + 2 * rr - dg, 0)
                                   / rr])
    drop = np.concatenate([[0.0], np.cumsum(0.5 * (slope[1:] + slope[:-1]) * np.diff(dg))])
    drop *= height / drop[-1]
    return height - np.interp(np.maximum(d, 0.0), dg, drop, right=height)


def _face_length(height: float, k: float) -> float:
    return height / k + _HILL_ROUND_M


def _gullies(X: np.ndarray, Y: np.ndarray, rect: tuple[float, ...], d: np.ndarray,
             face_len: float, cross_slope: float) -> np.ndarray:
    """Fall-line gullies on the flanks of a hill around the rounded rectangle ``rect``.

    A sinusoid across the fall line (wavelength ~16 m, an integer number of periods on each
    edge and corner, so it is continuous) whose flanks slope at up to ``cross_slope`` (m/m)
    across the fall line; along the fall line the pattern is constant (it only fades in and
    out over 20 m at the top and the foot of the face), so straight up the fall line the
    slope is the face's. Zero on the plateau and the apron.
    """
    x0, y0, x1, y1, r = rect
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    hx, hy = 0.5 * (x1 - x0) - r, 0.5 * (y1 - y0) - r
    qx, qy = np.abs(X - cx) - hx, np.abs(Y - cy) - hy
    lam = _GULLY_WAVELENGTH_M
    a0 = cross_slope * lam / (2 * math.pi)
    n_x = max(1, round(2 * hx / lam))
    n_y = max(1, round(2 * hy / lam))
    n_c = max(1, round((r + 0.5 * face_len) * 0.5 * math.pi / lam))
    phase = np.zeros(X.shape)
    amp = np.zeros(X.shape)
    ns = (qx <= 0) & (qy > 0)  # north / south faces: along-edge coordinate is x
    phase[ns] = 2 * math.pi * n_x * ((X[ns] - cx) + hx) / (2 * hx)
    amp[ns] = a0 * (2 * hx / n_x) / lam
    ew = (qy <= 0) & (qx > 0)
    phase[ew] = 2 * math.pi * n_y * ((Y[ew] - cy) + hy) / (2 * hy)
    amp[ew] = a0 * (2 * hy / n_y) / lam
    cr = (qx > 0) & (qy > 0)  # corners: gullies fan out radially, amplitude ~ spacing
    ang = np.arctan2(qy[cr], qx[cr])
    phase[cr] = 2 * math.pi * n_c * ang / (0.5 * math.pi)
    amp[cr] = a0 * ((r + d[cr]) * 0.5 * math.pi / n_c) / lam
    fade = _smoothstep(d / _GULLY_FADE_M) * _smoothstep((face_len - d) / _GULLY_FADE_M)
    return amp * fade * np.sin(phase)


def _hill_layout(size_m: Any, hill_height_m: Any, face_slope_deg: Any, haul_road_grade_deg: Any,
                 switchback_grade_deg: Any, road_width_m: Any, gully_slope_deg: Any,
                 forest: Any, firebreak_width_m: Any, resolution_m: Any) -> dict[str, Any]:
    func = "switchback_hill"
    size = _num(func, "size_m", size_m, 240.0, 1500.0)
    res = _num(func, "resolution_m", resolution_m, *_RES_RANGE)
    height = _num(func, "hill_height_m", hill_height_m, 10.0, 60.0)
    face = _num(func, "face_slope_deg", face_slope_deg, 10.0, 22.0)
    haul = _num(func, "haul_road_grade_deg", haul_road_grade_deg, 2.0, 9.0)
    zig = _num(func, "switchback_grade_deg", switchback_grade_deg, 2.0, 9.0)
    rw = _num(func, "road_width_m", road_width_m, 6.0, 16.0)
    gully = _num(func, "gully_slope_deg", gully_slope_deg, 0.0, 25.0)
    wooded = _bool(func, "forest", forest)
    fbw = _num(func, "firebreak_width_m", firebreak_width_m, 4.0, 30.0)
    k = math.tan(math.radians(face))
    f = size / 300.0
    y_p = 0.62 * size
    plateau = (0.1 * size, y_p, 0.9 * size, 0.9 * size, 0.1 * size)
    face_len = _face_length(height, k)
    foot = y_p - face_len
    if foot < 40.0 * f:
        raise TerrainError(f"{func}: the hill does not fit: its face is {face_len:.0f} m long; "
                           f"raise size_m or face_slope_deg, or lower hill_height_m")
    xd = 0.5 * size
    return {
        "size": size, "res": res, "height": height, "k": k, "rw": rw,
        "gully": math.tan(math.radians(gully)), "plateau": plateau, "face_len": face_len,
        "forest": wooded, "firebreak": fbw,
        "face_foot_y": foot,
        "base": (xd, 0.5 * foot, 0.5 * math.pi), "summit": (xd, y_p + 15.0 * f),
        # east: the haul road (steeper, close to the direct line)
        "haul": {"grade": haul, "start": (0.6 * size, foot - 10.0 * f),
                 "leg_x": (0.6 * size, 0.86 * size), "first": 1},
        # west: the gentle switchback road (long zigzag)
        "zig": {"grade": zig, "start": (0.36 * size, foot - 10.0 * f),
                "leg_x": (0.1 * size, 0.36 * size), "first": -1},
    }


def _trace_switchback(z: np.ndarray, res: float, start: tuple[float, float],
                      leg_x: tuple[float, float], first: int, grade: float, top_z: float,
                      hairpin_r: float) -> tuple[np.ndarray, np.ndarray]:
    """Trace a graded switchback road up ``z`` from ``start`` (a flat point below the face).

    The road follows the ground uphill (heading north) where the ground is gentler than
    ``grade`` (m/m); on steeper ground it runs diagonally (legs) at exactly ``grade``,
    steering to keep its design elevation on the ground, and turns uphill in hairpins of
    radius ``hairpin_r`` at half the grade when a leg reaches an end of ``leg_x`` (first leg
    eastward if ``first`` > 0). Returns the centreline (N x 2) and its design elevation.
    """
    ds = 0.25
    beta = 0.06
    p = np.array(start, dtype=np.float64)
    zc = float(queries.elevation_at(z, res, p[0], p[1]))
    theta = 0.5 * math.pi
    sigma = 1 if first > 0 else -1  # -1 westward leg, +1 eastward leg
    turning = False
    xy, zs = [p.copy()], [zc]
    nrows, ncols = z.shape
    for _ in range(40000):
        zn = float(queries.elevation_at(z, res, p[0], p[1]))
        gx, gy = queries.gradient_at(z, res, p[0], p[1])
        big = math.hypot(gx, gy)
        phi = math.atan2(gy, gx) if big > 1e-9 else 0.5 * math.pi
        if turning:
            theta += sigma * ds / hairpin_r
            rise = 0.5 * grade * ds
            new = -sigma
            r = min(max(grade + beta * (zc - zn), 0.0), 0.999 * big) if big > grade else 0.0
            want = phi - new * math.acos(r / big) if big > grade else phi
            if math.remainder(want - theta, 2 * math.pi) * sigma <= 0.0:
                sigma = new
                turning = False
        elif big <= grade:
            want = 0.5 * math.pi  # gentle ground (apron, plateau): head north, up the face
            theta += max(-ds / hairpin_r, min(ds / hairpin_r, math.remainder(want - theta,
                                                                                2 * math.pi)))
            # the road rises with the ground, or catches up with it at the grade
            ahead = p + ds * np.array([math.cos(theta), math.sin(theta)])
            z_ahead = float(queries.elevation_at(z, res, ahead[0], ahead[1]))
            rise = min(max(z_ahead - zc, 0.0), grade * ds)
        else:
            r = min(max(grade + beta * (zc - zn), 0.0), 0.999 * big)
            want = phi - sigma * math.acos(r / big)
            theta += max(-ds / hairpin_r, min(ds / hairpin_r, math.remainder(want - theta,
                                                                                2 * math.pi)))
            rise = grade * ds
            if (sigma > 0 and p[0] >= leg_x[1]) or (sigma < 0 and p[0] <= leg_x[0]):
                turning = True
        p = p + ds * np.array([math.cos(theta), math.sin(theta)])
        zc += rise
        xy.append(p.copy())
        zs.append(zc)
        if not (0 <= p[0] < ncols * res and 0 <= p[1] < nrows * res):
            break
        if zc >= top_z - 0.05 and not turning:
            break
    # lead-out: straight on onto the plateau, rising at most at the grade until the road is
    # back on the ground (so it ends flush, without a step), and at least 15 m
    for n in range(int(60.0 / ds)):
        p = p + ds * np.array([math.cos(theta), math.sin(theta)])
        if not (0 <= p[0] < ncols * res and 0 <= p[1] < nrows * res):
            break
        gap = float(queries.elevation_at(z, res, p[0], p[1])) - zc
        zc += min(max(gap, 0.0), grade * ds)
        xy.append(p.copy())
        zs.append(zc)
        if n * ds >= 15.0 and abs(gap) < 0.05:
            break
    return np.array(xy), np.array(zs)


def _hill_build(lay: dict[str, Any], seed: int) -> dict[str, np.ndarray]:
    """The carved DTM and both roads' centrelines and design elevations."""
    size, res, height, k = lay["size"], lay["res"], lay["height"], lay["k"]
    X, Y = _grid("switchback_hill", size, size, res)
    d = np.maximum(_rrect_sdf(X, Y, lay["plateau"]), 0.0)
    smooth = _hill_profile(d, height, k)
    smooth = smooth + _HILL_NOISE_M * _noise(_rng(seed, _S_GROUND), X.shape, 15.0 / res)
    smooth = np.ascontiguousarray(smooth)
    z = smooth + _gullies(X, Y, lay["plateau"], d, lay["face_len"], lay["gully"])
    out: dict[str, np.ndarray] = {}
    for key in ("haul", "zig"):
        road = lay[key]
        g = math.tan(math.radians(road["grade"]))
        # traced on the gully-free ground; the cut/fill absorbs the gullies
        cxy, cz = _trace_switchback(smooth, res, road["start"], road["leg_x"], road["first"], g,
                                    height - 0.5, hairpin_r=_HAIRPIN_R_M)
        cxy, cz = _resample(cxy, cz, 0.25)
        z = _carve_road(z, X, Y, cxy, cz, 0.5 * lay["rw"], math.tan(math.radians(40.0)),
                        math.tan(math.radians(35.0)))
        out[key + "_xy"], out[key + "_z"] = cxy, cz
    out["z"] = z
    heights = np.zeros(X.shape)
    if lay["forest"]:
        # a closed canopy (as LiDAR sees a forest) on the flanks, cleared along the roads and
        # along the firebreak up the direct line
        pts = np.column_stack([X.ravel(), Y.ravel()])
        clear = 0.5 * lay["rw"] + 2.0
        d_roads = np.minimum(cKDTree(out["haul_xy"]).query(pts)[0],
                             cKDTree(out["zig_xy"]).query(pts)[0]).reshape(X.shape)
        wood = (d > 2.0) & (d < lay["face_len"] + 3.0) & (d_roads > clear) \
            & (np.abs(X - lay["base"][0]) > 0.5 * lay["firebreak"])
        canopy = 14.0 + 4.0 * _noise(_rng(seed, _S_OBST), X.shape, 4.0 / res)
        heights = np.where(wood, canopy, 0.0)
    out["heights"] = heights
    return out


def switchback_hill(*, size_m: float = 300.0, seed: int = 0, hill_height_m: float = 25.0,
                    face_slope_deg: float = 15.0, haul_road_grade_deg: float = 7.0,
                    switchback_grade_deg: float = 5.0, road_width_m: float = 10.0,
                    gully_slope_deg: float = 17.0, forest: bool = True,
                    firebreak_width_m: float = 8.0, resolution_m: float = 1.0) -> TerrainMap:
    """A forested hill too steep to climb directly, with two graded roads (Jakubčovice).

    Built for the paper's torque sweep. With the default vehicle's dynamics the time to
    climb a height hardly depends on the grade between 5° and 7.5° (speed x sin(grade) is
    flat there), and a smooth face can be climbed diagonally at any torque; so, as in real
    DSM data of a wooded hill, the flanks carry a closed forest canopy (obstacles) except
    along the roads and a firebreak up the direct line, and they are gullied. Then:

    * the **firebreak** (``firebreak_width_m``, 8 m) runs straight up the 15° face: only a
      strong vehicle climbs it (a >2x torque, 143 N·m, vehicle climbs ~30°); planned with
      the paper-mode Hybrid A* it goes straight up (34 s);
    * the **haul road** east of the direct line at ``haul_road_grade_deg`` (7°: needs
      ~54 N·m): the default 65 N·m vehicle takes it (planned: 117 s); a weaker one
      zigzags across its width (planned at 50 N·m: 224 s; at 42 N·m, which climbs 4.1°,
      a long zigzag up the haul road, 415 s);
    * the **switchback** road west of it at ``switchback_grade_deg`` (5°: needs ~46 N·m
      to drive straight along), a long zigzag of its own.

    Geometry for ``size_m = S`` (default 300, range [240, 1500]), ``f = S / 300``:

    * flat apron south of the hill at z ≈ 0;
    * summit plateau: the rounded rectangle x ∈ [0.1S, 0.9S], y ∈ [0.62S, 0.9S] (corner
      radius 0.1S) at z = ``hill_height_m`` (25 m, range [10, 60]); every flank falls away
      with a slope that eases in over 12 m, holds ``face_slope_deg`` (15°, range [10, 22])
      and eases out over 12 m to the foot at y = 0.62S - (25 / tan 15° + 12) ≈ 80.7 m;
      ±0.3 m smooth undulation;
    * fall-line gullies (wavelength ~16 m) whose flanks slope at up to ``gully_slope_deg``
      (17°, 0 disables, range [0, 25]) across the fall line; they fade out 20 m from the
      plateau edge and the foot, and do not change the slope straight up the fall line;
    * ``forest`` (default on): DSM canopy 10-18 m high over the flanks (from 2 m outside the
      plateau edge to 3 m past the foot), cleared within ``road_width_m / 2 + 2`` m of the
      roads' centrelines and ``firebreak_width_m / 2`` of the direct line's x;
    * the direct line from the base ``(0.5S, foot / 2)`` due north to the summit point
      ``(0.5S, 0.62S + 15f)`` climbs at up to ``face_slope_deg`` (≈15-16°): more than the
      default vehicle's 9.58°, well within the ~30° that 143 N·m climbs. No road crosses it;
    * both roads are ``road_width_m`` (10 m) wide, flat across, cut/filled into the flank
      (cut 40°, fill 35°), with 9 m centreline-radius hairpins at half the road's grade
      (their inner edges are steeper than the grade). The haul road starts on the apron at
      ``(0.6S, foot - 10f)`` and climbs in legs between x = 0.6S and 0.86S (first leg east);
      the switchback starts at ``(0.36S, foot - 10f)`` with legs between x = 0.1S and
      0.36S (first leg west). Both end 15 m onto the plateau.

    Poses (:func:`switchback_hill_poses`): start at the base facing north, goal at the
    summit point — defaults start (150, 40.4, π/2), goal (150, 201); haul road foot
    (180, 70.7), switchback foot (108, 70.7).
    """
    func = "switchback_hill"
    seed = _seed(func, seed)
    lay = _hill_layout(size_m, hill_height_m, face_slope_deg, haul_road_grade_deg,
                       switchback_grade_deg, road_width_m, gully_slope_deg, forest,
                       firebreak_width_m, resolution_m)
    built = _hill_build(lay, seed)
    return _make_map(f"switchback_hill(seed={seed})", built["z"], lay["res"], built["heights"])


def switchback_hill_poses(*, size_m: float = 300.0, seed: int = 0, hill_height_m: float = 25.0,
                          face_slope_deg: float = 15.0, haul_road_grade_deg: float = 7.0,
                          switchback_grade_deg: float = 5.0, road_width_m: float = 10.0,
                          gully_slope_deg: float = 17.0, forest: bool = True,
                          firebreak_width_m: float = 8.0, resolution_m: float = 1.0,
                          ) -> dict[str, Any]:
    """Start, goal and features of :func:`switchback_hill` (same parameters).

    Keys: ``start`` (x, y, psi) the base, facing the summit; ``goal`` (x, y) the summit
    point; ``direct_line_xy`` ((x0, y0), (x1, y1)) base to summit; ``plateau_rect_m``;
    ``summit_z_m``; ``face_foot_y_m``; for ``haul_road`` and ``switchback`` each:
    ``<road>_foot_xy``, ``<road>_top_xy``, ``<road>_centreline_xy`` (N x 2),
    ``<road>_centreline_z_m`` (design elevation), ``<road>_grade_deg``; ``road_width_m``.
    The roads are traced on the seeded ground, so they depend (slightly) on ``seed``.
    """
    seed = _seed("switchback_hill", seed)
    lay = _hill_layout(size_m, hill_height_m, face_slope_deg, haul_road_grade_deg,
                       switchback_grade_deg, road_width_m, gully_slope_deg, forest,
                       firebreak_width_m, resolution_m)
    built = _hill_build(lay, seed)
    base, summit = lay["base"], lay["summit"]
    out: dict[str, Any] = {
        "start": base, "goal": summit,
        "direct_line_xy": ((base[0], base[1]), summit),
        "plateau_rect_m": lay["plateau"], "summit_z_m": lay["height"],
        "face_foot_y_m": lay["face_foot_y"], "road_width_m": lay["rw"],
    }
    for key, name in (("haul", "haul_road"), ("zig", "switchback")):
        cxy = built[key + "_xy"]
        out.update({
            f"{name}_foot_xy": lay[key]["start"],
            f"{name}_top_xy": tuple(float(v) for v in cxy[-1]),
            f"{name}_centreline_xy": cxy, f"{name}_centreline_z_m": built[key + "_z"],
            f"{name}_grade_deg": lay[key]["grade"],
        })
    return out


# --------------------------------------------------------------------------------------------
# 7. smoke test terrain
# --------------------------------------------------------------------------------------------
def _smoke_check(size_m: Any, seed: Any, resolution_m: Any) -> tuple[float, int, float]:
    func = "smoke"
    size = _num(func, "size_m", size_m, 30.0, 200.0)
    seed = _seed(func, seed)
    res = _num(func, "resolution_m", resolution_m, *_RES_RANGE)
    return size, seed, res


def smoke(*, size_m: float = 60.0, seed: int = 0, resolution_m: float = 1.0) -> TerrainMap:
    """A small gentle terrain with two obstacles, for quick end-to-end checks.

    ``size_m = S`` (default 60, range [30, 200]) square; ``f = S / 60``. Ground: a 2° rise
    to the east plus a 1 m mound centred (20f, 45f) (σ 12f m) and ±0.15 m noise — slopes
    stay below ~6°. Obstacles (DSM): a 3 m high shed, the box x ∈ [27f, 33f],
    y ∈ [24f, 36f], sitting on the straight line start-goal, and a 6 m tree of radius 2f at
    (44f, 18f). Poses (:func:`smoke_poses`): start (8f, 30f, 0) facing east, goal (52f, 30f).
    """
    size, seed, res = _smoke_check(size_m, seed, resolution_m)
    f = size / 60.0
    X, Y = _grid("smoke", size, size, res)
    z = X * math.tan(math.radians(2.0)) \
        + 1.0 * np.exp(-((X - 20 * f) ** 2 + (Y - 45 * f) ** 2) / (2 * (12 * f) ** 2)) \
        + 0.15 * _noise(_rng(seed, _S_GROUND), X.shape, 8.0 / res)
    shed = (np.abs(X - 30 * f) <= 3 * f) & (np.abs(Y - 30 * f) <= 6 * f)
    tree = np.hypot(X - 44 * f, Y - 18 * f) <= 2 * f
    heights = np.where(shed, 3.0, 0.0) + np.where(tree, 6.0, 0.0)
    return _make_map(f"smoke(seed={seed})", z, res, heights)


def smoke_poses(*, size_m: float = 60.0, seed: int = 0, resolution_m: float = 1.0
                ) -> dict[str, Any]:
    """Start/goal of :func:`smoke` either side of the shed."""
    size, _, _ = _smoke_check(size_m, seed, resolution_m)
    f = size / 60.0
    return {"start": (8 * f, 30 * f, 0.0), "goal": (52 * f, 30 * f),
            "shed_rect_m": (27 * f, 24 * f, 33 * f, 36 * f), "tree_xy": (44 * f, 18 * f),
            "tree_radius_m": 2 * f}


# --------------------------------------------------------------------------------------------
# 8. a road around a mud field (surface layers)
# --------------------------------------------------------------------------------------------
def _road_and_mud_params(width_m: Any, height_m: Any, road_width_m: Any, mud_margin_m: Any,
                         resolution_m: Any) -> dict[str, float]:
    func = "road_and_mud"
    w, h, res = _check_box(func, width_m, height_m, resolution_m, lo=40.0)
    rw = _num(func, "road_width_m", road_width_m, 3.0, 0.1 * min(w, h))
    mm = _num(func, "mud_margin_m", mud_margin_m, 2.0 * rw, 0.3 * w)
    return {"w": w, "h": h, "res": res, "rw": rw, "mm": mm}


def road_and_mud(*, width_m: float = 200.0, height_m: float = 120.0,
                 road_width_m: float = 6.0, mud_margin_m: float = 40.0,
                 resolution_m: float = 1.0) -> TerrainMap:
    """A flat field whose straight line from start to goal crosses a mud field, and a longer
    road around it: the case for surface layers (:mod:`ompl_terrain.terrain.surfaces`).

    A road ``road_width_m`` wide (in [3 m, a tenth of the smaller side]) runs as a U: north
    along ``x = 0.1 W``, east along ``y = H - 2 road widths``, and south along
    ``x = 0.9 W``. Mud fills ``mud_margin_m <= x <= W - mud_margin_m`` (``mud_margin_m`` in
    [2 road widths, 0.3 W]) from the south edge up to the road; the rest is ``ground`` (the
    vehicle's own surface). The DTM is flat (z = 0), so only the surfaces differ.

    At the default vehicle (the paper's torque and ξ for ``ground``, the default classes'
    values for ``road`` and ``mud``, :data:`~ompl_terrain.terrain.surfaces.DEFAULT_CLASSES`)
    the flat-ground terminal speeds are 4.95 m/s on the road, 4.02 on ground and 1.21 in the
    mud: the 280 m road beats the 160 m straight line, and a detour on the ground north of
    the road is slower than the road.

    Poses: start ``(0.1 W, 0.4 H, 0)`` on the road's western leg, goal ``(0.9 W, 0.4 H)`` on
    its eastern one. Defaults: start (20, 48, 0), goal (180, 48); mud 40 <= x <= 160.
    """
    from ompl_terrain.terrain.surfaces import DEFAULT_CLASSES, SurfaceLayer

    p = _road_and_mud_params(width_m, height_m, road_width_m, mud_margin_m, resolution_m)
    X, Y = _grid("road_and_mud", p["w"], p["h"], p["res"])
    road = _road_and_mud_road(X, Y, p)
    road_y = p["h"] - 2.0 * p["rw"]
    mud = (X >= p["mm"]) & (X <= p["w"] - p["mm"]) & (Y < road_y - 0.5 * p["rw"]) & ~road
    names = [c.name for c in DEFAULT_CLASSES]
    codes = np.zeros(X.shape, dtype=np.uint8)
    codes[mud] = names.index("mud")
    codes[road] = names.index("road")
    terrain = _make_map("road_and_mud", np.zeros(X.shape), p["res"])
    return terrain.with_surfaces(SurfaceLayer(codes, DEFAULT_CLASSES))


def _road_and_mud_road(X: np.ndarray, Y: np.ndarray, p: dict[str, float]) -> np.ndarray:
    half = 0.5 * p["rw"]
    road_y = p["h"] - 2.0 * p["rw"]
    west, east = 0.1 * p["w"], 0.9 * p["w"]
    legs = ((np.abs(X - west) <= half) | (np.abs(X - east) <= half)) & (Y <= road_y + half)
    top = (np.abs(Y - road_y) <= half) & (X >= west - half) & (X <= east + half)
    return legs | top


def road_and_mud_poses(*, width_m: float = 200.0, height_m: float = 120.0,
                       road_width_m: float = 6.0, mud_margin_m: float = 40.0,
                       resolution_m: float = 1.0) -> dict[str, Any]:
    """Start and goal on the road's two legs of :func:`road_and_mud`, and the mud's x range."""
    p = _road_and_mud_params(width_m, height_m, road_width_m, mud_margin_m, resolution_m)
    w, h = p["w"], p["h"]
    return {"start": (0.1 * w, 0.4 * h, 0.0), "goal": (0.9 * w, 0.4 * h),
            "mud_x_m": (p["mm"], w - p["mm"]), "road_y_m": h - 2.0 * p["rw"]}


# --------------------------------------------------------------------------------------------
# registry
# --------------------------------------------------------------------------------------------
GENERATORS: dict[str, Callable[..., TerrainMap]] = {
    "flat": flat,
    "tilted_plane": tilted_plane,
    "wall_with_gap": wall_with_gap,
    "quarry": quarry,
    "two_pits": two_pits,
    "switchback_hill": switchback_hill,
    "smoke": smoke,
    "road_and_mud": road_and_mud,
}
"""Name -> generator, for scenario files (``scatter_obstacles`` modifies a map, so it is not
here)."""

POSES: dict[str, Callable[..., dict[str, Any]]] = {
    "flat": flat_poses,
    "tilted_plane": tilted_plane_poses,
    "wall_with_gap": wall_with_gap_poses,
    "quarry": quarry_poses,
    "two_pits": two_pits_poses,
    "switchback_hill": switchback_hill_poses,
    "smoke": smoke_poses,
    "road_and_mud": road_and_mud_poses,
}
"""Name -> companion returning the suggested ``start``/``goal`` and feature coordinates."""


def _lookup(name: Any, table: dict[str, Callable[..., Any]], params: dict[str, Any]
            ) -> Callable[..., Any]:
    if not isinstance(name, str) or name not in table:
        raise TerrainError(f"unknown synthetic terrain {name!r}; available: "
                           f"{', '.join(sorted(table))}")
    fn = table[name]
    allowed = [p for p in inspect.signature(fn).parameters]
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise TerrainError(f"synthetic terrain {name!r}: unknown parameter(s) "
                           f"{', '.join(unknown)}; allowed: {', '.join(allowed)}")
    return fn


def generate(name: str, **params: Any) -> TerrainMap:
    """Build the synthetic terrain ``name`` (a key of ``GENERATORS``) with ``params``.

    Raises TerrainError for an unknown name (listing the available ones), for unknown
    parameters (naming them and the allowed ones) and for out-of-range values.
    """
    return _lookup(name, GENERATORS, params)(**params)


def poses(name: str, **params: Any) -> dict[str, Any]:
    """Suggested ``start`` (x, y, psi) / ``goal`` (x, y) and features of terrain ``name``.

    Takes exactly the parameters of ``generate(name, ...)``.
    """
    return _lookup(name, POSES, params)(**params)
