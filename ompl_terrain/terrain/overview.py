"""A decimated view of a mosaic: per coarse cell, elevation statistics and obstacle share.

The coarse layer a route over a whole region is planned on: at ``cell_m`` (8 m by default,
the coarse cell of :mod:`ompl_terrain.planners.corridor`) a 20 x 20 km mosaic of 400 M cells
becomes 6.25 M. Each tile is reduced on its own, one at a time, so memory is bounded by one
tile and the view's arrays, never the mosaic:

* **block statistics** (the default): over the tile's full-resolution cells, per coarse
  cell, the count of valid cells, their sum, minimum and maximum elevation, the sum of their
  slopes (from the tile's own gradient: one-sided at the tile's edges), and with a DSM the
  count of obstacle cells (DSM - DTM above the tolerance, no area filter or inflation);
* **overviews**, when the tile has one at the view's decimation factor, no DSM is given and
  the tile's edges fall on coarse cells: the overview's value stands for the cell's mean,
  minimum and maximum, and the slope is that of the overview grid (a lower bound of the
  cells' mean slope): much less to read, less to know.

The partial statistics of a tile are cached on disk under :func:`cache_root`, keyed by the
tile's content hash (and its DSM tiles'), the decimation factor, where the tile sits in the
coarse grid, and the tolerance, so a tile is reduced once however many views need it. The
partial statistics of tiles that share a coarse cell add up exactly (sums, counts, minima,
maxima), so a view does not depend on how the mosaic was cut, except for slopes at tile edges.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rasterio
from affine import Affine
from rasterio.crs import CRS
from rasterio.enums import Resampling
from rasterio.errors import RasterioError
from rasterio.io import DatasetReader
from rasterio.windows import Window

from ompl_terrain.errors import TerrainError
from ompl_terrain.terrain.atomic_file import write_atomically
from ompl_terrain.terrain.mosaic import Mosaic, Tile, open_mosaic
from ompl_terrain.terrain.raster import check_crs, vertical_scale
from ompl_terrain.terrain.tile_hashes import remembered_hash

DEFAULT_CELL_M = 8.0
"""Coarse cell of a view (m): the corridor's (``planners/corridor.py``, ``cell_m``)."""

CACHE_ENV = "OMPL_TERRAIN_CACHE_DIR"
"""Environment variable naming the cache directory (default: the user's cache directory)."""

FORMAT_VERSION = 1
"""Version of the cached partial statistics: bump it when their meaning changes."""


PARTIAL_KEYS = ("n_valid", "sum_z", "min_z", "max_z", "sum_slope", "n_slope", "n_obstacle")

ProgressFn = Callable[[int, int], None]
"""Called with ``(tiles done, tiles in all)`` after each tile."""


def hash_folder(cache_dir: Path) -> Path:
    """Where a cache in ``cache_dir`` remembers the tiles' content hashes."""
    return cache_dir / "hashes"


def cache_root() -> Path:
    """The directory of the on-disk caches: ``$OMPL_TERRAIN_CACHE_DIR``, else the user's
    cache directory (platformdirs', when installed), else ``~/.cache/ompl_terrain``."""
    text = os.environ.get(CACHE_ENV, "").strip()
    if text:
        return Path(text).expanduser()
    try:
        import platformdirs
    except ImportError:
        return Path.home() / ".cache" / "ompl_terrain"
    return Path(platformdirs.user_cache_dir("ompl_terrain"))


def file_hash(path: Path, memo_dir: Path | None = None) -> str:
    """BLAKE2b digest (hex) of the file's bytes: a tile's identity, whatever its name;
    remembered in ``memo_dir`` while the file is unchanged
    (:func:`~ompl_terrain.terrain.tile_hashes.remembered_hash`)."""
    return remembered_hash(path, memo_dir)


