"""The decimated view of a mosaic (terrain/overview.py): block statistics of tiles cut from
one raster must equal those of the raster, computed directly; overviews, when present, give
the block means; each tile is reduced once, then read from its cache entry."""

from __future__ import annotations

import numpy as np
import pytest
from tile_sets import RES_M, X0, Y0, cut_tiles, north_up, rough_dtm, write_tif

from ompl_terrain.errors import TerrainError
from ompl_terrain.terrain.overview import CACHE_ENV, decimated_view

ROWS, COLS = 37, 53
ROW_EDGES, COL_EDGES = (0, 20, 37), (0, 11, 40, 53)  # column seams off the coarse cells
FACTOR = 4  # 8 m coarse cells on the 2 m grid


def blocks(a: np.ndarray, fill: float = np.nan) -> np.ndarray:
    """``a`` (north-up) padded to whole coarse cells, as (rows, FACTOR, cols, FACTOR)."""
    r, c = -(-a.shape[0] // FACTOR), -(-a.shape[1] // FACTOR)
    padded = np.pad(a.astype(np.float64), ((0, r * FACTOR - a.shape[0]),
                                           (0, c * FACTOR - a.shape[1])), constant_values=fill)
    return padded.reshape(r, FACTOR, c, FACTOR)


def south_up(a: np.ndarray) -> np.ndarray:
    return a[::-1]


def test_block_statistics_equal_those_of_the_whole_raster(tmp_path):
    dtm = rough_dtm(ROWS, COLS)
    dtm[3:6, 30:33] = -9999.0  # nodata cells inside a tile
    dsm = dtm + np.where(np.arange(COLS) % 7 == 0, 2.0, 0.1).astype(np.float32)
    cut_tiles(tmp_path / "dtm", dtm, ROW_EDGES, COL_EDGES, skip=[(1, 1)], nodata=-9999.0)
    cut_tiles(tmp_path / "dsm", dsm, ROW_EDGES, COL_EDGES)
    view = decimated_view(tmp_path / "dtm", dsm=tmp_path / "dsm", cell_m=8.0,
                          cache_dir=tmp_path / "cache")
    z = np.where(dtm == -9999.0, np.nan, dtm).astype(np.float64)
    z[20:37, 11:40] = np.nan  # the missing tile: a gap
    zb = blocks(z)
    with np.errstate(invalid="ignore"), pytest.warns(RuntimeWarning):
        mean, lo, hi = np.nanmean(zb, (1, 3)), np.nanmin(zb, (1, 3)), np.nanmax(zb, (1, 3))
    inside = blocks(np.ones((ROWS, COLS)), 0.0).sum(axis=(1, 3))
    n_valid = np.isfinite(zb).sum(axis=(1, 3))
    obstacle = blocks(np.where(np.isfinite(z), (dsm - dtm) > 0.5, 0.0), 0.0).sum(axis=(1, 3))
    assert view.shape == (10, 14) and view.cell_m == 8.0
    assert (view.origin_x_m, view.origin_y_m) == (X0, Y0 - 10 * 8.0)
    np.testing.assert_allclose(view.elevation_m, south_up(mean), rtol=1e-6)
    np.testing.assert_array_equal(view.elevation_min_m, south_up(lo).astype(np.float32))
    np.testing.assert_array_equal(view.elevation_max_m, south_up(hi).astype(np.float32))
    np.testing.assert_allclose(view.valid_share, south_up(n_valid / inside), rtol=1e-6)
    with np.errstate(invalid="ignore"):
        np.testing.assert_allclose(view.obstacle_share, south_up(obstacle / n_valid), rtol=1e-6)
    assert np.isnan(view.elevation_m[south_up(n_valid) == 0]).all()
    assert not view.from_overviews.any() and view.tiles_computed == 5


def test_mean_slope_of_a_plane_is_its_slope_across_the_seams(tmp_path):
    rows, cols = np.mgrid[0:ROWS, 0:COLS]
    plane = 100.0 + 0.3 * RES_M * cols - 0.2 * RES_M * rows  # 0.3 east, 0.2 south (m/m)
    cut_tiles(tmp_path / "dtm", plane, ROW_EDGES, COL_EDGES)
    view = decimated_view(tmp_path / "dtm", cell_m=8.0, cache_dir=tmp_path / "cache")
    expected = np.degrees(np.arctan(np.hypot(0.3, 0.2)))
    np.testing.assert_allclose(view.slope_mean_deg, expected, rtol=1e-5)


def test_overviews_give_the_block_means(tmp_path):
    dtm = rough_dtm(40, 48)  # tiles of 20 x 24 cells: edges on the coarse cells
    cut_tiles(tmp_path / "ov", dtm, (0, 20, 40), (0, 24, 48), overviews=[2, 4])
    cut_tiles(tmp_path / "plain", dtm, (0, 20, 40), (0, 24, 48))
    kw = dict(cell_m=8.0, cache_dir=tmp_path / "cache")
    from_ov = decimated_view(tmp_path / "ov", **kw)
    plain = decimated_view(tmp_path / "plain", **kw)
    forced = decimated_view(tmp_path / "ov", use_overviews=False, **kw)
    assert from_ov.from_overviews.all() and not plain.from_overviews.any()
    assert not forced.from_overviews.any()
    np.testing.assert_allclose(from_ov.elevation_m, plain.elevation_m, rtol=1e-6)
    np.testing.assert_array_equal(forced.elevation_max_m, plain.elevation_max_m)
    # An overview knows only the means: its block extremes are the mean.
    np.testing.assert_array_equal(from_ov.elevation_min_m, from_ov.elevation_m)
    assert (plain.elevation_max_m > plain.elevation_min_m).all()


def test_each_tile_is_reduced_once_and_a_changed_tile_again(tmp_path, monkeypatch):
    dtm = rough_dtm(ROWS, COLS)
    tiles = cut_tiles(tmp_path / "dtm", dtm, ROW_EDGES, COL_EDGES)
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "user_cache"))
    first = decimated_view(tmp_path / "dtm")
    entries = [p for p in (tmp_path / "user_cache" / "decimated").glob("*.npz")
               if not p.name.startswith("view-")]  # (the finished view is cached too)
    assert first.tiles_computed == 6 and len(entries) == 6
    again = decimated_view(tmp_path / "dtm")
    assert (again.tiles_computed, again.tiles_cached) == (0, 6)
    np.testing.assert_array_equal(again.elevation_m, first.elevation_m)
    changed = dtm.copy()
    changed[:20, :11] += 10.0  # tile (0, 0), rewritten in place under the same name
    tiles[0].unlink()
    cut_tiles(tmp_path / "new", changed, ROW_EDGES, COL_EDGES)
    (tmp_path / "new" / "tile_0_0.tif").rename(tiles[0])
    after = decimated_view(tmp_path / "dtm")
    assert after.tiles_computed == 1
    np.testing.assert_allclose(after.elevation_max_m[-1, 0], first.elevation_max_m[-1, 0] + 10)
    assert decimated_view(tmp_path / "dtm", cell_m=4.0).tiles_computed == 6  # other params
    for entry in (tmp_path / "user_cache" / "decimated").glob("*.npz"):
        entry.write_bytes(b"damaged")  # a damaged entry is recomputed, not trusted
    assert decimated_view(tmp_path / "dtm").tiles_computed == 6


def test_bad_parameters_are_named(tmp_path):
    cut_tiles(tmp_path / "dtm", rough_dtm(ROWS, COLS), ROW_EDGES, COL_EDGES)
    write_tif(tmp_path / "dsm.tif", rough_dtm(ROWS, COLS), north_up(RES_M, X0 + 1.0, Y0))
    with pytest.raises(TerrainError, match=r"cell_m = 7 m must be a whole multiple \(>= 1\) "
                                           r"of the mosaic's resolution 2 m"):
        decimated_view(tmp_path / "dtm", cell_m=7.0, cache_dir=tmp_path / "c")
    with pytest.raises(TerrainError, match=r"DSM .*dsm\.tif does not match DTM .*: x edges off"):
        decimated_view(tmp_path / "dtm", dsm=tmp_path / "dsm.tif", cache_dir=tmp_path / "c")
