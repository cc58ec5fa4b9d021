"""terrain/tile_grids.py: a window's gradient bounds assembled from per-tile caches are the
very arrays the window computes itself (its own ``max_gradient_within``), across seams, at
the window's edges, beside a gap between tiles and around spikes and nodata cells."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest
from tile_sets import X0, Y0, cut_tiles, north_up, rough_dtm

from ompl_terrain.errors import TerrainWarning
from ompl_terrain.terrain.mosaic import open_mosaic
from ompl_terrain.terrain.raster import load_geotiff
from ompl_terrain.terrain.tile_grids import TileGrids

ROWS, COLS = 150, 190
EDGES_R = (0, 70, ROWS)
EDGES_C = (0, 60, 130, COLS)  # six tiles of differing sizes; (1, 2) left out: a gap
RADII_M = (0.8, 3.2, 7.5)


@pytest.fixture(scope="module")
def mosaic(tmp_path_factory):
    z = rough_dtm(ROWS, COLS, seed=4) * 3.0  # (steep: the bounds vary cell to cell)
    z[40, 61] += 60.0     # a spike beside the seam between tiles (0, 0) and (0, 1)
    z[69, 100] = -9999.0  # a fill value on the seam between the rows of tiles
    z[100:104, 20:23] = np.nan
    root = tmp_path_factory.mktemp("grids")
    cut_tiles(root / "tiles", z, EDGES_R, EDGES_C, transform=north_up(res=1.0),
              skip=[(1, 2)], nodata=float("nan"))
    return open_mosaic(root / "tiles", "DTM")


WINDOWS = {
    "across every seam": (X0 + 5.0, Y0 - 140.0, X0 + 180.0, Y0 - 8.0),
    "one tile's inside": (X0 + 70.0, Y0 - 60.0, X0 + 120.0, Y0 - 10.0),
    "beside the gap": (X0 + 100.0, Y0 - ROWS, X0 + COLS, Y0 - 40.0),
    "the whole mosaic": None,
}


def load(mosaic, window):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TerrainWarning)  # (the spike and the fill value)
        return load_geotiff(mosaic, window=window)


@pytest.mark.parametrize("name", list(WINDOWS))
def test_assembled_bounds_are_the_computed_ones(mosaic, tmp_path, name):
    grids = TileGrids(mosaic, tmp_path / "cache")
    for tile in mosaic.tiles:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", TerrainWarning)
            assert grids.compute(tile, RADII_M) == len(RADII_M)
    window = load(mosaic, WINDOWS[name])
    for radius in RADII_M:
        assembled = grids.window_bound(window, radius)
        computed = window.max_gradient_within(radius)
        assert assembled is not None and assembled.dtype == computed.dtype
        np.testing.assert_array_equal(assembled, computed, err_msg=f"{name}, r={radius}")
    # most cells were copied, not computed again (the edges and the invalid cells' reach)
    assert grids.cells_recomputed < len(RADII_M) * window.valid.size
    served = dataclasses.replace(window, gradient_source=grids.source)
    np.testing.assert_array_equal(served.max_gradient_within(RADII_M[1]),
                                  window.max_gradient_within(RADII_M[1]))


def test_a_window_with_an_uncached_tile_is_computed_by_the_window(mosaic, tmp_path):
    grids = TileGrids(mosaic, tmp_path / "cache")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TerrainWarning)
        grids.compute(mosaic.tiles[0], RADII_M[:1])
    window = load(mosaic, WINDOWS["across every seam"])
    assert grids.window_bound(window, RADII_M[0]) is None
    assert grids.compute(mosaic.tiles[0], RADII_M[:1]) == 0  # (cached: nothing computed)


def test_a_changed_neighbour_is_a_new_key(tmp_path):
    import rasterio

    from ompl_terrain.terrain.mosaic import open_mosaic as reopen

    cut_tiles(tmp_path / "tiles", rough_dtm(60, 90), (0, 60), (0, 30, 60, 90),
              transform=north_up(res=1.0))
    before = TileGrids(reopen(tmp_path / "tiles"), tmp_path / "cache")
    keys = {t.path.name: before.key(t, RADII_M[0]) for t in before.mosaic.tiles}
    with rasterio.open(tmp_path / "tiles" / "tile_0_1.tif", "r+") as ds:  # the middle tile
        z = ds.read(1)
        z[30, 0] += 1.0  # (on its west edge: within the halo of the west tile)
        ds.write(z, 1)
    after = TileGrids(reopen(tmp_path / "tiles"), tmp_path / "cache")
    changed = {t.path.name for t in after.mosaic.tiles
               if after.key(t, RADII_M[0]) != keys[t.path.name]}
    assert changed == {"tile_0_0.tif", "tile_0_1.tif", "tile_0_2.tif"}  # (each halo reads it)
    small = TileGrids(reopen(tmp_path / "tiles"), tmp_path / "cache")
    assert small.key(small.mosaic.tiles[0], RADII_M[0]) != small.key(small.mosaic.tiles[0],
                                                                      RADII_M[1])


def test_a_mosaic_loaded_by_load_terrain_reads_what_prepare_cached(mosaic, tmp_path,
                                                                   monkeypatch):
    from ompl_terrain.terrain.loaders import load_terrain

    monkeypatch.setenv("OMPL_TERRAIN_CACHE_DIR", str(tmp_path / "cache"))
    grids = TileGrids(mosaic.source)  # (the default folder: $OMPL_TERRAIN_CACHE_DIR/grids)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TerrainWarning)
        for tile in grids.mosaic.tiles:
            grids.compute(tile, RADII_M[:1])
        terrain = load_terrain(mosaic.source)
    assert terrain.gradient_source is not None
    plain = dataclasses.replace(terrain, gradient_source=None)
    np.testing.assert_array_equal(terrain.max_gradient_within(RADII_M[0]),
                                  plain.max_gradient_within(RADII_M[0]))
    assert grids.folder.is_dir() and terrain.gradient_source(terrain, RADII_M[0]) is not None
