"""Terrain from irregular LiDAR points: XYZ text or LAS/LAZ, gridded over a Delaunay TIN.

* **DTM**: linear interpolation over the Delaunay triangulation of the ground points (LAS
  class 2; all points, with a warning, when there are none), sampled at cell centres.
  Cells whose centre lies outside the ground points' convex hull are invalid. Points that
  share an (x, y) are merged into one at their **mean** elevation before triangulating.
* **DSM**: the highest return in each cell (noise classes 7 and 18 excluded), holes filled
  from the DTM; obstacles are then classified as for rasters.

Grid alignment (``align``): ``"extent"`` (default) puts the west edge at the points' min x
and the north edge at their max y, and extends south/east to cover every point; this is the
lattice of the reference rasters in the project's data folder. ``"resolution"`` snaps the
lattice to multiples of the resolution (``floor(min / res) * res``), so separately gridded
tiles line up. ``(x, y)`` puts the lattice through that world corner (e.g. another raster's
``(left, top)``).
"""

from __future__ import annotations

import io
import math
import os
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ompl_terrain.errors import TerrainError
from ompl_terrain.terrain.budget import check_cells
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.terrain.obstacles import classify_obstacles
from ompl_terrain.terrain.raster import check_crs

if TYPE_CHECKING:
    import laspy
    from laspy.vlrs.vlrlist import VLRList
    from rasterio.crs import CRS
from ompl_terrain.terrain.sanity import mark_implausible

GROUND_CLASS = 2
NOISE_CLASSES = (7, 18)
_EPS = 1e-9  # cell units: a point this close to a lattice line counts as on it
Align = str | tuple[float, float]


