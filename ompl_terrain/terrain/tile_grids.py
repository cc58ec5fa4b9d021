"""A mosaic's per-tile gradient bounds, cached on disk, and a window's assembled from them.

The search's costliest grids that depend on the terrain alone are the bounds on |∇z| within
a radius (:meth:`~ompl_terrain.terrain.map.TerrainMap.max_gradient_within`: one maximum
filter per radius, half a second a window of 1.5 M cells for the radii a Hybrid-A* search
asks). A cell's bound depends only on the elevations within :func:`reach_cells` of it, so:

* **per tile** (:class:`TileGrids.compute`), the tile is loaded with a halo of one cell more
  than the reach (as a window loads it: :func:`~ompl_terrain.terrain.raster.load_geotiff`),
  its bounds computed, and the tile's own cells stored (south-up ``float32`` ``.npy``, with
  the tile's validity), keyed by the content hashes of every tile the halo reads, the
  radius and the resolution; each file is written under a temporary name and renamed;
* **per window** (:meth:`TileGrids.window_bound`), the cached cores are copied into place.
  Where that copy could differ from what the window computes, the window's own bound is
  computed instead, on the smallest boxes that hold those cells: within the reach of the
  window's edge (the window's filter clamps there), and within the reach of any cell
  invalid in the window or in its tile (an invalid cell's elevation is filled from its
  nearest valid cell, which depends on the extent read). Elsewhere the window's elevations
  within reach are the tile's, so the bound is the same number: the assembled grid is
  identical to the computed one (tests/test_tile_grids.py).

Obstacles, clearance and the guidance grids are not assembled: clearance is a distance to
the nearest blocked cell with no bound on its reach (the window's edge is blocked), and the
guidance grids depend on the goal.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from collections import OrderedDict
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from scipy import ndimage

from ompl_terrain.terrain.atomic_file import write_atomically
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.terrain.mosaic import Mosaic, Tile
from ompl_terrain.terrain.overview import cache_root, file_hash, hash_folder, tile_bounds

FORMAT_VERSION = 1
"""Version of the cached grids: bump it when their meaning changes."""

HALO_CELLS_BEYOND_REACH = 1
"""Halo cells beyond the reach: the implausible-cell check looks one cell around."""

MEMO_TILES = 8
"""Halo maps kept in memory while a window's radii are assembled or a tile's computed."""


def reach_cells(radius_m: float, resolution_m: float) -> int:
    """Cells either side whose elevations a cell's bound within ``radius_m`` reads: the
    maximum filter's half width (``ceil(r / res) + 1``), one more for the patch padding,
    one more for the patch's second row."""
    return int(math.ceil(radius_m / resolution_m)) + 3


def _radius_key(radius_m: float) -> float:
    return round(float(radius_m), 6)  # (as TerrainMap keys its bounds)


