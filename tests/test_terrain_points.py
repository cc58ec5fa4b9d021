"""Point clouds gridded over a Delaunay TIN: exact surfaces, hulls, DSM obstacles, formats."""

from __future__ import annotations

from pathlib import Path

import laspy
import numpy as np
import pytest
from laspy.vlrs.known import GeoKeyDirectoryVlr, GeoKeyEntryStruct, WktCoordinateSystemVlr
from rasterio.crs import CRS

from ompl_terrain.errors import TerrainError
from ompl_terrain.terrain.loaders import load_terrain
from ompl_terrain.terrain.points import grid_geometry, grid_max, grid_tin, load_points
from ompl_terrain.terrain.raster import load_geotiff, write_geotiff

X0, Y0 = 494_000.0, 5_420_000.0  # UTM-sized coordinates to exercise precision (m)


def write_xyz(path: Path, pts: np.ndarray, header: str = "") -> Path:
    lines = [header] if header else []
    lines += [" ".join(repr(float(v)) if k < 3 else str(int(v)) for k, v in enumerate(p))
              for p in pts]
    path.write_text("\n".join(lines) + "\n")
    return path


def write_las(path: Path, xyz: np.ndarray, classes: np.ndarray, *,
              geokeys: dict[int, int] | None = None, wkt: str | None = None) -> Path:
    hdr = laspy.LasHeader(point_format=1, version="1.2")
    hdr.offsets = xyz.min(axis=0)
    hdr.scales = [0.001, 0.001, 0.001]
    if geokeys:
        geo = GeoKeyDirectoryVlr()
        geo.geo_keys = []
        for key_id, value in sorted(geokeys.items()):
            key = GeoKeyEntryStruct()
            key.id, key.tiff_tag_location, key.count, key.value_offset = key_id, 0, 1, value
            geo.geo_keys.append(key)
        geo.geo_keys_header.number_of_keys = len(geo.geo_keys)
        hdr.vlrs.append(geo)
    if wkt is not None:
        hdr.vlrs.append(WktCoordinateSystemVlr(wkt))
    las = laspy.LasData(hdr)
    las.x, las.y, las.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    las.classification = classes.astype(np.uint8)
    las.write(path)
    return path


def plane(x, y):
    return 250.0 + 0.3 * (x - X0) - 0.2 * (y - Y0)


def test_tin_reproduces_a_plane_exactly():
    rng = np.random.default_rng(11)
    x = X0 + rng.uniform(0, 30, 400)
    y = Y0 + rng.uniform(0, 20, 400)
    origin, shape = grid_geometry(x, y, 0.7)
    z, valid = grid_tin(x, y, plane(x, y), 0.7, origin, shape)
    assert valid.mean() > 0.8
    gx, gy = np.meshgrid(origin[0] + (np.arange(shape[1]) + 0.5) * 0.7,
                         origin[1] + (np.arange(shape[0]) + 0.5) * 0.7)
    np.testing.assert_allclose(z[valid], plane(gx, gy)[valid], rtol=0, atol=1e-9)


def test_tin_reproduces_a_piecewise_linear_roof_exactly():
    # z = |x - 5| + 0.5 y on an integer lattice: linear on every lattice square, so any
    # Delaunay triangulation of the lattice interpolates it exactly.
    gx, gy = np.meshgrid(np.arange(11.0), np.arange(11.0))
    x, y = gx.ravel() + X0, gy.ravel() + Y0
    roof = lambda x, y: np.abs(x - X0 - 5) + 0.5 * (y - Y0)  # noqa: E731
    z, valid = grid_tin(x, y, roof(x, y), 0.5, (X0, Y0), (20, 20))
    assert valid.all()
    cx, cy = np.meshgrid(X0 + (np.arange(20) + 0.5) * 0.5, Y0 + (np.arange(20) + 0.5) * 0.5)
    np.testing.assert_allclose(z, roof(cx, cy), rtol=0, atol=1e-9)


