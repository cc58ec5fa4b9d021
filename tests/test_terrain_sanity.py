"""Fill values and single-cell spikes in a DTM are marked invalid on load, with a warning that
counts them; cliffs, ridges and data edges are ground and stay."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import rasterio
from affine import Affine

from ompl_terrain.errors import TerrainWarning
from ompl_terrain.terrain.raster import load_geotiff
from ompl_terrain.terrain.sanity import implausible_cells


def _hills(rows: int = 40, cols: int = 50) -> np.ndarray:
    jj, ii = np.meshgrid(np.arange(cols, dtype=float), np.arange(rows, dtype=float))
    return 300.0 + 4.0 * np.sin(jj / 7.0) + 3.0 * np.cos(ii / 5.0)


def _write(path, z, nodata=None):
    rows, cols = z.shape
    with rasterio.open(path, "w", driver="GTiff", width=cols, height=rows, count=1,
                       dtype="float64", crs="EPSG:32633", nodata=nodata,
                       transform=Affine(1.0, 0.0, 500000.0, 0.0, -1.0, 5460000.0 + rows)) as ds:
        ds.write(z, 1)
    return path


def test_fill_values_and_spikes_become_invalid_with_a_count(tmp_path):
    z = _hills()
    z[5:8, 5:9] = -9999.0          # an undeclared nodata block (12 cells)
    z[20, 30] = -3.4e38            # a float32 fill value
    z[30, 10] = 1.0e6              # a spike beyond any ground
    z[12, 40] += 25.0              # a bird: 25 m over its neighbours
    z[33, 44] -= 18.0              # a lone pit
    path = _write(tmp_path / "dtm.tif", z)
    with pytest.warns(TerrainWarning, match=r"14 cell\(s\) beyond any ground.*2 single-cell"):
        terrain = load_geotiff(path)
    # Back to the file's north-up rows: row r of the file is terrain row rows-1-r.
    invalid = ~terrain.valid[::-1]
    expected = np.zeros(z.shape, dtype=bool)
    expected[5:8, 5:9] = True
    expected[20, 30] = expected[30, 10] = expected[12, 40] = expected[33, 44] = True
    assert np.array_equal(invalid, expected)
    # Filled from their neighbours, so slopes and guidance stay finite.
    assert np.all(terrain.elevation_m < 320.0) and np.all(terrain.elevation_m > 280.0)


def test_cliffs_ridges_and_data_edges_are_ground(tmp_path):
    z = _hills()
    z[:, 25:] += 30.0              # a 30 m quarry wall across the map
    z[10, :] += 15.0               # a one-cell-wide ridge (a dyke) along a row
    z[:, 0] = z[:, 1] + 17.0       # a seam along the data edge
    z[30:32, 40:42] += 12.0        # a 2 x 2 block (a hut left in the DTM)
    with warnings.catch_warnings():
        warnings.simplefilter("error", TerrainWarning)  # no warning at all
        terrain = load_geotiff(_write(tmp_path / "dtm.tif", z))
    assert terrain.valid.all()
    out_of_range, spikes = implausible_cells(z, np.ones(z.shape, bool), 1.0)
    assert not out_of_range.any() and not spikes.any()


def test_declared_nodata_is_not_counted_as_implausible(tmp_path):
    z = _hills()
    z[:10, :] = -9999.0
    with warnings.catch_warnings():
        warnings.simplefilter("error", TerrainWarning)
        terrain = load_geotiff(_write(tmp_path / "dtm.tif", z, nodata=-9999.0))
    assert (~terrain.valid).sum() == 10 * 50


def test_real_dtms_have_nothing_implausible(data_dir):
    """None of the shared real DTMs triggers it (each checked by hand when this was
    written: the ISPRS, Slovenian, lidR, PDAL, BC forest and Tahoe rasters)."""
    for path in sorted(data_dir.glob("*/*dtm*_1m.tif")) + [
            data_dir / "slovenia_hill" / "TM1_564_146.tif"]:
        with warnings.catch_warnings():
            warnings.simplefilter("error", TerrainWarning)
            load_geotiff(path)
