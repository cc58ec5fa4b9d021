"""Real LiDAR terrain (folder named by OMPL_TERRAIN_DATA; skipped without it).

The derived rasters beside each point file were gridded by the method the project uses
(TIN over class-2 points for the DTM, per-cell maximum for the DSM), so rebuilding them from
the points is a real-data oracle for :mod:`ompl_terrain.terrain.points`.
"""

from __future__ import annotations

import laspy
import numpy as np
import pytest
import rasterio
from rasterio.crs import CRS
from scipy import ndimage

from ompl_terrain.errors import TerrainError
from ompl_terrain.terrain.loaders import load_terrain
from ompl_terrain.terrain.points import grid_max
from ompl_terrain.terrain.raster import load_geotiff, write_geotiff

pytestmark = pytest.mark.realdata


def reference_corner(path) -> tuple[float, float]:
    """World ``(left, top)`` of a reference raster: the lattice to rebuild it on."""
    with rasterio.open(path) as ds:
        return ds.transform.c, ds.transform.f


def overlap(a, b):
    """Index slices of the common cells of two maps on the same lattice, ``(sa, sb)``."""
    res = a.resolution_m
    di = round((b.origin_y_m - a.origin_y_m) / res)
    dj = round((b.origin_x_m - a.origin_x_m) / res)
    assert abs(b.origin_y_m - a.origin_y_m - di * res) < 1e-6
    assert abs(b.origin_x_m - a.origin_x_m - dj * res) < 1e-6
    i0, j0 = max(0, di), max(0, dj)
    i1, j1 = min(a.shape[0], di + b.shape[0]), min(a.shape[1], dj + b.shape[1])
    return ((slice(i0, i1), slice(j0, j1)), (slice(i0 - di, i1 - di), slice(j0 - dj, j1 - dj)))


def test_isprs_town_obstacle_fraction(data_dir):
    # samp11 is a steep town hillside with buildings and trees. Independently of our
    # classifier, 29.7 % of its 1 m cells hold an "object" (class 1) return, so buildings and
    # trees cover a large share of the town but not most of it: 0.15-0.50 is the plausible
    # range, and the DSM-DTM classification should land within 0.08 of the object-cell share
    # (a little above it: on the steep slope a cell's highest ground return can exceed the
    # DTM at the cell centre by more than 0.5 m).
    d = data_dir / "isprs"
    m = load_geotiff(d / "isprs_samp11_dtm_1m.tif", d / "isprs_samp11_dsm_1m.tif")
    las = laspy.read(d / "isprs_samp11_labelled.laz")
    obj = np.asarray(las.classification) == 1
    hits = grid_max(np.asarray(las.x)[obj], np.asarray(las.y)[obj], np.ones(obj.sum()),
                    m.resolution_m, (m.origin_x_m, m.origin_y_m), m.shape)
    object_share = float(np.isfinite(hits)[m.valid].mean())
    assert 0.15 < m.obstacle_fraction() < 0.50
    assert abs(m.obstacle_fraction() - object_share) < 0.08
    # Inflation by a 1 m half-width only grows the mask; removing < 4 m² blobs only shrinks it.
    grown = load_geotiff(d / "isprs_samp11_dtm_1m.tif", d / "isprs_samp11_dsm_1m.tif",
                         inflation_radius_m=1.0)
    cleaned = load_geotiff(d / "isprs_samp11_dtm_1m.tif", d / "isprs_samp11_dsm_1m.tif",
                           min_obstacle_area_m2=4.0)
    assert (grown.obstacle >= m.obstacle).all() and (cleaned.obstacle <= m.obstacle).all()
    assert grown.obstacle_fraction() > m.obstacle_fraction() > cleaned.obstacle_fraction()


def test_tahoe_utm_pair_and_resampling_the_degree_dsm(data_dir):
    # A forest stand: the original (EPSG:4326) highest-hit minus bare-earth exceeds 0.5 m on
    # 52 % of its cells, computed here with plain numpy. The shipped UTM pair is a bilinear
    # reprojection of it, which smears crowns into the gaps, so allow 0.3-0.8 overall and
    # within 0.1 of the original-grid share.
    d = data_dir / "tahoe_pair"
    with rasterio.open(d / "tahoe_lidar_bareearth.tif") as a, \
            rasterio.open(d / "tahoe_lidar_highesthit.tif") as b:
        original_share = float(np.mean(b.read(1).astype(float) - a.read(1) > 0.5))
    dtm, dsm = d / "tahoe_bareearth_utm10_0.5m.tif", d / "tahoe_highesthit_utm10_0.5m.tif"
    m = load_geotiff(dtm, dsm)
    assert m.crs == CRS.from_epsg(32610) and m.resolution_m == 0.5
    assert 0.3 < m.obstacle_fraction() < 0.8
    assert abs(m.obstacle_fraction() - original_share) < 0.1
    # Resampling the degree DSM onto the UTM DTM grid reproduces the shipped UTM DSM.
    with pytest.raises(TerrainError, match="CRS EPSG:32610 vs EPSG:4326"):
        load_geotiff(dtm, d / "tahoe_lidar_highesthit.tif")
    r = load_geotiff(dtm, d / "tahoe_lidar_highesthit.tif", resample_dsm=True)
    diff = np.abs(r.surface_m - m.surface_m)[m.valid]
    assert np.median(diff) < 0.01 and np.quantile(diff, 0.99) < 0.05
    assert np.mean(r.obstacle == m.obstacle) > 0.999


