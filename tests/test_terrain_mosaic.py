"""Mosaics as input (terrain/mosaic.py): tiles cut from one raster must read back as that
raster, cell for cell, through every kind of mosaic source; bad tile sets are refused with
the file named."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import shapely
from tile_sets import RES_M, X0, Y0, cut_tiles, north_up, rough_dtm, write_tif

from ompl_terrain.errors import ScenarioError, TerrainError
from ompl_terrain.scenario.files import scenario_from_dict
from ompl_terrain.scenario.from_rasters import option_message, scenario_tables
from ompl_terrain.terrain.budget import CellBudgetError
from ompl_terrain.terrain.loaders import load_terrain
from ompl_terrain.terrain.mosaic import open_mosaic
from ompl_terrain.terrain.raster import load_geotiff

ROWS, COLS = 37, 53
ROW_EDGES, COL_EDGES = (0, 20, 37), (0, 11, 40, 53)  # tiles of six different sizes


@pytest.fixture
def tiled(tmp_path):
    """``(whole raster, tile folder)``: the raster and the same data cut into 6 tiles."""
    data = rough_dtm(ROWS, COLS)
    whole = write_tif(tmp_path / "whole.tif", data, north_up())
    cut_tiles(tmp_path / "tiles", data, ROW_EDGES, COL_EDGES)
    return whole, tmp_path / "tiles"


def assert_same_map(a, b):
    assert a.shape == b.shape
    assert (a.origin_x_m, a.origin_y_m, a.resolution_m) == (b.origin_x_m, b.origin_y_m,
                                                            b.resolution_m)
    np.testing.assert_array_equal(a.valid, b.valid)
    np.testing.assert_array_equal(a.elevation_m, b.elevation_m)
    np.testing.assert_array_equal(a.obstacle, b.obstacle)
    assert a.crs == b.crs


def write_vrt(path, tiles, relative: bool):
    """A VRT written by hand (the format gdalbuildvrt writes), with SimpleSources."""
    sources = []
    for tile in tiles:
        i, j = (int(v) for v in tile.stem.split("_")[1:])
        r0, c0 = ROW_EDGES[i], COL_EDGES[j]
        h, w = ROW_EDGES[i + 1] - r0, COL_EDGES[j + 1] - c0
        name = tile.relative_to(path.parent) if relative else tile
        sources.append(
            f'<SimpleSource><SourceFilename relativeToVRT="{int(relative)}">{name}'
            f'</SourceFilename><SourceBand>1</SourceBand>'
            f'<SrcRect xOff="0" yOff="0" xSize="{w}" ySize="{h}"/>'
            f'<DstRect xOff="{c0}" yOff="{r0}" xSize="{w}" ySize="{h}"/></SimpleSource>')
    path.write_text(
        f'<VRTDataset rasterXSize="{COLS}" rasterYSize="{ROWS}"><SRS>EPSG:32632</SRS>'
        f'<GeoTransform>{X0}, {RES_M}, 0, {Y0}, 0, {-RES_M}</GeoTransform>'
        f'<VRTRasterBand dataType="Float32" band="1">{"".join(sources)}</VRTRasterBand>'
        f'</VRTDataset>')
    return path


def write_index(path, tiles, field="location"):
    """A tile index as gdaltindex writes it: footprints with the tile's path (relative)."""
    import pyogrio.raw

    geoms = []
    for tile in tiles:
        import rasterio

        with rasterio.open(tile) as ds:
            geoms.append(shapely.to_wkb(shapely.box(*ds.bounds)))
    locations = np.array([str(t.relative_to(path.parent)) for t in tiles], dtype=object)
    pyogrio.raw.write(path, geometry=np.array(geoms, dtype=object), field_data=[locations],
                      fields=[field], geometry_type="Polygon", crs="EPSG:32632",
                      driver="GPKG")
    return path


def test_every_kind_of_mosaic_reads_as_the_raster_it_was_cut_from(tiled, tmp_path):
    whole, folder = tiled
    reference = load_geotiff(whole)
    tiles = sorted(folder.glob("*.tif"))
    sources = [folder, str(folder / "tile_*.tif"),
               write_vrt(tmp_path / "rel.vrt", tiles, relative=True),
               write_vrt(folder / "abs.vrt", tiles, relative=False),
               write_index(tmp_path / "index.gpkg", tiles)]
    for source in sources:
        assert_same_map(load_terrain(source), reference)
    assert load_geotiff(folder).name == "tiles" == load_geotiff(str(folder / "*.tif")).name


def test_a_window_across_the_seams_reads_only_its_cells(tiled):
    whole, folder = tiled
    window = (X0 + 15.0, Y0 - 60.0, X0 + 90.5, Y0 - 21.0)  # over four tiles, two seams
    assert_same_map(load_geotiff(folder, window=window), load_geotiff(whole, window=window))


