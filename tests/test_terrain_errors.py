"""Bad terrain input gets a TerrainError naming the file and the problem (or a warning)."""

from __future__ import annotations

import contextlib
import re
from pathlib import Path

import numpy as np
import pytest
import rasterio
from affine import Affine

from ompl_terrain.errors import TerrainError
from ompl_terrain.terrain import raster as raster_mod
from ompl_terrain.terrain.loaders import load_terrain
from ompl_terrain.terrain.points import load_points
from ompl_terrain.terrain.raster import load_geotiff, write_geotiff

X0, Y0 = 500_000.0, 4_000_000.0
T = Affine(1.0, 0.0, X0, 0.0, -1.0, Y0)


def tif(path: Path, data=None, *, transform=T, crs="EPSG:32632", nodata=None) -> Path:
    data = np.arange(30.0).reshape(5, 6) if data is None else data
    with rasterio.open(path, "w", driver="GTiff", width=data.shape[1], height=data.shape[0],
                       count=1, dtype="float64", crs=crs, transform=transform,
                       nodata=nodata) as dst:
        dst.write(data, 1)
    return path


@contextlib.contextmanager
def raises(match: str, path: Path | None = None):
    """Expect a TerrainError whose message matches ``match`` (any case) and names ``path``."""
    with pytest.raises(TerrainError) as info:
        yield info
    message = str(info.value)
    assert re.search(match, message, re.I | re.S), f"{match!r} not in {message!r}"
    if path is not None:
        assert str(path) in message, f"{path} not named in {message!r}"


# --- rasters ------------------------------------------------------------------------------
def test_missing_raster_and_dsm(tmp_path):
    with raises("does not exist", tmp_path / "nope.tif"):
        load_geotiff(tmp_path / "nope.tif")
    dtm = tif(tmp_path / "dtm.tif")
    with raises("does not exist", tmp_path / "no_dsm.tif"):
        load_geotiff(dtm, tmp_path / "no_dsm.tif")


def test_unreadable_and_non_raster_files(tmp_path):
    text = tmp_path / "notes.tif"
    text.write_text("this is not a GeoTIFF\n")
    with raises("not a readable raster", text):
        load_geotiff(text)
    empty = tmp_path / "empty.tiff"
    empty.write_bytes(b"")
    with raises("not a readable raster", empty):
        load_terrain(empty)


def test_raster_without_crs_warns_that_metres_are_assumed(tmp_path):
    path = tif(tmp_path / "nocrs.tif", crs=None)
    with pytest.warns(UserWarning, match="metres are assumed"):
        m = load_geotiff(path)
    assert m.crs is None and m.valid.all()


@pytest.mark.parametrize(("crs", "match"), [("EPSG:4326", "geographic.*reproject"),
                                            ("EPSG:2229", "foot.*not metres")])
def test_non_metric_crs_is_refused(tmp_path, crs, match):
    t = Affine(1e-5, 0, -120.0, 0, -1e-5, 39.0) if crs == "EPSG:4326" else T
    path = tif(tmp_path / "deg.tif", transform=t, crs=crs)
    with raises(match, path):
        load_geotiff(path)


def test_nodata_everywhere(tmp_path):
    path = tif(tmp_path / "void.tif", np.full((4, 4), -9999.0), nodata=-9999.0)
    with raises("nodata everywhere", path):
        load_geotiff(path)
    nan = tif(tmp_path / "nan.tif", np.full((4, 4), np.nan))
    with raises("nodata everywhere", nan):
        load_geotiff(nan)


@pytest.mark.parametrize(("kind", "match"), [
    ("crs", "CRS EPSG:32632 vs EPSG:32633"),
    ("shape", r"shape \(5, 6\) vs \(5, 7\)"),
    ("transform", "transform"),
])
def test_dtm_dsm_mismatch_names_the_difference(tmp_path, kind, match):
    dtm = tif(tmp_path / "dtm.tif")
    kwargs = {"crs": dict(crs="EPSG:32633"), "shape": dict(data=np.zeros((5, 7))),
              "transform": dict(transform=T @ Affine.translation(0.5, 0))}[kind]
    dsm = tif(tmp_path / "dsm.tif", **kwargs)
    with pytest.raises(TerrainError, match=match) as info:
        load_geotiff(dtm, dsm)
    assert str(dtm) in str(info.value) and str(dsm) in str(info.value)
    assert "resample_dsm=True" in str(info.value)


def test_resampling_needs_both_crs(tmp_path):
    dtm = tif(tmp_path / "dtm.tif")
    dsm = tif(tmp_path / "dsm.tif", crs=None, transform=T @ Affine.translation(0.5, 0))
    with raises("has no CRS", dsm):
        load_geotiff(dtm, dsm, resample_dsm=True)


def test_rotated_and_non_square_rasters_are_refused(tmp_path):
    rot = tif(tmp_path / "rot.tif", transform=Affine(1.0, 0.2, X0, 0.2, -1.0, Y0))
    with raises("rotated or sheared", rot):
        load_geotiff(rot)
    rect = tif(tmp_path / "rect.tif", transform=Affine(1.0, 0, X0, 0, -2.0, Y0))
    with raises("non-square pixels", rect):
        load_geotiff(rect)


def test_bad_windows(tmp_path):
    path = tif(tmp_path / "dtm.tif")
    with raises("does not overlap", path):
        load_geotiff(path, window=(X0 + 100, Y0 - 3, X0 + 200, Y0 - 1))
    with raises("xmin < xmax", path):
        load_geotiff(path, window=(X0 + 3, Y0 - 3, X0 + 1, Y0 - 1))
    with raises("xmin, ymin, xmax, ymax", path):
        load_geotiff(path, window=(X0, Y0))