@pytest.mark.parametrize("name", ["tahoe_lidar_bareearth.tif", "tahoe_lidar_highesthit.tif"])
def test_tahoe_degree_rasters_are_refused(data_dir, name):
    path = data_dir / "tahoe_pair" / name
    with pytest.raises(TerrainError, match="geographic") as info:
        load_terrain(path)
    assert str(path) in str(info.value) and "Reproject" in str(info.value)


def test_rebuild_isprs_quarry_dtm_from_its_laz(data_dir):
    d = data_dir / "isprs"
    ref_path = d / "isprs_samp53_dtm_1m.tif"
    ref = load_geotiff(ref_path, d / "isprs_samp53_dsm_1m.tif")
    m = load_terrain(d / "isprs_samp53_labelled.laz", align=reference_corner(ref_path))
    assert m.crs == CRS.from_epsg(32632)  # from the LAS GeoKeys, without pyproj
    sm, sr = overlap(m, ref)
    assert m.elevation_m[sm].shape == ref.shape  # our grid covers the reference grid
    both = m.valid[sm] & ref.valid[sr]
    assert both.sum() > 0.999 * ref.valid.sum()  # same convex hull
    diff = np.abs(m.elevation_m[sm] - ref.elevation_m[sr])[both]
    # Observed: median 8e-5 m, 99th percentile 0.025 m. The rest are quarry walls where the
    # 0.5 m-rounded northings make Delaunay ties that another triangulator breaks otherwise.
    assert np.median(diff) < 0.01 and np.quantile(diff, 0.95) < 0.05
    assert np.mean(m.obstacle[sm][both] == ref.obstacle[sr][both]) > 0.99
    # Default alignment (west edge at min x, north edge at max y) is the same lattice up to
    # the reference's float32 rounding of its corner (2.5 mm here).
    default = load_terrain(d / "isprs_samp53_labelled.laz")
    assert abs(default.origin_x_m - m.origin_x_m) < 0.01
    assert abs(default.origin_y_m - m.origin_y_m) < 0.01


def test_rebuild_bc_forest_tile_inside_the_four_tile_reference(data_dir):
    # The reference rasters were gridded from four tiles; away from our tile's hull edge
    # (> 5 m) the triangulation is the same, so the DTM must agree almost exactly.
    d = data_dir / "bc_forest"
    ref_path = d / "bcts_dtm_1m.tif"
    ref = load_geotiff(ref_path, d / "bcts_dsm_1m.tif")
    m = load_terrain(d / "bcts_bcts_1.laz", align=reference_corner(ref_path))
    assert m.crs == CRS.from_epsg(3005)  # GeoKeys, as laspy reads a LAS 1.2 file
    sm, sr = overlap(m, ref)
    inner = (ndimage.distance_transform_edt(m.valid) > 5)[sm] & ref.valid[sr]
    assert inner.sum() > 30_000
    diff = np.abs(m.elevation_m[sm] - ref.elevation_m[sr])[inner]
    assert np.median(diff) < 0.001 and np.quantile(diff, 0.99) < 0.01
    surface = np.abs(m.surface_m[sm] - ref.surface_m[sr])[inner]
    assert np.quantile(surface, 0.99) < 0.01


def test_real_rasters_load_and_windows_match(data_dir):
    hill = load_geotiff(data_dir / "slovenia_hill" / "TM1_564_146.tif")  # no nodata value set
    assert hill.shape == (1000, 1000) and hill.valid.all() and hill.crs == CRS.from_epsg(3794)
    x0, y0, _, _ = hill.bounds_world
    win = load_terrain(data_dir / "slovenia_hill" / "TM1_564_146.tif",
                       window=(x0 + 100.2, y0 + 250.7, x0 + 300.0, y0 + 420.5))
    np.testing.assert_array_equal(win.elevation_m, hill.elevation_m[250:421, 100:300])
    steep = load_geotiff(data_dir / "steep_hexbin" / "pdal_hexbin_dtm_1m.tif")
    assert 0.55 < steep.valid.mean() < 0.65  # README: 40 % nodata outside the hull


def test_real_point_map_roundtrips(data_dir, tmp_path):
    m = load_terrain(data_dir / "isprs" / "isprs_samp11_labelled.laz", inflation_radius_m=0.5)
    back = load_geotiff(write_geotiff(m, tmp_path / "samp11.tif"))
    assert back.fingerprint() == m.fingerprint() and back.crs == m.crs
