"""GeoTIFF terrain: load a DTM (optionally with a DSM for obstacles), write a map back.

Rasters must be in a projected CRS with metre units, north-up or south-up, with square
pixels. North-up rasters (negative y step) are flipped to the south-up arrays of
:class:`~ompl_terrain.terrain.map.TerrainMap`, whose origin is the lower-left corner.
Nodata (the raster's nodata value, its mask, or NaN) becomes invalid cells.

:func:`write_geotiff` stores a map as a 2- or 3-band float64 GeoTIFF (elevation, obstacle
0/1, surface) with validity as the NaN nodata of the elevation band; :func:`load_geotiff`
recognises such a file and reads the stored obstacle band back instead of recomputing it.
"""

from __future__ import annotations

import contextlib
import math
import os
import secrets
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np
import rasterio
from affine import Affine
from rasterio.crs import CRS
from rasterio.enums import MaskFlags, Resampling
from rasterio.errors import CRSError, RasterioError
from rasterio.vrt import WarpedVRT
from rasterio.windows import Window

from ompl_terrain.errors import TerrainError, TerrainWarning
from ompl_terrain.terrain.budget import WINDOW_HINT, check_cells
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.terrain.mosaic import Mosaic, is_mosaic_source, open_mosaic, source_name
from ompl_terrain.terrain.obstacles import classify_obstacles
from ompl_terrain.terrain.sanity import mark_implausible

if TYPE_CHECKING:
    from rasterio.io import DatasetReader

MAP_TAG = "OMPL_TERRAIN_MAP"
_EPS = 1e-9  # tolerance in pixel units when snapping window bounds to pixel edges
PLACEHOLDER_CRS = CRS.from_epsg(3857)  # to resample between two CRS-less grids

Bounds = tuple[float, float, float, float]
Dataset: TypeAlias = "DatasetReader | WarpedVRT"
"""An open raster: a file, or a warped view of one."""

RESAMPLE_HINT = "Pass resample_dsm=True to resample the DSM onto the DTM grid"
"""The advice of a DSM that does not match its DTM (callers with other spellings of the
option, such as the command line's ``--resample-dsm``, replace it)."""


def check_crs(crs: CRS | str | int | None, source: str) -> CRS | None:
    """Return ``crs`` (a CRS, WKT, ``EPSG:n`` or an EPSG code) as a rasterio CRS after checking
    it is projected in metres.

    ``None`` is allowed with a warning (metres assumed). A geographic CRS (degrees) or a
    projected CRS in other units (e.g. US feet) raises :class:`TerrainError`.
    """
    if crs is None:
        warnings.warn(f"{source}: no CRS; metres are assumed for x, y and z",
                      UserWarning, stacklevel=3)
        return None
    try:
        crs = crs if isinstance(crs, CRS) else CRS.from_user_input(crs)
    except (CRSError, TypeError, ValueError) as exc:
        raise TerrainError(f"{source}: unrecognised CRS {crs!r}: {exc}") from exc
    if crs.is_geographic:
        raise TerrainError(
            f"{source}: CRS {crs.to_string()} is geographic (degrees); planning needs metres. "
            "Reproject to a projected metric CRS first, e.g. "
            "`gdalwarp -t_srs EPSG:326NN -r bilinear in.tif out.tif` for UTM zone NN")
    with contextlib.suppress(CRSError):
        unit, factor = crs.linear_units_factor
        if not math.isclose(factor, 1.0, rel_tol=1e-9):
            raise TerrainError(f"{source}: CRS {crs.to_string()} has units of {unit}, not "
                               "metres; reproject to a metric CRS first")
    return crs


@contextlib.contextmanager
def open_raster(path: str | os.PathLike[str] | Mosaic, label: str) -> Iterator[DatasetReader]:
    """Open a raster for reading, turning every failure into a TerrainError naming it. A
    mosaic (a VRT, a directory or glob of tiles, a tile index) opens as one raster whose
    reads touch only the tiles they need (:mod:`ompl_terrain.terrain.mosaic`); an opened
    :class:`~ompl_terrain.terrain.mosaic.Mosaic` is read without checking its tiles again."""
    if isinstance(path, Mosaic):
        with path.open() as ds:
            yield ds
        return
    if is_mosaic_source(path):
        with open_mosaic(path, label).open() as ds:
            yield ds
        return
    path = Path(path)
    if not path.is_file():
        raise TerrainError(f"{label} file {path} does not exist or is not a file")
    try:
        ds = rasterio.open(path)
    except (RasterioError, OSError) as exc:
        raise TerrainError(f"{label} file {path} is not a readable raster: {exc}") from exc
    with ds:
        if ds.count < 1:
            raise TerrainError(f"{label} file {path} has no raster band")
        yield ds