def test_write_leaves_no_partial_file(tmp_path, monkeypatch):
    m = load_geotiff(tif(tmp_path / "dtm.tif"))
    target = tmp_path / "cache.tif"
    target.write_bytes(b"old contents")

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(raster_mod.os, "replace", broken_replace)
    with raises("disk full", target):
        write_geotiff(m, target)
    assert target.read_bytes() == b"old contents"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cache.tif", "dtm.tif"]
    monkeypatch.undo()
    with raises("cannot write", tmp_path / "no_dir" / "x.tif"):
        write_geotiff(m, tmp_path / "no_dir" / "x.tif")


# --- point files --------------------------------------------------------------------------
def xyz(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


SQUARE = f"{X0} {Y0} 1 2\n{X0 + 5} {Y0} 1 2\n{X0} {Y0 + 5} 1 2\n{X0 + 5} {Y0 + 5} 1 2\n"


def test_missing_and_empty_point_files(tmp_path):
    with raises("does not exist", tmp_path / "none.xyz"):
        load_points(tmp_path / "none.xyz")
    empty = xyz(tmp_path / "empty.xyz", "# only a comment\n\n")
    with raises("empty", empty):
        load_points(empty, crs="EPSG:32632")
    bad_las = tmp_path / "junk.las"
    bad_las.write_bytes(b"\x00" * 64)
    with raises("cannot read LAS/LAZ", bad_las):
        load_points(bad_las)


def test_too_few_ground_points_and_collinear_points(tmp_path):
    few = xyz(tmp_path / "few.xyz", f"{X0} {Y0} 1 2\n{X0 + 5} {Y0} 1 2\n{X0} {Y0 + 5} 9 1\n"
                                     f"{X0 + 5} {Y0 + 5} 9 1\n")
    with raises("at least 3 distinct ground points", few):
        load_points(few, crs="EPSG:32632")
    dup = xyz(tmp_path / "dup.xyz", f"{X0} {Y0} 1 2\n{X0} {Y0} 2 2\n{X0 + 5} {Y0 + 5} 1 2\n")
    with raises("at least 3 distinct", dup):
        load_points(dup, crs="EPSG:32632")
    line = xyz(tmp_path / "line.xyz", "".join(f"{X0 + k} {Y0 + 2 * k} {k} 2\n" for k in range(6)))
    with raises("collinear", line):
        load_points(line, crs="EPSG:32632")


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_non_finite_point_coordinates(tmp_path, bad):
    path = xyz(tmp_path / "nan.xyz", SQUARE + f"{X0 + 1} {Y0 + 1} {bad} 2\n")
    with raises("NaN or infinite", path):
        load_points(path, crs="EPSG:32632")


@pytest.mark.parametrize("res", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_resolution(tmp_path, res):
    path = xyz(tmp_path / "sq.xyz", SQUARE)
    with raises("resolution must be > 0", path):
        load_points(path, resolution_m=res, crs="EPSG:32632")


def test_malformed_point_lines(tmp_path):
    ragged = xyz(tmp_path / "ragged.xyz", SQUARE + f"{X0} {Y0}\n")
    with raises("cannot parse", ragged):
        load_points(ragged, crs="EPSG:32632")
    two = xyz(tmp_path / "two.csv", f"{X0},{Y0}\n{X0 + 1},{Y0}\n")
    with raises("at least 3 columns", two):
        load_points(two, crs="EPSG:32632")
    word = xyz(tmp_path / "word.txt", SQUARE + f"{X0} {Y0} high 2\n")
    with raises("cannot parse", word):
        load_points(word, crs="EPSG:32632")
    frac = xyz(tmp_path / "frac.txt", SQUARE.replace(" 1 2\n", " 1 2.5\n"))
    with raises("class", frac):
        load_points(frac, crs="EPSG:32632")


def test_geographic_points_are_refused(tmp_path):
    path = xyz(tmp_path / "deg.xyz", SQUARE)
    with raises("geographic", path):
        load_points(path, crs="EPSG:4326")


# --- dispatch -----------------------------------------------------------------------------
def test_loader_dispatch_errors(tmp_path):
    odd = tmp_path / "terrain.png"
    odd.write_bytes(b"")
    with raises("unknown terrain file extension '.png'", odd):
        load_terrain(odd)
    with raises("unknown terrain file extension '.none.'", tmp_path / "noext"):
        load_terrain(tmp_path / "noext")
    dtm = tif(tmp_path / "dtm.tif")
    with raises("unknown option.*resolution_m", dtm):
        load_terrain(dtm, resolution_m=2.0)
    pts = xyz(tmp_path / "sq.xyz", SQUARE)
    with raises("builds its own DSM", pts):
        load_terrain(pts, dsm=dtm)
    with raises("unknown option.*window", pts):
        load_terrain(pts, window=(0, 0, 1, 1))


def test_grids_smaller_than_two_by_two_name_the_file(tmp_path):
    path = tif(tmp_path / "dtm.tif")
    with raises("at least 2x2", path):
        load_geotiff(path, window=(X0 + 1.2, Y0 - 3.5, X0 + 1.8, Y0 - 1.5))  # one column
    pts = xyz(tmp_path / "sq.xyz", SQUARE)
    with raises("at least 2x2", pts):
        load_points(pts, resolution_m=6.0, crs="EPSG:32632")  # 1 x 1 cell