# --- reading ----------------------------------------------------------------------------
def read_xyz(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """``(xyz, classes)`` from a text file of ``x y z [class]`` lines (m).

    Fields are separated by whitespace or commas; ``#`` starts a comment; one non-numeric
    header line (e.g. ``x,y,z``) is skipped. ``classes`` is None without a fourth column.
    """
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise TerrainError(f"cannot read point file {path}: {exc}") from exc
    lines = [ln.split("#", 1)[0].replace(",", " ").strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln]
    if lines:
        try:
            [float(v) for v in lines[0].split()]
        except ValueError:
            lines = lines[1:]  # a header line
    if not lines:
        raise TerrainError(f"point file {path} is empty (no x y z line)")
    try:
        table = np.loadtxt(io.StringIO("\n".join(lines)), dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise TerrainError(f"point file {path}: cannot parse 'x y z [class]' lines: {exc}") \
            from exc
    if table.shape[1] < 3:
        raise TerrainError(f"point file {path}: need at least 3 columns (x y z), "
                           f"got {table.shape[1]}")
    classes = None
    if table.shape[1] >= 4:
        cls = table[:, 3]
        if not np.all(np.isfinite(cls) & (cls == np.round(cls))):
            raise TerrainError(f"point file {path}: the 4th column (class) must hold integers")
        classes = cls.astype(np.int64)
    return table[:, :3], classes


def read_las(path: Path) -> tuple[np.ndarray, np.ndarray | None, str | None]:
    """``(xyz, classes, crs)`` from a LAS/LAZ file; ``crs`` is None when the file has none."""
    import laspy

    try:
        las = laspy.read(path)
    except Exception as exc:  # laspy raises assorted types for corrupt files
        raise TerrainError(f"cannot read LAS/LAZ file {path}: {exc}") from exc
    xyz = np.column_stack([np.asarray(las.x), np.asarray(las.y), np.asarray(las.z)])
    classes = np.asarray(las.classification, dtype=np.int64)
    return xyz.astype(np.float64), classes, las_crs(las.header)


def las_crs(header: laspy.LasHeader) -> str | None:
    """CRS of a LAS header as WKT or ``EPSG:n``: ``parse_crs()`` (needs pyproj), else its WKT or
    EPSG GeoKeys.

    Like laspy, the WKT VLR is preferred when the header's global-encoding WKT bit is set,
    the GeoTIFF keys otherwise; each falls back to the other.
    """
    try:
        crs = header.parse_crs()
        if crs is not None:
            return crs.to_wkt()
    except Exception:  # pyproj missing or an unparseable VLR: fall back below
        pass
    wkt_first = bool(getattr(getattr(header, "global_encoding", None), "wkt", False))
    readers = (_las_wkt, _las_geokeys) if wkt_first else (_las_geokeys, _las_wkt)
    for reader in readers:
        crs = reader(header.vlrs)
        if crs is not None:
            return crs
    return None


def _las_wkt(vlrs: VLRList) -> str | None:
    """OGC WKT from a record-2112 VLR (LASF_Projection, or liblas's copy)."""
    for vlr in vlrs:
        if getattr(vlr, "record_id", None) == 2112:
            raw = getattr(vlr, "string", None) or getattr(vlr, "record_data", b"")
            wkt = raw.decode("utf-8", "ignore") if isinstance(raw, bytes) else str(raw)
            wkt = wkt.strip("\x00 \n")
            if wkt:
                return wkt
    return None


def _las_geokeys(vlrs: VLRList) -> str | None:
    """``EPSG:n`` from ProjectedCSTypeGeoKey (3072), else GeographicTypeGeoKey (2048)."""
    keys = {k.id: k.value_offset for v in vlrs for k in getattr(v, "geo_keys", [])}
    for key_id in (3072, 2048):
        code = keys.get(key_id, 0)
        if 0 < code < 32767:  # 32767 = user-defined, not an EPSG code
            return f"EPSG:{code}"
    return None


# --- gridding ---------------------------------------------------------------------------
def dedupe_xy(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, ...]:
    """Merge points with identical ``(x, y)`` into one at their mean ``z`` (m)."""
    xy = np.column_stack([x, y])
    uniq, inverse, counts = np.unique(xy, axis=0, return_inverse=True, return_counts=True)
    if len(uniq) == len(xy):
        return x, y, z
    zsum = np.bincount(inverse.ravel(), weights=z, minlength=len(uniq))
    return uniq[:, 0], uniq[:, 1], zsum / counts


def grid_tin(x: np.ndarray, y: np.ndarray, z: np.ndarray, resolution_m: float,
             origin: tuple[float, float], shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Linear TIN interpolation of points at the cell centres of a south-up grid.

    ``origin`` is the grid's lower-left corner and ``x, y`` are in the same frame (m). The
    centre of cell ``(i, j)`` is ``origin + ((j + .5) res, (i + .5) res)``. Returns
    ``(z_grid, valid)``: NaN / False outside the convex hull. Duplicate (x, y) are averaged.
    Raises :class:`TerrainError` on fewer than 3 points or collinear points.
    """
    x0, y0 = origin
    lx, ly, lz = dedupe_xy(np.asarray(x, float) - x0, np.asarray(y, float) - y0,
                           np.asarray(z, float))
    if len(lx) < 3:
        raise TerrainError(f"need at least 3 distinct ground points to triangulate, got {len(lx)}")
    # Imported here: scipy.interpolate takes half a second, and only point files need it.
    from scipy.interpolate import LinearNDInterpolator
    from scipy.spatial import Delaunay, QhullError

    try:
        tri = Delaunay(np.column_stack([lx, ly]))
    except QhullError as exc:
        raise TerrainError("ground points are collinear or degenerate: no triangulation "
                           f"({str(exc).splitlines()[0] if str(exc) else 'QhullError'})") from exc
    rows, cols = shape
    cx = (np.arange(cols) + 0.5) * resolution_m
    cy = (np.arange(rows) + 0.5) * resolution_m
    gx, gy = np.meshgrid(cx, cy)
    zi = LinearNDInterpolator(tri, lz, fill_value=np.nan)(gx, gy)
    return zi, np.isfinite(zi)


def grid_max(x: np.ndarray, y: np.ndarray, z: np.ndarray, resolution_m: float,
             origin: tuple[float, float], shape: tuple[int, int]) -> np.ndarray:
    """Per-cell maximum of ``z`` (m) on a south-up grid; NaN where a cell has no point.

    Points are binned as GDAL bins them into a north-up raster (``rasterio``'s ``rowcol``):
    a point on a vertical cell edge belongs to the eastern cell, on a horizontal edge to the
    southern one. Points on the grid's outer edges count in the outermost cells; points
    outside the grid are ignored.
    """
    rows, cols = shape
    top = origin[1] + rows * resolution_m
    j = np.floor((np.asarray(x, float) - origin[0]) / resolution_m + _EPS).astype(np.int64)
    k = np.floor((top - np.asarray(y, float)) / resolution_m + _EPS).astype(np.int64)
    j[j == cols] = cols - 1
    k[k == rows] = rows - 1
    inside = (k >= 0) & (k < rows) & (j >= 0) & (j < cols)
    out = np.full(rows * cols, -np.inf)
    np.maximum.at(out, (rows - 1 - k[inside]) * cols + j[inside], np.asarray(z, float)[inside])
    out[np.isinf(out)] = np.nan
    return out.reshape(rows, cols)


def grid_geometry(x: np.ndarray, y: np.ndarray, resolution_m: float,
                  align: Align = "extent") -> tuple[tuple[float, float], tuple[int, int]]:
    """``((origin_x, origin_y), (rows, cols))`` of a grid covering every point (m)."""
    xmin, xmax, ymin, ymax = float(x.min()), float(x.max()), float(y.min()), float(y.max())
    if isinstance(align, str):
        if align == "extent":
            ax, ay = xmin, ymax
        elif align == "resolution":
            ax, ay = 0.0, 0.0
        else:
            raise TerrainError(f"align must be 'extent', 'resolution' or (x, y), got {align!r}")
    else:
        try:
            ax, ay = (float(v) for v in align)
        except (TypeError, ValueError) as exc:
            raise TerrainError(f"align must be 'extent', 'resolution' or (x, y), "
                               f"got {align!r}") from exc
    r = resolution_m
    x0 = ax + math.floor((xmin - ax) / r + _EPS) * r
    x1 = ax + math.ceil((xmax - ax) / r - _EPS) * r
    y0 = ay + math.floor((ymin - ay) / r + _EPS) * r
    y1 = ay + math.ceil((ymax - ay) / r - _EPS) * r
    cols = max(round((x1 - x0) / r), 1)
    rows = max(round((y1 - y0) / r), 1)
    return (x0, y0), (rows, cols)


# --- loading ----------------------------------------------------------------------------
def load_points(
    path: str | os.PathLike[str],
    *,
    resolution_m: float = 1.0,
    dsm: bool = True,
    obstacle_tolerance_m: float = 0.5,
    min_obstacle_area_m2: float = 0.0,
    inflation_radius_m: float = 0.0,
    crs: CRS | str | None = None,
    align: Align = "extent",
    max_cells: int | None = None,
) -> TerrainMap:
    """Grid a point file (``.xyz/.txt/.csv`` or ``.las/.laz``) into a :class:`TerrainMap`.

    ``resolution_m``: cell size (m). ``dsm``: also build the per-cell-maximum surface and
    classify obstacles from it (see :mod:`ompl_terrain.terrain.obstacles`); otherwise the
    map has no obstacles. ``crs`` overrides the file's CRS (LAS header); text files have
    none, so a warning says metres are assumed unless ``crs`` is given. ``align``: see the
    module docstring. ``max_cells`` bounds the grid's cells, checked before it is allocated
    (default :func:`ompl_terrain.terrain.budget.default_cell_budget`).
    """
    path = Path(path)
    res = float(resolution_m)
    if not (math.isfinite(res) and res > 0.0):
        raise TerrainError(f"{path}: resolution must be > 0 m, got {resolution_m}")
    if not path.is_file():
        raise TerrainError(f"point file {path} does not exist or is not a file")
    if path.suffix.lower() in (".las", ".laz"):
        xyz, classes, file_crs = read_las(path)
    else:
        (xyz, classes), file_crs = read_xyz(path), None
    if len(xyz) == 0:
        raise TerrainError(f"point file {path} holds no points")
    bad = ~np.isfinite(xyz).all(axis=1)
    if bad.any():
        raise TerrainError(f"point file {path}: {int(bad.sum())} point(s) with NaN or infinite "
                           f"coordinates, first at point index {int(np.argmax(bad))}")
    map_crs = check_crs(crs if crs is not None else file_crs, str(path))

    ground = classes == GROUND_CLASS if classes is not None else None
    if ground is None or not ground.any():
        why = "no classification" if classes is None else "no ground (class 2) points"
        warnings.warn(f"{path}: {why}; triangulating all {len(xyz)} points as ground",
                      UserWarning, stacklevel=2)
        ground = np.ones(len(xyz), dtype=bool)
    x, y, z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    origin, shape = grid_geometry(x, y, res, align)
    check_cells(path, shape[0], shape[1], max_cells)
    try:
        dtm, valid = grid_tin(x[ground], y[ground], z[ground], res, origin, shape)
        valid = mark_implausible(dtm, valid, res, str(path))
    except TerrainError as exc:
        raise TerrainError(f"point file {path}: {exc}") from exc
    if not valid.any():
        raise TerrainError(f"point file {path}: no cell centre inside the ground points' hull "
                           f"at {res} m resolution; use a finer resolution")
    obstacle = np.zeros(shape, dtype=bool)
    surface = None
    if dsm:
        keep = ~np.isin(classes, NOISE_CLASSES) if classes is not None else slice(None)
        surface = grid_max(x[keep], y[keep], z[keep], res, origin, shape)
        surface = np.where(np.isfinite(surface), surface, dtm)
        obstacle = classify_obstacles(dtm, surface, valid, res, tolerance_m=obstacle_tolerance_m,
                                      min_area_m2=min_obstacle_area_m2,
                                      inflation_radius_m=inflation_radius_m)
        surface = np.where(valid, surface, np.nan)
    try:
        return TerrainMap(elevation_m=dtm, obstacle=obstacle, valid=valid, resolution_m=res,
                          origin_x_m=origin[0], origin_y_m=origin[1], crs=map_crs,
                          surface_m=surface, name=path.stem)
    except TerrainError as exc:  # e.g. fewer than 2 x 2 cells at this resolution
        raise TerrainError(f"point file {path}: {exc}") from exc