class TileGrids:
    """The per-tile gradient bounds of ``mosaic`` under ``folder`` (default
    :func:`~ompl_terrain.terrain.overview.cache_root` / ``grids``)."""

    def __init__(self, mosaic: Mosaic | str | os.PathLike[str],
                 folder: str | os.PathLike[str] | None = None) -> None:
        self._mosaic = mosaic  # (a source is opened when first needed: 100 headers, 1 s)
        self.folder = Path(folder) if folder is not None else cache_root() / "grids"
        self._hashes: dict[Path, str] = {}
        self._keys: dict[tuple[Path, float], str] = {}
        self._halo: OrderedDict[tuple[Path, int], TerrainMap] = OrderedDict()
        self.tiles_assembled = 0
        """Tile cores copied into windows."""
        self.cells_recomputed = 0
        """Window cells whose bound was computed, not copied (edges, invalid cells)."""

    @property
    def mosaic(self) -> Mosaic:
        """The mosaic (opened from its source on first use)."""
        if not isinstance(self._mosaic, Mosaic):
            from ompl_terrain.terrain.mosaic import open_mosaic

            self._mosaic = open_mosaic(self._mosaic, "DTM")
        return self._mosaic

    def __getstate__(self) -> dict[str, object]:  # (sent to Dask workers without memos)
        return {"mosaic": self._mosaic, "folder": self.folder}

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__init__(state["mosaic"], state["folder"])  # type: ignore[misc, arg-type]

    # --- per tile ---------------------------------------------------------------------------
    def _hash(self, path: Path) -> str:
        if path not in self._hashes:
            self._hashes[path] = file_hash(path, hash_folder(self.folder))
        return self._hashes[path]

    def _halo_bounds(self, tile: Tile, cells: int) -> tuple[float, float, float, float]:
        xmin, ymin, xmax, ymax = tile_bounds(self.mosaic, tile)
        pad = cells * self.mosaic.resolution_m
        return xmin - pad, ymin - pad, xmax + pad, ymax + pad

    def _halo_cells(self, radius_m: float) -> int:
        return reach_cells(radius_m, self.mosaic.resolution_m) + HALO_CELLS_BEYOND_REACH

    def key(self, tile: Tile, radius_m: float) -> str:
        """The cache key of ``tile``'s bound within ``radius_m``: the hashes and places of the
        tiles its halo reads, the radius, the resolution."""
        memo = (tile.path, _radius_key(radius_m))
        if memo in self._keys:
            return self._keys[memo]
        halo = self._halo_bounds(tile, self._halo_cells(radius_m))
        text = json.dumps({"version": FORMAT_VERSION, "radius_m": _radius_key(radius_m),
                           "resolution_m": self.mosaic.resolution_m,
                           "tile": [tile.row_off, tile.col_off, tile.height, tile.width],
                           "read": [[self._hash(t.path), t.row_off, t.col_off]
                                    for t in self.mosaic.tiles_in(halo)]})
        self._keys[memo] = hashlib.blake2b(text.encode(), digest_size=16).hexdigest()
        return self._keys[memo]

    def entries(self, tile: Tile, radius_m: float) -> tuple[Path, Path]:
        """``(bound, validity)`` files of ``tile``'s entry for ``radius_m``."""
        key = self.key(tile, radius_m)
        return self.folder / f"{key}.bound.npy", self.folder / f"{key}.valid.npy"

    def cached(self, tile: Tile, radius_m: float) -> tuple[np.ndarray, np.ndarray] | None:
        """``(bound, valid)`` of the tile's cells (south-up, memory-mapped), or None."""
        bound_path, valid_path = self.entries(tile, radius_m)
        try:
            bound = np.load(bound_path, mmap_mode="r")
            valid = np.load(valid_path, mmap_mode="r")
        except (OSError, ValueError):
            return None
        if bound.shape != (tile.height, tile.width) or valid.shape != bound.shape:
            return None
        return bound, valid  # (not kept: mapped pages would count in the process's RSS)

    def _halo_map(self, tile: Tile, cells: int) -> TerrainMap:
        from ompl_terrain.terrain.raster import load_geotiff

        key = (tile.path, cells)
        if key not in self._halo:
            halo = self._halo_bounds(tile, cells)
            self._halo[key] = load_geotiff(self.mosaic, window=halo, max_cells=2**62)
            while len(self._halo) > MEMO_TILES:
                self._halo.popitem(last=False)
        self._halo.move_to_end(key)
        return self._halo[key]

    def compute(self, tile: Tile, radii_m: Iterable[float]) -> int:
        """Compute and store ``tile``'s bounds for each radius not cached yet (one halo read
        for all, as wide as the widest needs); the number computed."""
        todo = [r for r in radii_m if self.cached(tile, r) is None]
        if not todo:
            return 0
        halo = self._halo_map(tile, max(self._halo_cells(r) for r in todo))
        res = self.mosaic.resolution_m
        xmin, ymin, _xmax, _ymax = tile_bounds(self.mosaic, tile)
        c0 = round((xmin - halo.origin_x_m) / res)
        r0 = round((ymin - halo.origin_y_m) / res)
        core = (slice(r0, r0 + tile.height), slice(c0, c0 + tile.width))
        for radius in todo:
            bound_path, valid_path = self.entries(tile, radius)
            _store(valid_path, halo.valid[core])
            _store(bound_path, halo.max_gradient_within(radius)[core])
        return len(todo)

    # --- per window -------------------------------------------------------------------------
    def window_bound(self, terrain: TerrainMap, radius_m: float) -> np.ndarray | None:
        """``terrain.max_gradient_within(radius_m)`` for a window of this mosaic, assembled
        from the cached tiles (see the module doc), or None when a tile it needs is not
        cached (the caller computes the window's own)."""
        res = self.mosaic.resolution_m
        if abs(terrain.resolution_m - res) > 1e-9 * res:
            return None
        rows, cols = terrain.shape
        bounds = terrain.bounds_world
        parts = []
        for tile in self.mosaic.tiles_in(bounds):
            entry = self.cached(tile, radius_m)
            if entry is None:
                return None
            parts.append((tile, entry))
        out = np.zeros((rows, cols), dtype=np.float32)
        tile_valid = np.zeros((rows, cols), dtype=bool)  # (False in gaps: computed there)
        for tile, (bound, valid) in parts:
            xmin, ymin, _xmax, _ymax = tile_bounds(self.mosaic, tile)
            # the tile's row 0 (south) and column 0 in the window's south-up cells
            i0 = round((ymin - terrain.origin_y_m) / res)
            j0 = round((xmin - terrain.origin_x_m) / res)
            wi, wj = slice(max(i0, 0), min(i0 + tile.height, rows)), \
                slice(max(j0, 0), min(j0 + tile.width, cols))
            ti, tj = slice(wi.start - i0, wi.stop - i0), slice(wj.start - j0, wj.stop - j0)
            out[wi, wj] = bound[ti, tj]
            tile_valid[wi, wj] = valid[ti, tj]
            self.tiles_assembled += 1
        reach = reach_cells(radius_m, res)
        for box in self._dirty_boxes(terrain, tile_valid, reach):
            self._recompute(terrain, radius_m, reach, out, box)
        return out

    @staticmethod
    def _dirty_boxes(terrain: TerrainMap, tile_valid: np.ndarray, reach: int
                     ) -> list[tuple[int, int, int, int]]:
        """``(row0, row1, col0, col1)`` boxes covering every cell whose copied bound could
        differ from the window's: the edge bands, and the reach around invalid cells."""
        rows, cols = terrain.shape
        boxes = [(0, min(reach, rows), 0, cols), (max(rows - reach, 0), rows, 0, cols),
                 (0, rows, 0, min(reach, cols)), (0, rows, max(cols - reach, 0), cols)]
        bad = ~terrain.valid | ~tile_valid
        if bad.any():
            near = ndimage.maximum_filter(bad.view(np.uint8), size=2 * reach + 1,
                                          mode="constant") > 0
            labels, _n = ndimage.label(near)
            boxes += [(s[0].start, s[0].stop, s[1].start, s[1].stop)
                      for s in ndimage.find_objects(labels) if s is not None]
        return boxes

    def _recompute(self, terrain: TerrainMap, radius_m: float, reach: int, out: np.ndarray,
                   box: tuple[int, int, int, int]) -> None:
        """The window's own bound on ``box``: computed on the box grown by the reach (clipped
        to the window, so the window's edges clamp it as they clamp the window's)."""
        rows, cols = terrain.shape
        r0, r1, c0, c1 = box
        g0, g1 = max(r0 - reach, 0), min(r1 + reach, rows)
        h0, h1 = max(c0 - reach, 0), min(c1 + reach, cols)
        z = terrain.elevation_m[g0:g1, h0:h1]
        if min(z.shape) < 2:  # (a map needs 2 x 2 cells: compute the window's whole)
            sub, g0, h0 = TerrainMap(terrain.elevation_m, np.zeros(terrain.shape, bool),
                                     np.ones(terrain.shape, bool),
                                     terrain.resolution_m), 0, 0
        else:
            sub = TerrainMap(z, np.zeros(z.shape, bool), np.ones(z.shape, bool),
                             terrain.resolution_m)
        bound = sub.max_gradient_within(radius_m)
        out[r0:r1, c0:c1] = bound[r0 - g0:r1 - g0, c0 - h0:c1 - h0]
        self.cells_recomputed += (r1 - r0) * (c1 - c0)

    def source(self, terrain: TerrainMap, radius_m: float) -> np.ndarray | None:
        """A :data:`~ompl_terrain.terrain.map.GradientSource`: :meth:`window_bound`."""
        return self.window_bound(terrain, radius_m)


def with_tile_grids(terrain: TerrainMap, mosaic: Mosaic | str | os.PathLike[str],
                    folder: str | os.PathLike[str] | None = None) -> TerrainMap:
    """``terrain`` (read from ``mosaic``, whole or a window of it) taking its gradient bounds
    from the mosaic's per-tile cache where every tile it needs is cached: the same arrays."""
    return dataclasses.replace(terrain, gradient_source=TileGrids(mosaic, folder).source)


def _store(path: Path, array: np.ndarray) -> None:
    """Write to a temporary name and rename: a crash leaves no half-written entry."""
    write_atomically(path, lambda f: np.save(f, np.ascontiguousarray(array)))