def _check_transform(ds: Dataset, path: Path) -> None:
    """Refuse rotated/sheared, west-going and non-square pixel grids."""
    t: Affine = ds.transform
    if t.b != 0.0 or t.d != 0.0:
        raise TerrainError(f"{path}: rotated or sheared raster transform {tuple(t)[:6]} is not "
                           "supported; warp it to a north-up grid first")
    if t.a <= 0.0 or t.e == 0.0:
        raise TerrainError(f"{path}: pixel width must be > 0 (columns running east), "
                           f"got transform {tuple(t)[:6]}")
    if not math.isclose(t.a, abs(t.e), rel_tol=1e-6):
        raise TerrainError(f"{path}: non-square pixels {t.a} x {abs(t.e)} (m) are not "
                           "supported; resample to square pixels first")


def _pixel_window(ds: Dataset, bounds: Bounds | None, pad: int,
                  path: Path) -> tuple[Window, Window]:
    """``(padded, inner)`` pixel windows covering world ``bounds`` (whole pixels, clipped).

    ``inner`` covers every pixel that ``bounds`` touches; ``padded`` adds ``pad`` pixels
    on each side (clipped to the raster). ``inner`` is relative to ``padded``.
    """
    if bounds is None:
        full = Window(0, 0, ds.width, ds.height)
        return full, full
    try:
        xmin, ymin, xmax, ymax = (float(v) for v in bounds)
    except (TypeError, ValueError) as exc:
        raise TerrainError(f"{path}: window must be (xmin, ymin, xmax, ymax), got {bounds!r}") \
            from exc
    if not all(map(math.isfinite, (xmin, ymin, xmax, ymax))) or xmin >= xmax or ymin >= ymax:
        raise TerrainError(f"{path}: window {bounds!r} needs finite xmin < xmax, ymin < ymax")
    t: Affine = ds.transform
    c0 = math.floor((xmin - t.c) / t.a + _EPS)
    c1 = math.ceil((xmax - t.c) / t.a - _EPS)
    r_lo, r_hi = sorted(((ymax - t.f) / t.e, (ymin - t.f) / t.e))
    r0, r1 = math.floor(r_lo + _EPS), math.ceil(r_hi - _EPS)
    c0, r0, c1, r1 = max(c0, 0), max(r0, 0), min(c1, ds.width), min(r1, ds.height)
    if c1 <= c0 or r1 <= r0:
        raise TerrainError(f"{path}: window {bounds!r} does not overlap the raster bounds "
                           f"{tuple(ds.bounds)}")
    p0, q0 = max(c0 - pad, 0), max(r0 - pad, 0)
    p1, q1 = min(c1 + pad, ds.width), min(r1 + pad, ds.height)
    return Window(p0, q0, p1 - p0, q1 - q0), Window(c0 - p0, r0 - q0, c1 - c0, r1 - r0)


def _window_hint(ds: Dataset, path: Path) -> str:
    """The budget's advice for a source read whole: for a mosaic, the window to read."""
    if not is_mosaic_source(path):
        return WINDOW_HINT
    xmin, ymin, xmax, ymax = ds.bounds
    return (f"the mosaic spans x [{xmin:.0f}, {xmax:.0f}], y [{ymin:.0f}, {ymax:.0f}] (m): "
            f"read only the window planning needs (terrain.crop = [xmin, ymin, xmax, ymax] "
            f"in its CRS; --crop XMIN,YMIN,XMAX,YMAX on the command line)")


def _window_transform(ds: Dataset, window: Window) -> Affine:
    """Affine transform of ``window`` (``rasterio``'s uses the deprecated ``*`` operator)."""
    return ds.transform @ Affine.translation(window.col_off, window.row_off)