def test_tin_on_one_triangle_matches_barycentric_values_and_the_hull():
    x = np.array([0.0, 10.2, 0.0]) + X0
    y = np.array([0.0, 0.0, 10.2]) + Y0
    zs = np.array([1.0, 4.0, -2.0])
    z, valid = grid_tin(x, y, zs, 1.0, (X0, Y0), (11, 11))
    ii, jj = np.indices((11, 11))
    np.testing.assert_array_equal(valid, ii + jj <= 9)  # centre (j+.5, i+.5) inside x+y<10.2
    u, v = (jj + 0.5) / 10.2, (ii + 0.5) / 10.2      # barycentric weights of vertices 2, 3
    expected = zs[0] * (1 - u - v) + zs[1] * u + zs[2] * v
    np.testing.assert_allclose(z[valid], expected[valid], atol=1e-9)
    assert np.isnan(z[~valid]).all()


def test_duplicate_points_are_averaged():
    x = np.array([0.0, 2.0, 0.0, 2.0, 1.0, 1.0]) + X0
    y = np.array([0.0, 0.0, 2.0, 2.0, 1.0, 1.0]) + Y0
    zs = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 3.0])  # two points at the centre: mean 2
    z, valid = grid_tin(x, y, zs, 1.0, (X0 + 0.5, Y0 + 0.5), (1, 1))  # one centre at (1, 1)
    assert valid.all() and z[0, 0] == pytest.approx(2.0, abs=1e-12)


def test_grid_alignment_modes():
    x = np.array([10.3, 14.9])
    y = np.array([20.6, 23.2])
    assert grid_geometry(x, y, 1.0, "extent") == ((10.3, 23.2 - 3.0), (3, 5))
    assert grid_geometry(x, y, 1.0, "resolution") == ((10.0, 20.0), (4, 5))
    (ox, oy), shape = grid_geometry(x, y, 0.5, (0.25, 0.25))
    assert (ox, oy, shape) == (pytest.approx(10.25), pytest.approx(20.25), (6, 10))


def test_grid_max_bins_points_like_gdal():
    # A point on a vertical cell edge goes east, on a horizontal edge south (north-up rule).
    m = grid_max(np.array([1.0, 0.5, 2.0]), np.array([0.5, 1.0, 2.0]), np.array([5.0, 7.0, 9.0]),
                 1.0, (0.0, 0.0), (2, 2))
    assert m[0, 1] == 5.0 and m[0, 0] == 7.0 and m[1, 1] == 9.0 and np.isnan(m[1, 0])


def scene_points() -> tuple[np.ndarray, np.ndarray]:
    """Ground on a 0.5 m lattice over 20 x 16 m, plus a 3 x 2 m 'building' 4 m high."""
    gx, gy = np.meshgrid(np.arange(0, 20.01, 0.5), np.arange(0, 16.01, 0.5))
    ground = np.column_stack([gx.ravel() + X0, gy.ravel() + Y0])
    ground = np.column_stack([ground, plane(ground[:, 0], ground[:, 1]), np.full(len(ground), 2)])
    bx, by = np.meshgrid(np.arange(5.25, 8.0, 0.5), np.arange(4.25, 6.0, 0.5))  # cells 5-7, 4-5
    roof = np.column_stack([bx.ravel() + X0, by.ravel() + Y0])
    roof = np.column_stack([roof, plane(roof[:, 0], roof[:, 1]) + 4.0, np.full(len(roof), 6)])
    pts = np.vstack([ground, roof])
    return pts, pts[:, 3].astype(int)


