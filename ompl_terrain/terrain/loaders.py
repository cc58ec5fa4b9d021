"""One entry point for every terrain file: dispatch on the extension.

``.tif``/``.tiff`` and mosaics (a ``.vrt``, a directory or glob of tiles, a ``.gpkg`` tile
index: :mod:`~ompl_terrain.terrain.mosaic`) go to
:func:`~ompl_terrain.terrain.raster.load_geotiff` (``dsm`` is an optional DSM raster path);
``.xyz``/``.txt``/``.csv``/``.las``/``.laz`` go to
:func:`~ompl_terrain.terrain.points.load_points` (``dsm`` is a bool: build the DSM from
the points, default True).
"""

from __future__ import annotations

import inspect
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ompl_terrain.errors import TerrainError
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.terrain.mosaic import MOSAIC_SUFFIXES, is_mosaic_source

RASTER_EXTENSIONS = (".tif", ".tiff")
POINT_EXTENSIONS = (".xyz", ".txt", ".csv", ".las", ".laz")


def _check_options(func: Callable[..., Any], options: dict[str, Any], source: Path) -> None:
    """Raise a TerrainError naming unknown keyword options (instead of a TypeError)."""
    params = inspect.signature(func).parameters
    allowed = sorted(n for n, p in params.items() if p.kind is inspect.Parameter.KEYWORD_ONLY)
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise TerrainError(f"{source}: unknown option(s) {', '.join(unknown)} for "
                           f"{func.__name__}; allowed: {', '.join(allowed)}")


def load_terrain(source: str | os.PathLike[str], *,
                 dsm: str | os.PathLike[str] | bool | None = None,
                 **options: Any) -> TerrainMap:
    """Load a terrain file as a :class:`TerrainMap`, choosing the loader by extension.

    Rasters: ``dsm`` is a DSM path or None; options as for ``load_geotiff`` (metres).
    Point files: ``dsm`` is None (= True) or a bool; options as for ``load_points``.
    A mosaic's map takes its gradient bounds from the per-tile cache ``ompl-terrain
    prepare`` fills (:func:`~ompl_terrain.terrain.tile_grids.with_tile_grids`).
    """
    # The readers are imported here, not above: rasterio and scipy's interpolation take
    # about a second to import, and a synthetic map needs neither.
    if not isinstance(source, (str, os.PathLike)) or not str(source).strip():
        raise TerrainError(f"load_terrain expects the path of a terrain file, got "
                           f"{type(source).__name__} {source!r}")
    path = Path(source)
    ext = path.suffix.lower()
    if ext in RASTER_EXTENSIONS or is_mosaic_source(path):
        from ompl_terrain.terrain.raster import load_geotiff

        _check_options(load_geotiff, options, path)
        terrain = load_geotiff(path, dsm, **options)
        if not is_mosaic_source(path):
            return terrain
        from ompl_terrain.terrain.tile_grids import with_tile_grids

        return with_tile_grids(terrain, path)  # (what `prepare` cached, where it did)
    if ext in POINT_EXTENSIONS:
        from ompl_terrain.terrain.points import load_points
        if dsm is not None and not isinstance(dsm, bool):
            raise TerrainError(f"{path}: a point file builds its own DSM; pass dsm=True/False, "
                               f"not {dsm!r}")
        _check_options(load_points, options, path)
        return load_points(path, dsm=True if dsm is None else dsm, **options)
    known = RASTER_EXTENSIONS + MOSAIC_SUFFIXES + POINT_EXTENSIONS
    raise TerrainError(f"{path}: unknown terrain file extension {ext or '(none)'!r}; expected "
                       f"one of {', '.join(known)}, or a directory of tiles")
