"""GeoTIFF loading and writing, on rasters the tests write with rasterio (known answers)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import rasterio
from affine import Affine
from rasterio.crs import CRS

from ompl_terrain.errors import TerrainError
from ompl_terrain.terrain.loaders import load_terrain
from ompl_terrain.terrain.raster import load_geotiff, raster_info, write_geotiff

UTM32 = CRS.from_epsg(32632)
X0, Y0 = 512_000.0, 5_403_000.0  # world top-left corner of the test rasters (m)


def write_tif(path: Path, data: np.ndarray, transform: Affine, *, crs=UTM32,
              nodata: float | None = None, dtype: str = "float64") -> Path:
    """Write ``data`` (file orientation: row 0 = first row of the file) as a GeoTIFF."""
    with rasterio.open(path, "w", driver="GTiff", width=data.shape[1], height=data.shape[0],
                       count=1, dtype=dtype, crs=crs, transform=transform,
                       nodata=nodata) as dst:
        dst.write(data.astype(dtype), 1)
    return path


def north_up(res: float, x0: float = X0, y0: float = Y0) -> Affine:
    return Affine(res, 0.0, x0, 0.0, -res, y0)


def test_north_up_raster_maps_world_points_to_the_right_cells(tmp_path):
    rows, cols, res = 6, 8, 2.0
    data = 100.0 * np.arange(rows)[:, None] + np.arange(cols)[None, :]  # = 100 r + c
    data[0, 0] = -9999.0   # nodata value at the north-west corner
    data[5, 7] = np.nan    # NaN at the south-east corner
    path = write_tif(tmp_path / "dtm.tif", data, north_up(res), nodata=-9999.0)
    m = load_geotiff(path)
    assert m.shape == (rows, cols) and m.resolution_m == res
    assert (m.origin_x_m, m.origin_y_m) == (X0, Y0 - rows * res)  # lower-left corner
    assert m.crs == UTM32
    assert not m.valid[rows - 1, 0] and not m.valid[0, cols - 1] and m.valid.sum() == 46
    with rasterio.open(path) as ds:
        for r in range(rows):
            for c in range(cols):
                xw, yw = ds.xy(r, c)  # world centre of file pixel (r, c), from rasterio
                i, j = m.cell_of_local(*m.world_to_local(xw, yw))
                assert (i, j) == (rows - 1 - r, c)
                assert m.local_to_world(*m.cell_centre_local(i, j)) == pytest.approx((xw, yw))
                if m.valid[i, j]:
                    assert m.elevation_at(*m.world_to_local(xw, yw)) == data[r, c]
        # Just inside each world corner of the raster.
        e = 1e-6
        corners = {(X0 + e, Y0 - e): (rows - 1, 0), (X0 + cols * res - e, Y0 - e): (rows - 1, 7),
                   (X0 + e, Y0 - rows * res + e): (0, 0),
                   (X0 + cols * res - e, Y0 - rows * res + e): (0, cols - 1)}
        for (xw, yw), cell in corners.items():
            assert m.cell_of_local(*m.world_to_local(xw, yw)) == cell
            r, c = ds.index(xw, yw)
            assert (rows - 1 - r, c) == cell


def test_tilted_plane_elevation_and_directional_slope(tmp_path):
    rows, cols, res = 30, 40, 0.5
    bx, by = 0.12, -0.07  # dz/dx, dz/dy (m/m), world axes
    t = north_up(res)
    cols_c, rows_c = np.meshgrid(np.arange(cols) + 0.5, np.arange(rows) + 0.5)
    xw, yw = t @ (cols_c, rows_c)
    data = 300.0 + bx * (xw - X0) + by * (yw - Y0)
    m = load_geotiff(write_tif(tmp_path / "plane.tif", data, t))
    rng = np.random.default_rng(7)
    for lx, ly in rng.uniform([res, res], [m.width_m - res, m.height_m - res], size=(40, 2)):
        wx, wy = m.local_to_world(lx, ly)
        assert m.elevation_at(lx, ly) == pytest.approx(300 + bx * (wx - X0) + by * (wy - Y0),
                                                       abs=1e-9)
        for heading in (0.0, 0.5 * math.pi, -0.3, 2.5):
            expected = math.atan(bx * math.cos(heading) + by * math.sin(heading))
            assert m.slope_along_rad(lx, ly, heading) == pytest.approx(expected, abs=1e-12)


def test_south_up_raster_is_not_flipped(tmp_path):
    data = np.arange(12.0).reshape(3, 4)  # row 0 = south when the y step is positive
    m = load_geotiff(write_tif(tmp_path / "s.tif", data, Affine(1.0, 0, X0, 0, 1.0, Y0)))
    assert (m.origin_x_m, m.origin_y_m) == (X0, Y0)
    np.testing.assert_array_equal(m.elevation_m, data)


def box_rasters(tmp_path: Path, res: float = 1.0) -> tuple[Path, Path]:
    """A flat DTM with three DSM boxes: 12 cells x 2 m, 1 cell x 0.6 m, 4 cells x 0.4 m."""
    dtm = np.full((20, 20), 50.0)
    dsm = dtm.copy()
    dsm[2:5, 3:7] += 2.0
    dsm[10, 10] += 0.6
    dsm[15:17, 15:17] += 0.4
    dtm[0, 19] = -1.0  # nodata
    t = north_up(res)
    return (write_tif(tmp_path / "dtm.tif", dtm, t, nodata=-1.0),
            write_tif(tmp_path / "dsm.tif", dsm, t, nodata=-1.0))


def test_dtm_dsm_obstacles_min_area_and_inflation(tmp_path):
    dtm, dsm = box_rasters(tmp_path)
    assert load_geotiff(dtm).obstacle.sum() == 0  # no DSM, no obstacles
    m = load_geotiff(dtm, dsm)
    assert m.obstacle.sum() == 13
    assert m.obstacle[19 - 4:19 - 1, 3:7].all()  # file rows 2..4 are south-up rows 17..15
    assert load_geotiff(dtm, dsm, obstacle_tolerance_m=0.3).obstacle.sum() == 17
    assert load_geotiff(dtm, dsm, min_obstacle_area_m2=2.0).obstacle.sum() == 12
    grown = load_geotiff(dtm, dsm, min_obstacle_area_m2=2.0, inflation_radius_m=1.0)
    assert grown.obstacle.sum() == 5 * 6 - 4
    np.testing.assert_allclose(m.surface_m[m.valid] - m.elevation_m[m.valid] >= 0, True)


def test_window_read_equals_the_slice_of_a_full_read(tmp_path):
    rng = np.random.default_rng(3)
    rows, cols, res = 40, 50, 0.5
    dtm = 200 + np.cumsum(rng.normal(0, 0.05, (rows, cols)), axis=1)
    dtm[5:8, 30:33] = np.nan
    dsm = dtm + (rng.random((rows, cols)) > 0.97) * 3.0
    t = north_up(res)
    dtm_p = write_tif(tmp_path / "dtm.tif", dtm, t, nodata=np.nan)
    dsm_p = write_tif(tmp_path / "dsm.tif", dsm, t, nodata=np.nan)
    opts = dict(inflation_radius_m=1.2)
    full = load_geotiff(dtm_p, dsm_p, **opts)
    ox, oy = full.origin_x_m, full.origin_y_m
    for lx0, ly0, lx1, ly1 in [(3.3, 2.2, 17.6, 11.1), (0.0, 0.0, 25.0, 20.0),
                               (-10.0, 12.25, 8.0, 40.0)]:  # interior, full, clipped
        win = load_geotiff(dtm_p, dsm_p, window=(ox + lx0, oy + ly0, ox + lx1, oy + ly1), **opts)
        j0, i0 = max(math.floor(lx0 / res), 0), max(math.floor(ly0 / res), 0)
        j1, i1 = min(math.ceil(lx1 / res), cols), min(math.ceil(ly1 / res), rows)
        sl = (slice(i0, i1), slice(j0, j1))
        assert win.shape == (i1 - i0, j1 - j0)
        assert (win.origin_x_m, win.origin_y_m) == pytest.approx((ox + j0 * res, oy + i0 * res))
        np.testing.assert_array_equal(win.valid, full.valid[sl])
        np.testing.assert_array_equal(win.obstacle, full.obstacle[sl])
        v = win.valid
        np.testing.assert_array_equal(win.elevation_m[v], full.elevation_m[sl][v])
        np.testing.assert_array_equal(win.surface_m[v], full.surface_m[sl][v])


def test_dsm_on_another_grid_is_resampled_when_asked(tmp_path):
    res, n = 1.0, 20
    plane = lambda x, y: 10 + 0.2 * (x - X0) - 0.1 * (y - Y0)  # noqa: E731
    t_dtm = north_up(res)
    t_dsm = north_up(res, X0 + 0.5, Y0 - 0.5)  # shifted half a pixel east and south
    cc, rr = np.meshgrid(np.arange(n) + 0.5, np.arange(n) + 0.5)
    dtm = plane(*(t_dtm @ (cc, rr)))
    dsm = plane(*(t_dsm @ (cc, rr)))
    dsm[5:7, 5:7] += 1.6  # 2x2 DSM pixels: the DTM centre at their common corner sees 1.6,
    dtm_p = write_tif(tmp_path / "dtm.tif", dtm, t_dtm)  # edge neighbours 0.8, corners 0.4
    dsm_p = write_tif(tmp_path / "dsm.tif", dsm, t_dsm)
    m = load_geotiff(dtm_p, dsm_p, resample_dsm=True)
    assert m.obstacle.sum() == 5
    with pytest.raises(TerrainError, match="transform"):
        load_geotiff(dtm_p, dsm_p)


def test_write_then_read_gives_the_same_map(tmp_path):
    dtm, dsm = box_rasters(tmp_path)
    m = load_geotiff(dtm, dsm, inflation_radius_m=1.0)
    out = write_geotiff(m, tmp_path / "cache.tif")
    info = raster_info(out)
    assert info["ompl_terrain_map"] and info["count"] == 3 and info["crs"] == "EPSG:32632"
    back = load_geotiff(out)
    assert back.fingerprint() == m.fingerprint()
    np.testing.assert_array_equal(back.obstacle, m.obstacle)
    np.testing.assert_array_equal(back.valid, m.valid)
    np.testing.assert_array_equal(back.surface_m[m.valid], m.surface_m[m.valid])
    assert back.crs == m.crs and back.name == m.name
    assert list(tmp_path.glob(".*")) == []  # no temporary file left behind
    # A window of the cached map reads the stored bands too.
    x0, y0, _, _ = m.bounds_world
    part = load_terrain(out, window=(x0 + 2, y0 + 14, x0 + 8, y0 + 18))
    np.testing.assert_array_equal(part.obstacle, m.obstacle[14:18, 2:8])


def test_load_terrain_dispatches_rasters(tmp_path):
    dtm, dsm = box_rasters(tmp_path)
    tiff = tmp_path / "dtm2.TIFF"
    tiff.write_bytes(dtm.read_bytes())
    assert load_terrain(tiff, dsm=dsm).obstacle.sum() == 13
    assert load_terrain(dtm, dsm=dsm, min_obstacle_area_m2=2.0).obstacle.sum() == 12


@pytest.mark.parametrize("nodata, dtype", [(np.nan, "float32"), (np.nan, "float64"),
                                           (-9999.0, "float32"), (None, "float32")])
def test_validity_is_gdals_mask_whichever_way_it_is_read(tmp_path, nodata, dtype):
    """A NaN nodata is read without GDAL's masked read, another nodata (GDAL compares it with
    a tolerance) or none with it: either way, a valid cell is exactly one GDAL does not mask
    and whose value is finite, and its elevation is the file's."""
    rng = np.random.default_rng(7)
    data = 250.0 + 0.1 * np.arange(12)[None, :] + rng.uniform(0.0, 0.01, (9, 12))
    data[rng.random(data.shape) < 0.2] = np.nan
    data[4, 5] = np.inf
    data[2, 3] = -9999.0 if nodata is not None and not np.isnan(nodata) else 250.3
    path = write_tif(tmp_path / "dtm.tif", data, north_up(1.0), nodata=nodata, dtype=dtype)
    with rasterio.open(path) as ds:
        band = ds.read(1, masked=True)
    expected = ~np.ma.getmaskarray(band) & np.isfinite(np.ma.getdata(band))
    m = load_geotiff(path)
    assert np.array_equal(m.valid[::-1], expected)
    assert np.array_equal(m.elevation_m[::-1][expected], np.ma.getdata(band)[expected])
    assert m.valid[::-1][2, 3] == (nodata is None or np.isnan(nodata))
    assert m.valid.sum() > 0.6 * m.valid.size