def test_xyz_file_gives_the_dtm_from_ground_and_obstacles_from_all_returns(tmp_path):
    pts, _ = scene_points()
    path = write_xyz(tmp_path / "scene.xyz", pts)
    m = load_points(path, crs="EPSG:32632", align="resolution")
    assert m.shape == (16, 20) and (m.origin_x_m, m.origin_y_m) == (X0, Y0)
    assert m.valid.all() and m.crs == CRS.from_epsg(32632)
    cx, cy = np.meshgrid(X0 + np.arange(20) + 0.5, Y0 + np.arange(16) + 0.5)
    np.testing.assert_allclose(m.elevation_m, plane(cx, cy), atol=1e-9)  # roof ignored
    assert m.obstacle.sum() == 3 * 2 and m.obstacle[4:6, 5:8].all()
    inflated = load_points(path, crs="EPSG:32632", align="resolution", inflation_radius_m=1.0)
    assert inflated.obstacle.sum() == 5 * 4 - 4
    assert load_points(path, crs="EPSG:32632", dsm=False).obstacle.sum() == 0
    assert load_points(path, crs="EPSG:32632", min_obstacle_area_m2=7).obstacle.sum() == 0


def test_xyz_format_comments_commas_header_and_missing_classes(tmp_path):
    text = ("x,y,z\n# a comment line\n"
            f"{X0},{Y0},1.0  # trailing comment\n{X0 + 4} {Y0} 2.0\n"
            f"{X0},\t{Y0 + 4},3.0\n{X0 + 4},{Y0 + 4},4.0\n")
    path = tmp_path / "pts.csv"
    path.write_text(text)
    with pytest.warns(UserWarning, match="no classification"):
        m = load_points(path, crs="EPSG:32632", resolution_m=2.0)
    assert m.shape == (2, 2) and m.valid.all()
    # Bilinear over the square's corners: the mean at the centre.
    assert m.elevation_at(2.0, 2.0) == pytest.approx(2.5, abs=1e-9)
    with pytest.warns(UserWarning) as record:
        load_points(path, resolution_m=2.0)
    messages = " | ".join(str(w.message) for w in record)
    assert "metres are assumed" in messages and "no classification" in messages


def test_no_ground_class_warns_and_uses_all_points(tmp_path):
    pts = np.array([[X0, Y0, 1, 1], [X0 + 4, Y0, 1, 1], [X0, Y0 + 4, 1, 1], [X0 + 4, Y0 + 4, 1, 1]])
    with pytest.warns(UserWarning, match="no ground"):
        m = load_points(write_xyz(tmp_path / "p.txt", pts), crs="EPSG:32632", resolution_m=1.0)
    assert m.valid.all() and np.allclose(m.elevation_m, 1.0)


def test_las_and_laz_with_crs_from_geokeys_or_wkt(tmp_path):
    pts, classes = scene_points()
    # Model type 1 (projected), geographic base 4326 listed before the projected 32632.
    las = write_las(tmp_path / "scene.las", pts[:, :3], classes,
                    geokeys={1024: 1, 2048: 4326, 3072: 32632})
    laz = write_las(tmp_path / "scene.laz", pts[:, :3], classes,
                    wkt=CRS.from_epsg(32633).to_wkt())
    a = load_terrain(las, align="resolution")
    b = load_terrain(laz, align="resolution")
    assert a.crs == CRS.from_epsg(32632) and b.crs == CRS.from_epsg(32633)
    assert a.obstacle.sum() == b.obstacle.sum() == 6
    np.testing.assert_allclose(a.elevation_m, b.elevation_m, atol=2e-3)  # 1 mm LAS scale
    assert load_terrain(las, crs="EPSG:32631").crs == CRS.from_epsg(32631)  # override
    geographic = write_las(tmp_path / "deg.las", pts[:, :3], classes, geokeys={1024: 2, 2048: 4326})
    with pytest.raises(TerrainError, match="geographic"):
        load_terrain(geographic)


def test_point_map_roundtrips_through_geotiff(tmp_path):
    pts, _ = scene_points()
    m = load_points(write_xyz(tmp_path / "s.xyz", pts[::3]), crs="EPSG:32632", resolution_m=0.7)
    assert not m.valid.all()  # some cells outside the hull of the thinned points
    back = load_geotiff(write_geotiff(m, tmp_path / "s.tif"))
    assert back.fingerprint() == m.fingerprint()
    np.testing.assert_array_equal(back.surface_m[m.valid], m.surface_m[m.valid])