def test_dsm_mosaic_gives_the_obstacles_of_the_whole_dsm(tiled, tmp_path):
    whole, folder = tiled
    dsm = rough_dtm(ROWS, COLS)  # (same seed: equal to the DTM) ...
    dsm[5:9, 30:50] += 3.0  # ... with a wall across the seam of two tiles
    whole_dsm = write_tif(tmp_path / "dsm.tif", dsm, north_up())
    cut_tiles(tmp_path / "dsm_tiles", dsm, ROW_EDGES, COL_EDGES)
    a = load_geotiff(folder, tmp_path / "dsm_tiles", inflation_radius_m=2.0)
    b = load_geotiff(whole, whole_dsm, inflation_radius_m=2.0)
    assert_same_map(a, b)
    assert a.obstacle.sum() > 80


def test_gaps_between_tiles_are_nodata(tmp_path):
    data = rough_dtm(ROWS, COLS)
    cut_tiles(tmp_path / "tiles", data, ROW_EDGES, COL_EDGES, skip=[(0, 1)], nodata=-9999.0)
    m = load_geotiff(tmp_path / "tiles")
    north_up_valid = m.valid[::-1]
    assert not north_up_valid[0:20, 11:40].any()
    assert north_up_valid[20:, :].all() and north_up_valid[0:20, :11].all()
    assert m.shape == (ROWS, COLS)


def test_overlapping_tiles_must_agree(tiled, tmp_path):
    whole, folder = tiled
    data = rough_dtm(ROWS, COLS)
    # An extra tile over a seam with the same values is fine...
    write_tif(folder / "extra.tif", data[10:30, 5:25], north_up() @ _shift(5, 10))
    assert_same_map(load_geotiff(folder), load_geotiff(whole))
    # ... one with a value changed is refused, naming both files.
    changed = data[10:30, 5:25].copy()
    changed[12, 3] += 0.25
    write_tif(folder / "extra.tif", changed, north_up() @ _shift(5, 10))
    with pytest.raises(TerrainError, match=r"extra\.tif and .*tile_1_0\.tif overlap with "
                                           r"different values \(by up to 0\.25"):
        open_mosaic(folder, "DTM")


def _shift(cols: int, rows: int):
    from affine import Affine

    return Affine.translation(cols, rows)


@pytest.mark.parametrize("bad, match", [
    (dict(crs="EPSG:32633"), r"odd\.tif: CRS EPSG:32633 differs from the mosaic's EPSG:32632"),
    (dict(res=1.0), r"odd\.tif: resolution 1 m differs from the mosaic's 2 m"),
    (dict(x0=X0 + 0.5), r"odd\.tif: its x edge .* is off the mosaic's pixel grid"),
])
def test_a_tile_on_another_grid_is_named(tiled, bad, match):
    _whole, folder = tiled
    res = bad.get("res", RES_M)
    write_tif(folder / "odd.tif", rough_dtm(4, 4),
              north_up(res, bad.get("x0", X0 + 200.0), Y0), crs=bad.get("crs", "EPSG:32632"))
    with pytest.raises(TerrainError, match=match):
        load_geotiff(folder)


def test_missing_and_empty_sources_are_named(tiled, tmp_path):
    _whole, folder = tiled
    tiles = sorted(folder.glob("*.tif"))
    vrt = write_vrt(tmp_path / "m.vrt", tiles, relative=True)
    index = write_index(tmp_path / "i.gpkg", tiles)
    no_field = write_index(tmp_path / "f.gpkg", tiles, field="path")
    moved = tiles[2].rename(tmp_path / "moved.tif")
    with pytest.raises(TerrainError, match=rf"VRT {vrt}: its source .*{tiles[2].name} does "
                                           "not exist"):
        load_geotiff(vrt)
    with pytest.raises(TerrainError, match=rf"tile index {index}: its tile .*{tiles[2].name}"):
        load_geotiff(index)
    with pytest.raises(TerrainError, match=r"has no 'location' field \(fields: path\)"):
        load_geotiff(no_field)
    moved.unlink()
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(TerrainError, match=rf"DTM directory {empty} holds no GeoTIFF tile"):
        load_geotiff(empty)
    with pytest.raises(TerrainError, match=r"pattern .*nothing_\*\.tif matches no file"):
        load_geotiff(str(tmp_path / "nothing_*.tif"))