def _read_band(ds: Dataset, band: int, window: Window, masked: bool = False) -> np.ndarray:
    """``ds.read`` of one band, a failure (a truncated or damaged file: GDAL says only "Read
    failed") turned into a TerrainError naming the file and the band."""
    try:
        return ds.read(band, window=window, masked=masked)
    except RasterioError as exc:
        raise TerrainError(f"{ds.name}: cannot read band {band} ({exc}); the file may be "
                           "truncated or damaged") from exc


#: Vertical units (a band's GDAL unit type, lower case) read as metres; an empty or missing
#: unit is taken as metres too, as the horizontal CRS is.
METRE_UNITS = ("", "m", "metre", "meter", "metres", "meters")


def vertical_scale(ds: Dataset, band: int = 1) -> tuple[float, float, str]:
    """``(scale, offset, unit)`` of band ``band``: the stored value ``v`` is the elevation
    ``v * scale + offset`` (GDAL's scale and offset, e.g. int16 decimetres with scale 0.1),
    in ``unit`` ("m" when the file names none). A unit other than metres, or a scale that
    is zero or not finite, raises :class:`TerrainError` naming the file."""
    scale = float(ds.scales[band - 1] if ds.scales else 1.0)
    offset = float(ds.offsets[band - 1] if ds.offsets else 0.0)
    unit = str((ds.units[band - 1] if ds.units else None) or "").strip()
    if not (math.isfinite(scale) and scale != 0.0 and math.isfinite(offset)):
        raise TerrainError(f"{ds.name}: band {band} has scale {scale!r} and offset "
                           f"{offset!r}; the scale must be finite and non-zero, the offset "
                           "finite")
    if unit.lower() not in METRE_UNITS:
        raise TerrainError(f"{ds.name}: band {band}'s elevations are in {unit!r}, not metres; "
                           "convert them first (e.g. gdal_calc.py -A in.tif "
                           "--calc='A*0.3048' for feet)")
    return scale, offset, "m"


def _nan_nodata(ds: Dataset, band: int) -> bool:
    """Whether the band's only mask is a NaN nodata value (GDAL's nodata mask of a float
    band), so that its NaNs are exactly the cells GDAL masks. (Another nodata value is
    compared by GDAL with a tolerance: read its mask from GDAL.)"""
    nodata = ds.nodatavals[band - 1]
    return nodata is not None and math.isnan(nodata) \
        and np.dtype(ds.dtypes[band - 1]).kind == "f" \
        and list(ds.mask_flag_enums[band - 1]) == [MaskFlags.nodata]


