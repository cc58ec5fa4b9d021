"""Surface classes: what the ground of each cell is made of (issue 18, first part).

The layer type, :class:`SurfaceLayer` (a class code per cell and the :class:`SurfaceClass`
table the codes index: each class's rolling resistance, tyre–ground friction and speed cap,
class 0 the vehicle's own ``ground``), is :mod:`ompl_terrain.terrain.surface_layer`'s; this
module builds layers from data.

Where the classes come from:

* :func:`surfaces_from_heights`: a rule on the DSM − DTM height of each cell (between
  ``low_vegetation_m`` and the obstacle tolerance: low vegetation or rubble);
* :func:`surfaces_from_las`: the ASPRS classification codes of a LAS/LAZ point cloud, the
  share of each class's points per cell, and the cell's class by majority;
* :func:`surfaces_from_raster`: a categorical land-cover GeoTIFF, resampled (nearest) onto
  the map's grid by rasterio, with a mapping from its codes to classes.

A map carries its layer as :attr:`TerrainMap.surfaces`; the one simulator reads the class of
every substep (:mod:`ompl_terrain.vehicle.surface`), so the search, the OMPL propagator,
re-simulation and the trajectory all drive on the same ground, and slow ground is avoided
because it takes longer to cross, not through a cost weight. A planned path reports its
distance and time per class (:meth:`SurfaceLayer.along_path`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ompl_terrain.errors import TerrainError
from ompl_terrain.terrain.surface_layer import (
    DEFAULT_CLASSES,
    SurfaceClass,
    SurfaceLayer,
    _code_of,
)

if TYPE_CHECKING:
    from ompl_terrain.terrain.map import TerrainMap

#: ASPRS LAS classification codes (LAS 1.4 R15, table 17) to default classes. Codes not
#: listed (unclassified, buildings, noise, vegetation above the obstacle rule, ...) leave a
#: cell's class to the others.
ASPRS_TO_CLASS: dict[int, str] = {2: "ground", 3: "low_vegetation", 11: "road"}
#: ASPRS water (9): its cells become obstacles.
ASPRS_WATER = 9


def _layer(codes: np.ndarray, classes: Sequence[SurfaceClass]) -> SurfaceLayer:
    return SurfaceLayer(np.ascontiguousarray(codes, dtype=np.uint8), tuple(classes))


def surfaces_from_heights(elevation_m: np.ndarray, surface_m: np.ndarray, *,
                          low_vegetation_m: float = 0.1, obstacle_tolerance_m: float = 0.5,
                          classes: Sequence[SurfaceClass] = DEFAULT_CLASSES) -> SurfaceLayer:
    """The DSM − DTM rule: a cell whose height above the ground is in
    ``[low_vegetation_m, obstacle_tolerance_m)`` is ``low_vegetation`` (low plants or rubble
    the vehicle drives through, slowly); every other cell is ``ground`` (an obstacle above
    the tolerance is the obstacle layer's, and its class does not matter). NaN heights
    (no DSM there) are ground."""
    if not 0.0 <= low_vegetation_m < obstacle_tolerance_m:
        raise TerrainError(f"surfaces: low_vegetation_m must be in [0, obstacle_tolerance_m="
                           f"{obstacle_tolerance_m:g}), got {low_vegetation_m:g}")
    elevation_m = np.asarray(elevation_m, dtype=float)
    surface_m = np.asarray(surface_m, dtype=float)
    if elevation_m.shape != surface_m.shape:
        raise TerrainError(f"surfaces: DTM shape {elevation_m.shape} and DSM shape "
                           f"{surface_m.shape} differ")
    with np.errstate(invalid="ignore"):
        height = surface_m - elevation_m
        low = (height >= low_vegetation_m) & (height < obstacle_tolerance_m)
    codes = np.zeros(elevation_m.shape, np.uint8)
    codes[low] = _code_of(classes, "low_vegetation")
    return _layer(codes, classes)


def class_shares_per_cell(x: np.ndarray, y: np.ndarray, asprs: np.ndarray,
                          origin_x_m: float, origin_y_m: float, resolution_m: float,
                          shape: tuple[int, int], codes: Sequence[int]) -> np.ndarray:
    """``(len(codes), rows, cols)``: the share of each cell's points whose ASPRS class is
    each of ``codes`` (0 where a cell has no point). Cell ``(i, j)`` covers x in
    ``[origin + j res, origin + (j + 1) res)`` and y likewise from the south."""
    rows, cols = shape
    j = np.floor((np.asarray(x, float) - origin_x_m) / resolution_m).astype(np.int64)
    i = np.floor((np.asarray(y, float) - origin_y_m) / resolution_m).astype(np.int64)
    inside = (i >= 0) & (i < rows) & (j >= 0) & (j < cols)
    cell = (i * cols + j)[inside]
    asprs = np.asarray(asprs)[inside]
    total = np.bincount(cell, minlength=rows * cols).astype(float)
    out = np.zeros((len(codes), rows, cols))
    with np.errstate(invalid="ignore", divide="ignore"):
        for k, code in enumerate(codes):
            n = np.bincount(cell[asprs == code], minlength=rows * cols)
            out[k] = np.where(total > 0, n / total, 0.0).reshape(rows, cols)
    return out


def surfaces_from_las(path: str | os.PathLike[str], terrain: TerrainMap, *,
                      mapping: Mapping[int, str] | None = None,
                      classes: Sequence[SurfaceClass] = DEFAULT_CLASSES
                      ) -> tuple[SurfaceLayer, np.ndarray]:
    """The classes of ``terrain``'s cells from the ASPRS codes of LAS/LAZ ``path`` (in the
    map's CRS): per cell, the mapped class with the largest share of its points (ties: the
    lower code; no mapped point: ``ground``). Also returns the cells where water (ASPRS 9)
    has the largest share, for the caller to mark as obstacles."""
    from ompl_terrain.terrain.points import read_las

    mapping = dict(ASPRS_TO_CLASS if mapping is None else check_mapping(mapping, path, 255))
    xyz, asprs, _header = read_las(Path(path))
    if asprs is None:
        raise TerrainError(f"{path}: no classification codes in the point cloud")
    if not len(xyz):
        raise TerrainError(f"{path}: the point cloud has no point")
    # The cloud's extent, not the cells with a point: a sparse cloud (a point per 3 m^2)
    # leaves most 1 m cells empty but still classifies the map.
    rows, cols = terrain.shape
    res = terrain.resolution_m
    cx = terrain.origin_x_m + (np.arange(cols) + 0.5) * res
    cy = terrain.origin_y_m + (np.arange(rows) + 0.5) * res
    (x0, y0), (x1, y1) = xyz[:, :2].min(axis=0), xyz[:, :2].max(axis=0)
    within = ((cy >= y0) & (cy <= y1))[:, None] & ((cx >= x0) & (cx <= x1))[None, :]
    _check_overlap(path, "point cloud", within, terrain)
    asprs_codes = sorted(mapping) + [ASPRS_WATER]
    shares = class_shares_per_cell(xyz[:, 0], xyz[:, 1], asprs, terrain.origin_x_m,
                                   terrain.origin_y_m, terrain.resolution_m, terrain.shape,
                                   asprs_codes)
    best = np.argmax(shares, axis=0)
    has = shares.max(axis=0) > 0
    codes = np.zeros(terrain.shape, np.uint8)
    for k, asprs_code in enumerate(asprs_codes[:-1]):
        codes[has & (best == k)] = _code_of(classes, mapping[asprs_code])
    water = has & (best == len(asprs_codes) - 1)
    return _layer(codes, classes), water


def surfaces_from_raster(path: str | os.PathLike[str], terrain: TerrainMap,
                         mapping: Mapping[int, str], *,
                         classes: Sequence[SurfaceClass] = DEFAULT_CLASSES) -> SurfaceLayer:
    """The classes of ``terrain``'s cells from categorical land-cover raster ``path``,
    resampled nearest onto the map's grid (any CRS rasterio can reproject from; cells it
    does not cover, or with codes the ``mapping`` does not name, are ``ground``). Refused,
    naming the file, when it does not overlap the map or the mapping names no class."""
    from rasterio.crs import CRS
    from rasterio.enums import Resampling
    from rasterio.errors import RasterioError
    from rasterio.vrt import WarpedVRT

    from ompl_terrain.terrain.raster import PLACEHOLDER_CRS, open_raster

    path = Path(path)
    lookup = {int(k): _code_of(classes, v)
              for k, v in check_mapping(mapping, path, 65534).items()}
    if not lookup:
        raise TerrainError(f"{path}: the land-cover mapping names no class")
    rows, cols = terrain.shape
    fill = 65535
    with open_raster(path, "land-cover") as src:  # (a missing or unreadable file, named)
        if (src.crs is None) != (terrain.crs is None):
            missing = path if src.crs is None else "the map"
            raise TerrainError(f"cannot resample land cover {path} onto the map: {missing} "
                               f"has no CRS")
        # Two grids without a CRS share one placeholder, as the DSM's resampling does.
        src_crs = src.crs or PLACEHOLDER_CRS
        dst_crs = CRS.from_user_input(terrain.crs) if terrain.crs is not None else src_crs
        try:
            with WarpedVRT(src, src_crs=src_crs, crs=dst_crs, transform=terrain.transform,
                           width=cols, height=rows, resampling=Resampling.nearest,
                           nodata=fill, dtype="uint16") as vrt:
                raw = vrt.read(1)[::-1]  # north-up -> the map's south-up rows
        except RasterioError as exc:
            raise TerrainError(f"land-cover file {path} cannot be read onto the map: "
                               f"{exc}") from exc
    covered = raw != fill
    if not covered.any():
        raise TerrainError(f"land-cover file {path} does not overlap the map")
    _check_overlap(path, "land-cover file", covered, terrain)
    unmapped = sorted(set(np.unique(raw[covered]).tolist()) - set(lookup))
    if unmapped:
        shown = ", ".join(map(str, unmapped[:10])) + (" ..." if len(unmapped) > 10 else "")
        named = ",".join(f"{k}={v}" for k, v in sorted(mapping.items()))
        raise TerrainError(f"land-cover file {path} has code(s) {shown} that the mapping "
                           f"({named}) does not name; map every code (e.g. "
                           f"{unmapped[0]}=ground)")
    codes = np.zeros(terrain.shape, np.uint8)
    for value, code in lookup.items():
        codes[covered & (raw == value)] = code
    return _layer(codes, classes)


def load_surfaces(source: str | os.PathLike[str], terrain: TerrainMap, *,
                  mapping: Mapping[int, str] | None = None, obstacle_tolerance_m: float = 0.5,
                  low_vegetation_m: float = 0.1) -> tuple[SurfaceLayer, np.ndarray]:
    """A layer for ``terrain`` from ``source``: ``"heights"`` (the DSM − DTM rule, on the
    map's own DSM), a ``.las``/``.laz`` file (ASPRS codes; ``mapping`` replaces
    :data:`ASPRS_TO_CLASS`), or a land-cover GeoTIFF (``mapping`` from its codes to class
    names, required). Returns the layer and the open-water cells (LAS only; else none)."""
    no_water = np.zeros(terrain.shape, bool)
    if str(source) == "heights":
        if terrain.surface_m is None:
            raise TerrainError("surfaces from 'heights' need a DSM (the map has none)")
        return surfaces_from_heights(terrain.elevation_m, terrain.surface_m,
                                     low_vegetation_m=low_vegetation_m,
                                     obstacle_tolerance_m=obstacle_tolerance_m), no_water
    path = Path(source)
    suffix = path.suffix.lower()
    if suffix in (".las", ".laz"):
        return surfaces_from_las(path, terrain, mapping=mapping)
    if suffix in (".tif", ".tiff"):
        if not mapping:
            raise TerrainError(f"land cover {path}: give the mapping from its codes to "
                               f"classes (e.g. 1=road,2=grass)")
        return surfaces_from_raster(path, terrain, mapping), no_water
    raise TerrainError(f"surfaces source {str(source)!r} is not 'heights', a .las/.laz point "
                       f"cloud or a .tif land-cover raster")


MIN_OVERLAP = 0.5
"""Least share of the map's valid cells a surface source must cover: a layer that misses
most of the map (another area, another CRS) would make it all ground without a word."""


def _check_overlap(path: str | os.PathLike[str], what: str, covered: np.ndarray,
                   terrain: TerrainMap) -> None:
    valid = np.asarray(terrain.valid, bool)
    share = float(np.mean(covered[valid])) if valid.any() else 0.0
    if share < MIN_OVERLAP:
        raise TerrainError(f"{what} {path} covers only {100 * share:.0f} % of the map's "
                           f"cells (at least {100 * MIN_OVERLAP:.0f} % needed): another area "
                           "or another CRS?")


def check_mapping(mapping: Mapping[Any, str], source: str | os.PathLike[str],
                  max_code: int) -> dict[int, str]:
    """A mapping from source codes to class names with every code an integer in
    ``[0, max_code]`` (255 for LAS classes, 65534 for a land-cover raster) and each code
    once; refused naming ``source`` otherwise."""
    out: dict[int, str] = {}
    for key, name in mapping.items():
        try:
            code = int(key)
        except (TypeError, ValueError):
            code = -1
        if isinstance(key, bool) or not 0 <= code <= max_code or (
                isinstance(key, float) and key != code):
            raise TerrainError(f"{source}: surface mapping code {key!r} is not an integer in "
                               f"[0, {max_code}]")
        if code in out:
            raise TerrainError(f"{source}: surface mapping code {code} is given twice "
                               f"({out[code]}, {name})")
        out[code] = name
    return out


def parse_mapping(text: str) -> dict[int, str]:
    """``"1=road,2=grass"`` -> ``{1: "road", 2: "grass"}`` (a clear error otherwise)."""
    out: dict[int, str] = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        code, sep, name = item.partition("=")
        try:
            key = int(code)
        except ValueError:
            key = -1
        if not sep or not name.strip() or not 0 <= key <= 65534:
            raise TerrainError(f"surface mapping item {item!r} is not CODE=CLASS with CODE "
                               f"an integer in [0, 65534]")
        if key in out:
            raise TerrainError(f"surface mapping {text!r} gives code {key} twice")
        out[key] = name.strip()
    if not out:
        raise TerrainError(f"surface mapping {text!r} names no code")
    return out