@dataclass(frozen=True)
class DecimatedView:
    """A mosaic at a coarse cell. Arrays are south-up like
    :class:`~ompl_terrain.terrain.map.TerrainMap`'s (row 0 at the south edge), float32,
    NaN where a coarse cell has no valid fine cell."""

    cell_m: float
    """Coarse cell size (m): ``factor`` fine cells."""
    factor: int
    origin_x_m: float
    """West edge of the coarse grid (m, map CRS)."""
    origin_y_m: float
    """South edge of the coarse grid (m, map CRS); the grid's north edge is the mosaic's."""
    crs: CRS | None
    elevation_m: np.ndarray
    """Mean elevation of the valid fine cells (m)."""
    elevation_min_m: np.ndarray
    elevation_max_m: np.ndarray
    slope_mean_deg: np.ndarray
    """Mean slope of the valid fine cells whose gradient is defined (degrees)."""
    obstacle_share: np.ndarray
    """Share of the valid fine cells that are obstacles (0 without a DSM)."""
    valid_share: np.ndarray
    """Share of the coarse cell's fine cells (inside the mosaic) that are valid (0 in
    gaps between tiles)."""
    from_overviews: np.ndarray
    """True where the values came from a tile's overview rather than its fine cells."""
    tiles_computed: int
    """Tiles reduced for this view (the others came from the cache)."""
    tiles_cached: int

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of the coarse grid."""
        return self.elevation_m.shape

    @property
    def transform(self) -> Affine:
        """North-up transform of the grid (for writing it with rasterio: flip the rows)."""
        rows, _cols = self.shape
        return Affine(self.cell_m, 0.0, self.origin_x_m, 0.0, -self.cell_m,
                      self.origin_y_m + rows * self.cell_m)


def decimation_factor(cell_m: float, resolution_m: float, source: object) -> int:
    """Fine cells per coarse cell side: ``cell_m / resolution_m``, which must be a whole
    number >= 1 (else a TerrainError naming ``source`` and the value)."""
    if not (math.isfinite(cell_m) and cell_m > 0.0):
        raise TerrainError(f"{source}: cell_m must be a finite length > 0 m, got {cell_m!r}")
    ratio = cell_m / resolution_m
    factor = round(ratio)
    if factor < 1 or abs(ratio - factor) > 1e-6:
        raise TerrainError(f"{source}: cell_m = {cell_m:g} m must be a whole multiple (>= 1) "
                           f"of the mosaic's resolution {resolution_m:g} m")
    return factor


def _block_span(offset: int, size: int, factor: int) -> tuple[int, int]:
    """The coarse cells ``[first, last)`` that fine cells ``[offset, offset + size)``
    touch."""
    return offset // factor, -(-(offset + size) // factor)


def _read_metres(ds: DatasetReader, window: Window | None = None,
                 out_shape: tuple[int, int] | None = None) -> np.ndarray:
    """Band 1 as float64 metres (scale and offset applied), NaN for nodata."""
    try:
        data = ds.read(1, window=window, masked=True, out_shape=out_shape,
                       resampling=Resampling.average)
    except RasterioError as exc:
        raise TerrainError(f"{ds.name}: cannot read it ({exc}); the file may be truncated "
                           "or damaged") from exc
    z = np.ma.filled(data.astype(np.float64), np.nan)
    scale, offset, _unit = vertical_scale(ds)
    return z * scale + offset if (scale, offset) != (1.0, 0.0) else z


def _reduce(z: np.ndarray, obstacle: np.ndarray | None, row_off: int, col_off: int,
            factor: int, resolution_m: float) -> dict[str, np.ndarray]:
    """Partial statistics of fine cells ``z`` (north-up, NaN invalid) whose north-west cell
    is ``(row_off, col_off)`` of the mosaic, per coarse cell they touch."""
    gy, gx = np.gradient(z, resolution_m) if min(z.shape) > 1 else (np.full_like(z, np.nan),) * 2
    slope = np.degrees(np.arctan(np.hypot(gx, gy)))
    r0, r1 = _block_span(row_off, z.shape[0], factor)
    c0, c1 = _block_span(col_off, z.shape[1], factor)
    top, left = row_off - r0 * factor, col_off - c0 * factor
    pad = ((top, (r1 - r0) * factor - top - z.shape[0]),
           (left, (c1 - c0) * factor - left - z.shape[1]))
    blocks = (r1 - r0, factor, c1 - c0, factor)

    def block(a: np.ndarray, fill: float) -> np.ndarray:
        return np.pad(a, pad, constant_values=fill).reshape(blocks)

    zb, sb = block(z, np.nan), block(slope, np.nan)
    valid = np.isfinite(zb)
    has_slope = np.isfinite(sb)
    out = {
        "n_valid": valid.sum(axis=(1, 3)).astype(np.int32),
        "sum_z": np.where(valid, zb, 0.0).sum(axis=(1, 3)),
        "min_z": np.where(valid, zb, np.inf).min(axis=(1, 3)).astype(np.float32),
        "max_z": np.where(valid, zb, -np.inf).max(axis=(1, 3)).astype(np.float32),
        "sum_slope": np.where(has_slope, sb, 0.0).sum(axis=(1, 3)),
        "n_slope": has_slope.sum(axis=(1, 3)).astype(np.int32),
    }
    n_obstacle = np.zeros(out["n_valid"].shape, np.int32)
    if obstacle is not None:
        n_obstacle = (block(obstacle.astype(np.float64), 0.0) > 0.5).sum(axis=(1, 3))
    out["n_obstacle"] = n_obstacle.astype(np.int32)
    return out


def _overview_partial(ds: DatasetReader, tile: Tile, factor: int,
                      resolution_m: float) -> dict[str, np.ndarray]:
    """Partial statistics from the tile's overview at ``factor``: each overview value
    counts as ``factor**2`` fine cells of that elevation."""
    shape = (tile.height // factor, tile.width // factor)
    z = _read_metres(ds, out_shape=shape)
    cell_m = factor * resolution_m
    if min(shape) > 1:
        gy, gx = np.gradient(z, cell_m)
        slope = np.degrees(np.arctan(np.hypot(gx, gy)))
    else:
        slope = np.full(shape, np.nan)
    n = factor * factor
    valid, has_slope = np.isfinite(z), np.isfinite(slope)
    return {"n_valid": np.where(valid, n, 0).astype(np.int32),
            "sum_z": np.where(valid, z * n, 0.0),
            "min_z": np.where(valid, z, np.inf).astype(np.float32),
            "max_z": np.where(valid, z, -np.inf).astype(np.float32),
            "sum_slope": np.where(has_slope, slope * n, 0.0),
            "n_slope": np.where(has_slope, n, 0).astype(np.int32),
            "n_obstacle": np.zeros(shape, np.int32)}


def _uses_overview(ds: DatasetReader, tile: Tile, factor: int) -> bool:
    """Whether the tile has an overview at ``factor`` and its edges lie on coarse cells."""
    aligned = all(v % factor == 0 for v in (tile.row_off, tile.col_off, tile.width,
                                             tile.height))
    return factor > 1 and aligned and factor in ds.overviews(1)


def tile_bounds(mosaic: Mosaic, tile: Tile) -> tuple[float, float, float, float]:
    """``(xmin, ymin, xmax, ymax)`` of ``tile`` (m, the mosaic's CRS)."""
    t = mosaic.transform
    west, north = t.c + tile.col_off * t.a, t.f + tile.row_off * t.e
    return west, north + tile.height * t.e, west + tile.width * t.a, north


@dataclass(frozen=True)
class _Job:
    """A tile to reduce, and what its partial statistics depend on (its cache key)."""

    dtm: Mosaic
    tile: Tile
    factor: int
    dsm: Mosaic | None
    obstacle_tolerance_m: float
    use_overviews: bool
    hash_dir: Path | None = None
    """Where the tiles' content hashes are remembered (None: hashed each time)."""

    def key(self) -> str:
        """Content hashes of the tile (and of its DSM tiles, with where they sit) and the
        parameters: a changed tile, DSM or parameter is a new key."""
        tile = self.tile
        dsm_tiles = []
        if self.dsm is not None:
            bounds = tile_bounds(self.dtm, tile)
            dsm_tiles = [[file_hash(t.path, self.hash_dir),
                          *map(float, tile_bounds(self.dsm, t))]
                         for t in self.dsm.tiles_in(bounds)]
            dsm_tiles.append(list(map(float, bounds)))
        text = json.dumps({"version": FORMAT_VERSION, "tile": file_hash(tile.path, self.hash_dir),
                           "factor": self.factor,
                           "phase": [tile.row_off % self.factor, tile.col_off % self.factor],
                           "dsm": dsm_tiles, "tolerance_m": self.obstacle_tolerance_m,
                           "overviews": self.use_overviews and self.dsm is None})
        return hashlib.blake2b(text.encode(), digest_size=16).hexdigest()

    def compute(self) -> tuple[dict[str, np.ndarray], bool]:
        """The tile's partial statistics, and whether an overview gave them."""
        tile, res = self.tile, self.dtm.resolution_m
        try:
            with rasterio.open(tile.path) as ds:
                if self.use_overviews and self.dsm is None \
                        and _uses_overview(ds, tile, self.factor):
                    return _overview_partial(ds, tile, self.factor, res), True
                z = _read_metres(ds)
        except (RasterioError, OSError) as exc:
            raise TerrainError(f"DTM tile {tile.path}: cannot read it: {exc}") from exc
        obstacle = None
        if self.dsm is not None:
            obstacle = self._obstacles(z)
        return _reduce(z, obstacle, tile.row_off, tile.col_off, self.factor, res), False

    def _obstacles(self, z: np.ndarray) -> np.ndarray:
        """Cells of the tile where DSM - DTM exceeds the tolerance (the DSM read through its
        mosaic, on the same grid; its nodata cells are no obstacle)."""
        assert self.dsm is not None
        t = self.dsm.transform
        west, _south, _east, north = tile_bounds(self.dtm, self.tile)
        col, row = round((west - t.c) / t.a), round((north - t.f) / t.e)
        h, w = self.tile.height, self.tile.width
        # The DSM's cells over the tile, NaN where the DSM mosaic ends (a boundless read
        # would do, but warns of Affine's deprecated `*` in rasterio 1.4).
        r0, c0 = max(row, 0), max(col, 0)
        r1, c1 = min(row + h, self.dsm.height), min(col + w, self.dsm.width)
        surface = np.full((h, w), np.nan)
        if r1 > r0 and c1 > c0:
            with self.dsm.open() as ds:
                part = _read_metres(ds, Window(c0, r0, c1 - c0, r1 - r0))
            surface[r0 - row:r1 - row, c0 - col:c1 - col] = part
        with np.errstate(invalid="ignore"):
            return (surface - z) > self.obstacle_tolerance_m


def _load_partial(path: Path) -> dict[str, np.ndarray] | None:
    """A cached tile's partial statistics, or None when absent or unreadable (recomputed)."""
    try:
        with np.load(path) as f:
            return {k: f[k] for k in (*PARTIAL_KEYS, "from_overviews")}
    except (OSError, KeyError, ValueError):
        return None


def _store_partial(path: Path, partial: dict[str, np.ndarray], overviews: bool) -> None:
    """Write to a temporary name and rename: a crash leaves no half-written entry."""
    _store_npz(path, {**partial, "from_overviews": np.array(overviews)})


def _store_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    write_atomically(path, lambda f: np.savez(f, **arrays))


def _check_dsm_grid(dtm: Mosaic, dsm: Mosaic) -> None:
    """The DSM must lie on the DTM's grid: a view reads it cell for cell, never resamples."""
    problems = []
    if dsm.crs != dtm.crs:
        problems.append(f"CRS {dsm.crs} vs {dtm.crs}")
    if not math.isclose(dsm.resolution_m, dtm.resolution_m, rel_tol=1e-6):
        problems.append(f"resolution {dsm.resolution_m:g} m vs {dtm.resolution_m:g} m")
    for axis, a, b in (("x", dsm.transform.c, dtm.transform.c),
                       ("y", dsm.transform.f, dtm.transform.f)):
        steps = (a - b) / dtm.resolution_m
        if abs(steps - round(steps)) > 1e-6:
            problems.append(f"{axis} edges off the DTM's pixel grid")
    if problems:
        raise TerrainError(f"DSM {dsm.source} does not match DTM {dtm.source}: "
                           + "; ".join(problems) + "; a decimated view does not resample")


def _inputs(dtm: str | os.PathLike[str] | Mosaic, dsm: str | os.PathLike[str] | Mosaic | None,
            cell_m: float, obstacle_tolerance_m: float
            ) -> tuple[Mosaic, int, float, Mosaic | None]:
    """``(mosaic, factor, tolerance, DSM mosaic)`` of a view, checked (an opened Mosaic is
    taken as it is)."""
    mosaic = dtm if isinstance(dtm, Mosaic) else open_mosaic(dtm, "DTM")
    check_crs(mosaic.crs, str(mosaic.source))
    factor = decimation_factor(cell_m, mosaic.resolution_m, mosaic.source)
    tol = float(obstacle_tolerance_m)
    if not (math.isfinite(tol) and tol >= 0.0):
        raise TerrainError(f"obstacle_tolerance_m must be a finite length >= 0 m, got "
                           f"{obstacle_tolerance_m!r}")
    dsm_mosaic = dsm if dsm is None or isinstance(dsm, Mosaic) else open_mosaic(dsm, "DSM")
    if dsm_mosaic is not None:
        _check_dsm_grid(mosaic, dsm_mosaic)
    return mosaic, factor, tol, dsm_mosaic


def decimated_view(dtm: str | os.PathLike[str] | Mosaic, *,
                   dsm: str | os.PathLike[str] | Mosaic | None = None,
                   cell_m: float = DEFAULT_CELL_M, obstacle_tolerance_m: float = 0.5,
                   use_overviews: bool = True, cache_dir: str | os.PathLike[str] | None = None,
                   progress: ProgressFn | None = None) -> DecimatedView:
    """The decimated view of the mosaic (or single raster, or opened Mosaic) ``dtm`` at
    ``cell_m`` (m, a whole multiple of its resolution), one tile at a time (see the module's
    docstring).

    ``dsm``: a DSM mosaic on the same grid, for the obstacle share (DSM - DTM above
    ``obstacle_tolerance_m``, m). ``use_overviews``: take a tile's overview at the view's
    factor when it has one (and no DSM is given). ``cache_dir``: where the tiles' partial
    statistics are cached (default :func:`cache_root` / ``decimated``).
    """
    mosaic, factor, tol, dsm_mosaic = _inputs(dtm, dsm, cell_m, obstacle_tolerance_m)
    folder = Path(cache_dir) if cache_dir is not None else cache_root() / "decimated"
    rows, cols = -(-mosaic.height // factor), -(-mosaic.width // factor)
    acc = {"n_valid": np.zeros((rows, cols), np.int32), "sum_z": np.zeros((rows, cols)),
           "min_z": np.full((rows, cols), np.inf, np.float32),
           "max_z": np.full((rows, cols), -np.inf, np.float32),
           "sum_slope": np.zeros((rows, cols)), "n_slope": np.zeros((rows, cols), np.int32),
           "n_obstacle": np.zeros((rows, cols), np.int32)}
    overviews = np.zeros((rows, cols), bool)
    computed = 0
    jobs = [_Job(mosaic, tile, factor, dsm_mosaic, tol, use_overviews, hash_folder(folder))
            for tile in mosaic.tiles]
    keys = [job.key() for job in jobs]
    whole = folder / f"view-{_view_key(mosaic, factor, keys)}.npz"
    view = _load_view(whole, mosaic)
    if view is not None:
        if progress is not None:
            progress(len(jobs), len(jobs))
        return view
    for done, (job, key) in enumerate(zip(jobs, keys, strict=True), start=1):
        tile = job.tile
        entry = folder / f"{key}.npz"
        partial = _load_partial(entry)
        if partial is None:
            partial, used = job.compute()
            _store_partial(entry, partial, used)
            computed += 1
        else:
            used = bool(partial.pop("from_overviews"))
        r0, r1 = _block_span(tile.row_off, tile.height, factor)
        c0, c1 = _block_span(tile.col_off, tile.width, factor)
        at = (slice(r0, r1), slice(c0, c1))
        for k in ("n_valid", "sum_z", "sum_slope", "n_slope", "n_obstacle"):
            acc[k][at] += partial[k]
        np.minimum(acc["min_z"][at], partial["min_z"], out=acc["min_z"][at])
        np.maximum(acc["max_z"][at], partial["max_z"], out=acc["max_z"][at])
        overviews[at] |= used
        if progress is not None:
            progress(done, len(mosaic.tiles))
    view = _finish(mosaic, factor, acc, overviews, computed)
    _store_view(whole, view)
    return view


VIEW_ARRAYS = ("elevation_m", "elevation_min_m", "elevation_max_m", "slope_mean_deg",
               "obstacle_share", "valid_share", "from_overviews")
"""The arrays of a finished view kept whole in the cache (one file, not a tile's each)."""


def _view_key(mosaic: Mosaic, factor: int, tile_keys: list[str]) -> str:
    """The finished view's key: every tile's key (its content, DSM and parameters) with
    where it sits, and the mosaic's grid: what :func:`_finish` reads, nothing else."""
    text = json.dumps({"version": FORMAT_VERSION, "factor": factor,
                       "grid": [mosaic.height, mosaic.width, *tuple(mosaic.transform)[:6]],
                       "crs": str(mosaic.crs),
                       "tiles": [[k, t.row_off, t.col_off, t.height, t.width]
                                 for k, t in zip(tile_keys, mosaic.tiles, strict=True)]})
    return hashlib.blake2b(text.encode(), digest_size=16).hexdigest()


def _load_view(path: Path, mosaic: Mosaic) -> DecimatedView | None:
    """A finished view from the cache (every tile counted as cached), None when absent or
    unreadable (then assembled from the tiles' statistics)."""
    try:
        with np.load(path) as f:
            arrays = {k: f[k] for k in (*VIEW_ARRAYS, "grid")}
    except (OSError, KeyError, ValueError):
        return None
    cell_m, factor, origin_x_m, origin_y_m = (float(v) for v in arrays.pop("grid"))
    return DecimatedView(cell_m=cell_m, factor=int(factor), origin_x_m=origin_x_m,
                         origin_y_m=origin_y_m, crs=mosaic.crs, **arrays, tiles_computed=0,
                         tiles_cached=len(mosaic.tiles))


def _store_view(path: Path, view: DecimatedView) -> None:
    """Write to a temporary name and rename: a crash leaves no half-written view."""
    grid = np.array([view.cell_m, view.factor, view.origin_x_m, view.origin_y_m])
    _store_npz(path, {"grid": grid, **{k: getattr(view, k) for k in VIEW_ARRAYS}})


def _finish(mosaic: Mosaic, factor: int, acc: dict[str, np.ndarray], overviews: np.ndarray,
            computed: int) -> DecimatedView:
    """Means and shares from the summed partial statistics, flipped south-up; each sum is
    dropped as soon as its output is made (on 20 km at 8 m, every array is 6.25 M cells)."""
    def south_up(a: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(a[::-1].astype(np.float32, copy=False))

    def ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
        out = np.full(num.shape, np.nan)
        return south_up(np.divide(num, den, out=out, where=den > 0))

    n = acc.pop("n_valid")
    rows, cols = n.shape
    # Fine cells of each coarse cell inside the mosaic (the last row and column may be
    # partial); gaps between tiles count, as invalid.
    in_rows = np.minimum(mosaic.height - factor * np.arange(rows), factor)
    in_cols = np.minimum(mosaic.width - factor * np.arange(cols), factor)
    cell = factor * mosaic.resolution_m
    t = mosaic.transform
    return DecimatedView(
        cell_m=cell, factor=factor, origin_x_m=float(t.c), origin_y_m=float(t.f - rows * cell),
        crs=mosaic.crs, elevation_m=ratio(acc.pop("sum_z"), n),
        elevation_min_m=south_up(np.where(n > 0, acc.pop("min_z"), np.nan)),
        elevation_max_m=south_up(np.where(n > 0, acc.pop("max_z"), np.nan)),
        slope_mean_deg=ratio(acc.pop("sum_slope"), acc.pop("n_slope")),
        obstacle_share=ratio(acc.pop("n_obstacle"), n),
        valid_share=ratio(n, np.outer(in_rows, in_cols)),
        from_overviews=np.ascontiguousarray(overviews[::-1]), tiles_computed=computed,
        tiles_cached=len(mosaic.tiles) - computed)