def test_budget_error_of_a_mosaic_suggests_a_crop(tiled, tmp_path, monkeypatch):
    whole, folder = tiled
    with pytest.raises(CellBudgetError, match=r"the mosaic spans x \[512000, 512106\], y "
                                              r"\[5402926, 5403000\] \(m\): read only the "
                                              r"window .*terrain\.crop"):
        load_geotiff(folder, max_cells=ROWS * COLS - 1)
    window = (X0 + 10.0, Y0 - 40.0, X0 + 30.0, Y0 - 10.0)
    assert load_geotiff(folder, window=window, max_cells=200).shape == (15, 10)
    # A scenario names a crop around its start and goal; the command line says --crop.
    monkeypatch.setenv("OMPL_TERRAIN_MAX_CELLS", str(ROWS * COLS - 1))
    raw = scenario_tables(folder, (X0 + 20.0, Y0 - 20.0), (X0 + 80.0, Y0 - 50.0))
    source = tmp_path / "s.toml"
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(raw, source).terrain()
    expected = "terrain.crop = [511520, 5402450, 512580, 5403480]"
    assert expected in str(err.value)
    assert "--crop 511520,5402450,512580,5403480" in option_message(str(err.value), source)
    raw["terrain"]["crop"] = list(window)
    assert scenario_from_dict(raw, source).terrain().shape == (15, 10)


def test_cli_terrain_reads_a_window_of_a_mosaic(tiled, capsys):
    from ompl_terrain.cli import main as cli

    whole, folder = tiled
    crop = f"{X0 + 10},{Y0 - 40},{X0 + 30},{Y0 - 10}"
    assert cli.main(["terrain", str(folder / "*.tif"), "--crop", crop]) == 0
    text = capsys.readouterr().out
    stats = json.loads(text[text.index("{"):text.rindex("}") + 1])
    reference = load_geotiff(whole, window=(X0 + 10, Y0 - 40, X0 + 30, Y0 - 10))
    assert (stats["rows"], stats["cols"]) == reference.shape == (15, 10)
    assert stats["elevation_max_m"] == pytest.approx(float(reference.elevation_m.max()))
    assert cli.main(["terrain", str(folder), "--crop", "1,2,3"]) == 2
    assert "--crop expects XMIN,YMIN,XMAX,YMAX" in capsys.readouterr().err


def test_cli_plan_on_a_mosaic_beyond_the_budget_plans_out_of_core(tiled, tmp_path,
                                                                   monkeypatch, capsys):
    from ompl_terrain.cli import main as cli

    _whole, folder = tiled
    monkeypatch.setenv("OMPL_TERRAIN_MAX_CELLS", str(ROWS * COLS - 1))
    monkeypatch.setenv("OMPL_TERRAIN_CACHE_DIR", str(tmp_path / "cache"))
    # Not refused for its size (run/mosaic_plan.py plans it in windows); its start, on the
    # rough surface's 27 degree slope, is refused, named in map coordinates as given.
    assert cli.main(["plan", "--dtm", str(folder), "--start", f"{X0 + 20},{Y0 - 20}",
                     "--goal", f"{X0 + 80},{Y0 - 50}", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "beyond the vehicle's maximum climbable slope" in err
    assert f"in map coordinates the start is ({X0 + 20:.2f}, {Y0 - 20:.2f})" in err
    assert "--crop" not in err
    assert not (tmp_path / "out").exists()


def test_a_window_read_opens_only_the_tiles_it_touches(tiled):
    import rasterio
    from rasterio.errors import RasterioIOError
    from rasterio.windows import Window

    whole, folder = tiled
    mosaic = open_mosaic(folder)
    with mosaic.open() as ds, rasterio.open(whole) as ref:
        (folder / "tile_1_2.tif").write_bytes(b"not a GeoTIFF")  # the south-east tile
        north_west = Window(0, 0, 40, 20)  # tiles (0, 0) and (0, 1) only
        np.testing.assert_array_equal(ds.read(1, window=north_west),
                                      ref.read(1, window=north_west))
        with pytest.raises(RasterioIOError):
            ds.read(1, window=Window(40, 20, 13, 17))


def test_a_scenario_file_names_a_relative_glob_and_a_file_with_brackets_is_a_file(tiled,
                                                                                  tmp_path):
    from ompl_terrain.scenario.files import load_scenario

    whole, folder = tiled
    scenario = tmp_path / "s.toml"
    scenario.write_text(
        'name = "s"\nframe = "crs"\n[terrain]\ndtm = "tiles/tile_*.tif"\n'
        f"crop = [{X0 + 10}, {Y0 - 40}, {X0 + 30}, {Y0 - 10}]\n"
        f"[start]\nx = {X0 + 15}\ny = {Y0 - 15}\n[goal]\nx = {X0 + 25}\ny = {Y0 - 35}\n")
    window = (X0 + 10, Y0 - 40, X0 + 30, Y0 - 10)
    assert_same_map(load_scenario(scenario).terrain(), load_geotiff(whole, window=window))
    odd = shutil.copy(whole, tmp_path / "dtm[1].tif")  # a glob's syntax, but a file
    assert_same_map(load_geotiff(odd), load_geotiff(whole))