def _read(ds: Dataset, window: Window, band: int = 1,
          scaled_as: Dataset | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Band ``band`` in ``window`` as float64 metres (file orientation; the band's scale
    and offset applied, those of ``scaled_as`` when given: a warped view of a file keeps its
    raw values but not its scale) and its validity mask."""
    if _nan_nodata(ds, band):
        # (The mask GDAL would build, without its masked read: a third of the read time of
        # a mosaic window, whose gaps are NaN.)
        z = _read_band(ds, band, window).astype(np.float64)
        valid = np.isfinite(z)
    else:
        data = _read_band(ds, band, window, masked=True)
        z = np.ma.getdata(data).astype(np.float64)
        valid = ~np.ma.getmaskarray(data) & np.isfinite(z)
    scale, offset, _unit = vertical_scale(ds if scaled_as is None else scaled_as, band)
    if scale != 1.0 or offset != 0.0:
        z = z * scale + offset
    z[~valid] = np.nan
    return z, valid


def _warn_whole_metres(ds: Dataset, path: Path) -> None:
    """An integer DTM in steps of a metre or more (int16 whole metres) turns every slope into
    stairs: the vehicle meets a 1 m step at each contour, and the search may exhaust its
    nodes and find no path. Say so at load time, when the cause is still visible."""
    scale = abs(vertical_scale(ds, 1)[0])
    if np.issubdtype(np.dtype(ds.dtypes[0]), np.integer) and scale >= 0.5:
        warnings.warn(f"{path}: elevations are stored as {ds.dtypes[0]} in steps of "
                      f"{scale:g} m: each step reads as a wall or a steep ramp, and planning "
                      "may find no path; use a float (or decimetre) DTM",
                      TerrainWarning, stacklevel=3)


def _grid_mismatch(dtm: Dataset, dsm: Dataset) -> list[str]:
    """Human-readable differences between two raster grids (empty when they match)."""
    problems = []
    if dtm.crs != dsm.crs:
        problems.append(f"CRS {dtm.crs} vs {dsm.crs}")
    if (dtm.height, dtm.width) != (dsm.height, dsm.width):
        problems.append(f"shape {(dtm.height, dtm.width)} vs {(dsm.height, dsm.width)}")
    if not dtm.transform.almost_equals(dsm.transform, precision=1e-6 * abs(dtm.transform.a)):
        problems.append(f"transform {tuple(dtm.transform)[:6]} vs {tuple(dsm.transform)[:6]}")
    return problems


def _read_dsm(dtm: Dataset, dsm: Dataset, window: Window, resample: bool, dtm_path: Path,
              dsm_path: Path) -> np.ndarray:
    """DSM values (m, file orientation, NaN for nodata) on the DTM's ``window`` grid."""
    problems = _grid_mismatch(dtm, dsm)
    if not problems:
        z, _ = _read(dsm, window)
        return z
    if not resample:
        raise TerrainError(f"DSM {dsm_path} does not match DTM {dtm_path}: "
                           + "; ".join(problems) + f". {RESAMPLE_HINT}")
    if (dtm.crs is None) != (dsm.crs is None):
        missing = dtm_path if dtm.crs is None else dsm_path
        raise TerrainError(f"cannot resample DSM {dsm_path} onto DTM {dtm_path}: {missing} "
                           "has no CRS")
    src_crs = dsm.crs or PLACEHOLDER_CRS
    dst_crs = dtm.crs or PLACEHOLDER_CRS
    try:
        with WarpedVRT(dsm, src_crs=src_crs, crs=dst_crs, transform=_window_transform(dtm, window),
                       width=int(window.width), height=int(window.height), nodata=np.nan,
                       dtype="float64", resampling=Resampling.bilinear) as vrt:
            z, _ = _read(vrt, Window(0, 0, vrt.width, vrt.height), scaled_as=dsm)
    except RasterioError as exc:
        raise TerrainError(f"cannot resample DSM {dsm_path} onto DTM {dtm_path}: {exc}") from exc
    return z


MIN_DSM_COVERAGE = 0.5
"""A DSM with valid values on less than this share of the DTM's valid cells is warned about
(:class:`~ompl_terrain.errors.TerrainWarning`): where it has none, no obstacle can be."""


def _warn_thin_dsm(dsm_path: Path, dtm_path: Path, covered: float, n_obstacles: int) -> None:
    """Warn when a DSM leaves the map without obstacles, or covers little of the DTM (a DSM
    of nodata, or in a CRS that does not overlap): obstacles would vanish silently."""
    if covered < MIN_DSM_COVERAGE:
        warnings.warn(f"{dsm_path}: the DSM has values on only {100 * covered:.0f} % of "
                      f"{dtm_path.name}'s cells (nodata, or another area): there, no "
                      f"obstacle can be detected", TerrainWarning, stacklevel=3)
    if n_obstacles == 0:
        warnings.warn(f"{dsm_path}: the DSM adds no obstacle cell to {dtm_path.name} "
                      f"(DSM - DTM never exceeds the tolerance)", TerrainWarning, stacklevel=3)


def load_geotiff(
    dtm_path: str | os.PathLike[str] | Mosaic,
    dsm_path: str | os.PathLike[str] | Mosaic | None = None,
    *,
    obstacle_tolerance_m: float = 0.5,
    min_obstacle_area_m2: float = 0.0,
    inflation_radius_m: float = 0.0,
    resample_dsm: bool = False,
    window: Bounds | None = None,
    max_cells: int | None = None,
) -> TerrainMap:
    """Load a DTM GeoTIFF (and optional DSM) as a :class:`TerrainMap`. Either may be a
    mosaic (a VRT, a directory or glob of tiles, a tile index; see
    :mod:`~ompl_terrain.terrain.mosaic`), read through a VRT: pass ``window`` to read only
    the tiles it touches.

    Obstacles are cells where DSM − DTM exceeds ``obstacle_tolerance_m`` (m), see
    :func:`~ompl_terrain.terrain.obstacles.classify_obstacles`; without a DSM there are
    none, unless the DTM is a map written by :func:`write_geotiff` (its obstacle band is
    used as stored). The DSM must share the DTM's CRS, transform and shape, or be resampled
    bilinearly onto the DTM grid when ``resample_dsm`` is true.

    ``window = (xmin, ymin, xmax, ymax)`` (m, map CRS) reads only the pixels it touches.
    The read is padded by the inflation radius so inflation matches a full read exactly;
    components cut by the window edge may still fall below ``min_obstacle_area_m2``.

    ``max_cells`` bounds the cells read, checked before any is allocated (default
    :func:`ompl_terrain.terrain.budget.default_cell_budget`: half the available memory).
    """
    dtm_source = dtm_path  # (an opened Mosaic: its tiles were checked when it was opened)
    dtm_path = dtm_path.source if isinstance(dtm_path, Mosaic) else Path(dtm_path)
    with open_raster(dtm_source, "DTM") as dtm:
        _check_transform(dtm, dtm_path)
        crs = check_crs(dtm.crs, str(dtm_path))
        res = float(dtm.transform.a)
        tags = dtm.tags()
        cached = tags.get(MAP_TAG) == "1" and dsm_path is None and dtm.count >= 2
        radius = float(inflation_radius_m)
        pad = 0 if cached or not math.isfinite(radius) else math.ceil(max(radius, 0.0) / res)
        padded, inner = _pixel_window(dtm, window, pad, dtm_path)
        check_cells(dtm_path, int(padded.height), int(padded.width), max_cells,
                    _window_hint(dtm, dtm_path) if window is None else WINDOW_HINT)
        z, valid = _read(dtm, padded)
        if not cached:  # (a map this package wrote was checked when it was made)
            _warn_whole_metres(dtm, dtm_path)
            valid = mark_implausible(z, valid, res, str(dtm_path))
            z[~valid] = np.nan
        if not valid.any():
            where = "in the window" if window is not None else "(nodata everywhere)"
            raise TerrainError(f"{dtm_path}: no valid elevation {where}")
        surface = obstacle = None
        if cached:
            obstacle = _read_band(dtm, 2, padded) > 0.5
            if dtm.count >= 3:
                surface, _ = _read(dtm, padded, band=3)
        elif dsm_path is not None:
            dsm_source = dsm_path
            dsm_path = dsm_path.source if isinstance(dsm_path, Mosaic) else Path(dsm_path)
            with open_raster(dsm_source, "DSM") as dsm:
                surface = _read_dsm(dtm, dsm, padded, resample_dsm, dtm_path, dsm_path)
            covered = float(np.mean(np.isfinite(surface[valid])))
            surface = np.where(np.isfinite(surface), surface, z)
            obstacle = classify_obstacles(
                z, surface, valid, res, tolerance_m=obstacle_tolerance_m,
                min_area_m2=min_obstacle_area_m2, inflation_radius_m=inflation_radius_m)
            _warn_thin_dsm(dsm_path, dtm_path, covered, int(obstacle.sum()))
        if obstacle is None:
            obstacle = np.zeros_like(valid)
        wt = _window_transform(dtm, padded)

    rows = slice(int(inner.row_off), int(inner.row_off + inner.height))
    cols = slice(int(inner.col_off), int(inner.col_off + inner.width))
    flip = wt.e < 0.0  # north-up file: row 0 is the north edge

    def south_up(a: np.ndarray) -> np.ndarray:
        a = a[rows, cols]
        return np.ascontiguousarray(a[::-1] if flip else a)

    z_s = south_up(z)
    origin_x = wt.c + inner.col_off * res
    edge = wt.f + (inner.row_off + (inner.height if flip else 0)) * wt.e
    origin_y = float(edge)
    if cached and window is None:  # exact origin as written, not re-derived from the corner
        with contextlib.suppress(KeyError, ValueError):
            ox, oy = float(tags["OMPL_ORIGIN_X_M"]), float(tags["OMPL_ORIGIN_Y_M"])
            if abs(ox - origin_x) < 1e-6 * res and abs(oy - origin_y) < 1e-6 * res:
                origin_x, origin_y = ox, oy
    name = tags.get("OMPL_NAME", dtm_path.stem) if cached else source_name(dtm_path)
    valid_s = south_up(valid)
    if not valid_s.any():
        raise TerrainError(f"{dtm_path}: no valid elevation in the window")
    try:
        return TerrainMap(
            elevation_m=z_s, obstacle=south_up(obstacle), valid=valid_s, resolution_m=res,
            origin_x_m=float(origin_x), origin_y_m=origin_y, crs=crs,
            surface_m=None if surface is None else south_up(surface), name=name)
    except TerrainError as exc:  # e.g. a window narrower than 2 x 2 cells
        raise TerrainError(f"{dtm_path}: {exc}") from exc


def write_geotiff(terrain: TerrainMap, path: str | os.PathLike[str]) -> Path:
    """Write ``terrain`` to a north-up float64 GeoTIFF at ``path``; returns the path.

    Band 1: elevation (m), NaN (the nodata value) on invalid cells; band 2: obstacle 0/1;
    band 3: surface/DSM (m) when the map has one. The CRS is kept. The file is written to a
    temporary name in the same folder and renamed, so an error leaves no partial file.
    Elevations of invalid cells are not stored: reading re-fills them from the nearest
    valid cell, as :class:`TerrainMap` does.
    """
    path = Path(path)
    rows, cols = terrain.shape
    bands = [("elevation_m", np.where(terrain.valid, terrain.elevation_m, np.nan)),
             ("obstacle", terrain.obstacle.astype(np.float64))]
    if terrain.surface_m is not None:
        surface = np.asarray(terrain.surface_m, dtype=np.float64)
        bands.append(("surface_m", np.where(terrain.valid, surface, np.nan)))
    crs = None
    if terrain.crs is not None:
        try:
            crs = CRS.from_user_input(terrain.crs)
        except (CRSError, TypeError, ValueError) as exc:
            raise TerrainError(f"{path}: cannot write CRS {terrain.crs!r}: {exc}") from exc
    profile = dict(driver="GTiff", width=cols, height=rows, count=len(bands), dtype="float64",
                   crs=crs, transform=terrain.transform, nodata=np.nan, compress="deflate")
    # A temporary name of our own rather than mkstemp's: mkstemp creates mode 0600, and the
    # renamed file would keep it; opened plainly, it gets 0666 less the user's umask.
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        with open(tmp, "xb"):
            pass
    except OSError as exc:
        raise TerrainError(f"cannot write {path}: {exc.strerror or exc}") from exc
    try:
        with rasterio.open(tmp, "w", **profile) as dst:
            for i, (label, arr) in enumerate(bands, start=1):
                dst.write(arr[::-1], i)  # south-up arrays -> north-up file
                dst.set_band_description(i, label)
                if label != "obstacle":
                    dst.set_band_unit(i, "m")
            dst.update_tags(**{MAP_TAG: "1", "OMPL_NAME": terrain.name,
                               "OMPL_ORIGIN_X_M": repr(terrain.origin_x_m),
                               "OMPL_ORIGIN_Y_M": repr(terrain.origin_y_m)})
        os.replace(tmp, path)
    except (RasterioError, OSError) as exc:
        tmp.unlink(missing_ok=True)
        raise TerrainError(f"cannot write {path}: {exc}") from exc
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def raster_info(path: str | os.PathLike[str]) -> dict[str, Any]:
    """A plain summary of a raster file (no pixel data read): grid, CRS, nodata, bounds."""
    path = Path(path)
    with open_raster(path, "raster") as ds:
        return {
            "path": str(path),
            "driver": ds.driver,
            "crs": ds.crs.to_string() if ds.crs else None,
            "width": ds.width,
            "height": ds.height,
            "count": ds.count,
            "dtype": ds.dtypes[0],
            "nodata": ds.nodata,
            "scale": float(ds.scales[0]) if ds.scales else 1.0,
            "offset": float(ds.offsets[0]) if ds.offsets else 0.0,
            "vertical_unit": (ds.units[0] if ds.units else None) or None,
            "transform": tuple(ds.transform)[:6],
            "resolution": tuple(ds.res),
            "bounds": tuple(ds.bounds),
            "ompl_terrain_map": ds.tags().get(MAP_TAG) == "1",
        }
