"""Regression tests for issue 34 ("bad input, second round"): each input used to give wrong
terrain, destroy a file, hang, leave a partial output set or an unclear error. The item
numbers are the issue's."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest
import rasterio
from affine import Affine
from test_scenario import X0, Y0, ground, write_tif

from ompl_terrain.cli import main as cli
from ompl_terrain.errors import OmplTerrainError, ProblemError, ScenarioError, TerrainError

ROWS, COLS = 40, 60


def write_raster(path: Path, values: np.ndarray, dtype: str, *, scale: float = 1.0,
                 offset: float = 0.0, nodata: float | None = None, units: str | None = None,
                 res: float = 1.0) -> Path:
    """A north-up GeoTIFF of the stored ``values`` with GDAL's scale, offset and unit."""
    rows, cols = values.shape
    with rasterio.open(path, "w", driver="GTiff", width=cols, height=rows, count=1,
                       dtype=dtype, crs="EPSG:32633", nodata=nodata,
                       transform=Affine(res, 0.0, X0, 0.0, -res, Y0 + rows * res)) as ds:
        ds.write(values.astype(dtype), 1)
        ds.scales, ds.offsets = (scale,), (offset,)
        if units is not None:
            ds.set_band_unit(1, units)
    return path


def hills(rows: int = ROWS, cols: int = COLS) -> np.ndarray:
    """Elevations (m) with centimetre detail: 300 m plus gentle waves."""
    i, j = np.mgrid[0:rows, 0:cols]
    return 300.0 + 2.0 * np.sin(j / 7.0) + 1.5 * np.cos(i / 5.0)


def plan_args(dtm: Path, *extra: str) -> list[str]:
    return ["plan", "--dtm", str(dtm), "--start", f"{X0 + 10},{Y0 + 20}", "--goal",
            f"{X0 + 50},{Y0 + 20}", "--no-figures", "--no-smooth", "--planner-param",
            "anytime=false", *extra]


# --- 1 and 12: scale, offset, unit; whole metres --------------------------------------------
@pytest.mark.parametrize("dtype, scale, offset", [("int16", 0.1, 0.0), ("int32", 0.01, 0.0),
                                                  ("int16", 0.01, 250.0),
                                                  ("uint16", 0.5e-2, -20.0)])
def test_a_scaled_integer_dtm_reads_as_its_elevations(tmp_path, dtype, scale, offset):
    """Item 1: decimetres as int16 with scale 0.1 read as 2,521-3,308 m, centimetres as int32
    as "nodata everywhere". The oracle: the stored integers times scale plus offset, which
    are the float elevations to within half a step."""
    from ompl_terrain.terrain.raster import load_geotiff, raster_info

    z = hills()
    stored = np.round((z - offset) / scale)
    path = write_raster(tmp_path / "dtm.tif", stored, dtype, scale=scale, offset=offset,
                        nodata=0)
    terrain = load_geotiff(path)
    np.testing.assert_allclose(terrain.elevation_m, z[::-1], atol=0.5 * scale + 1e-9)
    info = raster_info(path)
    assert (info["scale"], info["offset"]) == pytest.approx((scale, offset))


def test_a_dtm_in_feet_is_refused_and_metres_are_recorded(tmp_path):
    from ompl_terrain.terrain.raster import load_geotiff, raster_info, write_geotiff

    feet = write_raster(tmp_path / "ft.tif", hills(), "float32", units="ft")
    with pytest.raises(TerrainError, match=r"ft\.tif.*in 'ft', not metres"):
        load_geotiff(feet)
    metres = write_raster(tmp_path / "m.tif", hills(), "float32", units="metre")
    out = write_geotiff(load_geotiff(metres), tmp_path / "map.tif")
    assert raster_info(out)["vertical_unit"] == "m"


def test_a_whole_metre_dtm_warns_that_its_steps_may_block_planning(tmp_path):
    """Item 12: an int16 whole-metre DTM searched 2.7 M nodes and said "no path" without a
    hint; the load now names the steps. A decimetre DTM does not warn."""
    from ompl_terrain.errors import TerrainWarning
    from ompl_terrain.terrain.raster import load_geotiff

    whole = write_raster(tmp_path / "whole.tif", np.round(hills()), "int16")
    with pytest.warns(TerrainWarning, match=r"whole\.tif.*int16 in steps of 1 m"):
        load_geotiff(whole)
    fine = write_raster(tmp_path / "dm.tif", np.round(hills() * 10), "int16", scale=0.1)
    with warnings.catch_warnings():
        warnings.simplefilter("error", TerrainWarning)
        load_geotiff(fine)


# --- 2 and 9: --out ---------------------------------------------------------------------
def test_terrain_out_never_overwrites_an_input_or_an_existing_file(tmp_path, capsys):
    """Item 2: ``terrain dtm.tif --dsm dsm.tif --out dsm.tif`` replaced the DSM (exit 0)."""
    dtm = write_tif(tmp_path / "dtm.tif", ground(20, 20))
    dsm = write_tif(tmp_path / "dsm.tif", ground(20, 20) + 1.0)
    before = dsm.read_bytes(), dtm.read_bytes()
    for target in (dsm, dtm, tmp_path / "." / "dsm.tif"):
        assert cli.main(["terrain", str(dtm), "--dsm", str(dsm), "--out", str(target)]) == 2
        assert "--out" in capsys.readouterr().err
    assert (dsm.read_bytes(), dtm.read_bytes()) == before
    other = tmp_path / "other.tif"
    other.write_bytes(b"keep me")
    assert cli.main(["terrain", str(dtm), "--out", str(other)]) == 2
    assert "exists" in capsys.readouterr().err and other.read_bytes() == b"keep me"
    assert cli.main(["terrain", str(dtm), "--out", str(other), "--overwrite"]) == 0
    assert other.read_bytes() != b"keep me" and other.with_suffix(".png").is_file()


@pytest.mark.parametrize("where", ["file", "proc"])
def test_plan_out_that_cannot_be_a_folder_names_out(tmp_path, capsys, where):
    """Item 9: raw ``[Errno 17] File exists`` / ``[Errno 2]`` without naming --out."""
    dtm = write_tif(tmp_path / "dtm.tif", ground(ROWS, COLS))
    out = tmp_path / "taken" if where == "file" else Path("/proc/ompl-terrain-test/o")
    if where == "file":
        out.write_text("x")
    assert cli.main(plan_args(dtm, "--out", str(out))) == 2
    err = capsys.readouterr().err
    assert f"--out {out}" in err and "Errno" not in err
    assert cli.main(plan_args(dtm, "--out", str(dtm))) == 2
    assert "input" in capsys.readouterr().err


# --- 5: the output set, whole or not at all -------------------------------------------------
def test_a_blocked_output_name_leaves_no_partial_set_and_keeps_the_previous(tmp_path, capsys):
    """Item 5: ``o/path.gpkg`` a folder gave exit 2 with a raw Errno 21 and left a
    summary.json claiming success beside path.geojson."""
    dtm = write_tif(tmp_path / "dtm.tif", ground(ROWS, COLS))
    fresh = tmp_path / "fresh"
    (fresh / "path.gpkg").mkdir(parents=True)
    assert cli.main(plan_args(dtm, "--out", str(fresh))) == 2
    err = capsys.readouterr().err
    assert str(fresh / "path.gpkg") in err and "Errno" not in err
    assert sorted(p.name for p in fresh.iterdir()) == ["path.gpkg"]  # nothing else, no staging
    kept = tmp_path / "kept"
    assert cli.main(plan_args(dtm, "--out", str(kept))) == 0
    before = {p.name: p.read_bytes() for p in kept.iterdir()}
    (kept / "trajectory_ros.json").mkdir()  # (--no-smooth writes no trajectory: a stale name)
    assert cli.main(plan_args(dtm, "--out", str(kept), "--seed", "2")) == 2
    assert "trajectory_ros.json" in capsys.readouterr().err
    after = {p.name: p.read_bytes() for p in kept.iterdir() if p.is_file()}
    assert after == before and not [p for p in kept.iterdir() if p.name.startswith(".")]


def test_the_commit_puts_the_previous_set_back_when_a_move_fails(tmp_path, monkeypatch):
    """The moves themselves failing half-way (a full disk): the previous set is restored."""
    from ompl_terrain.outputs import folder as output_set

    out = tmp_path / "o"
    out.mkdir()
    for name in ("summary.json", "path.csv"):
        (out / name).write_text(f"old {name}")
    staging = output_set.staging_folder(out)
    for name in ("summary.json", "path.csv", "path.geojson"):
        (staging / name).write_text(f"new {name}")
    real = Path.replace

    def failing(self, target):
        if self.parent == staging and self.name == "path.geojson":
            raise OSError(28, "No space left on device")
        return real(self, target)

    monkeypatch.setattr(Path, "replace", failing)
    with pytest.raises(OmplTerrainError, match=r"path\.geojson: No space left"):
        output_set.commit(staging, out, ["summary.json", "path.csv", "path.geojson"],
                          ["summary.json", "path.csv", "path.geojson", "path.png"])
    assert {p.name: p.read_text() for p in out.iterdir() if p.is_file()} == \
        {"summary.json": "old summary.json", "path.csv": "old path.csv"}


# --- 3 and 4: --memory-limit -----------------------------------------------------------------
def test_the_memory_limit_measures_resident_memory_and_stops_the_block():
    """Item 4: an address-space limit refused imports of ~700 MB of mappings for a run of
    230 MB resident. The watchdog counts resident memory: a block that maps 1 GB it never
    touches runs; one that writes 300 MB under a 100 MB limit is stopped with an error."""
    from ompl_terrain.errors import MemoryLimitError
    from ompl_terrain.resources import rss_limit

    with rss_limit(100) as watch:
        reserved = np.empty(2**30, np.uint8)  # mapped, never touched: not resident
        reserved[:4096] = 1
    assert not watch.exceeded and watch.peak_mb - watch.start_mb < 100
    with pytest.raises(MemoryLimitError, match="--memory-limit 100 MB"), rss_limit(100):
        blocks = []
        for _ in range(30):  # 300 MB, 10 MB at a time, each written
            blocks.append(np.ones(10 * 2**20, np.uint8))
            __import__("time").sleep(0.05)


def test_a_run_that_ignores_the_memory_stop_still_ends_with_exit_2():
    """Item 3: a run that cannot stop (here a loop that swallows the stop) must not hang:
    the watchdog ends the process after its grace period, with exit 2 and the message."""
    code = textwrap.dedent("""
        import time
        import numpy as np
        from ompl_terrain.resources import rss_limit
        with rss_limit(20, grace_s=1.0):
            keep = []
            while True:
                try:
                    if len(keep) < 10:
                        keep.append(np.ones(10 * 2**20, np.uint8))
                    time.sleep(0.01)
                except BaseException:
                    pass
        """)
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 2, run.stderr
    assert "--memory-limit 20 MB" in run.stderr and "did not stop" in run.stderr


def test_a_library_loaded_under_the_address_space_limit_fails_instead_of_spinning():
    """Item 3's cause: scipy's OpenBLAS loaded under RLIMIT_AS retried its thread buffers
    forever at full CPU (the bench's per-run limit still uses RLIMIT_AS). With the BLAS
    loaded before the limit, an import under it fails (or fits); either way it returns."""
    code = textwrap.dedent("""
        import numpy  # (as the bench worker has it loaded)
        from ompl_terrain.resources import memory_limit
        try:
            with memory_limit(50) as enforced:
                import scipy.ndimage, scipy.interpolate  # noqa: F401
                import rasterio  # noqa: F401
            print("loaded", enforced)
        except (ImportError, MemoryError, OSError) as exc:
            print("refused", type(exc).__name__)
        """)
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith(("loaded", "refused"))


def test_plan_over_its_memory_limit_exits_2_with_the_limit_named(tmp_path):
    dtm = write_tif(tmp_path / "dtm.tif", ground(ROWS, COLS))
    run = subprocess.run([sys.executable, "-m", "ompl_terrain.cli.main", *plan_args(dtm),
                          "--memory-limit", "2", "--out", str(tmp_path / "o")],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 2, (run.stdout, run.stderr)
    assert "--memory-limit 2 MB (resident memory grew" in run.stderr
    assert "Traceback" not in run.stderr and not (tmp_path / "o").exists()


# --- 6: surfaces ------------------------------------------------------------------------------
def _map(rows: int = 20, cols: int = 20):
    from ompl_terrain.terrain.map import TerrainMap

    return TerrainMap(np.zeros((rows, cols)), np.zeros((rows, cols), bool),
                      np.ones((rows, cols), bool), 1.0, origin_x_m=X0, origin_y_m=Y0,
                      crs="EPSG:32633")


def test_a_point_cloud_far_from_the_map_is_refused_naming_the_overlap(tmp_path):
    """Item 6: a labelled LAZ 18 km away made every cell ground, exit 0."""
    import laspy

    from ompl_terrain.terrain.surfaces import surfaces_from_las

    def _write_las(path, x, y, z, classification):
        header = laspy.LasHeader(point_format=3, version="1.2")
        header.offsets, header.scales = [X0, Y0, 0.0], [0.001, 0.001, 0.001]
        las = laspy.LasData(header)
        las.x, las.y, las.z = x, y, z
        las.classification = np.asarray(classification, np.uint8)
        las.write(path)

    terrain = _map()
    rng = np.random.default_rng(1)
    for name, dx, ok in (("far.las", 18_000.0, False), ("third.las", -14.0, False),
                         ("near.las", 0.0, True)):
        x = X0 + dx + rng.uniform(0, 20, 2000)
        y = Y0 + rng.uniform(0, 20, 2000)
        _write_las(tmp_path / name, x, y, np.zeros(2000), np.full(2000, 11))
        if ok:
            layer, _ = surfaces_from_las(tmp_path / name, terrain)
            assert layer.shares()["road"] == pytest.approx(1.0)
        else:
            with pytest.raises(TerrainError, match=rf"{name} covers only \d+ % of the map"):
                surfaces_from_las(tmp_path / name, terrain)


def test_a_land_cover_raster_covering_little_or_with_unmapped_codes_is_refused(tmp_path):
    from ompl_terrain.terrain.surfaces import surfaces_from_raster

    terrain = _map()
    part = write_raster(tmp_path / "part.tif", np.full((20, 6), 1), "uint8")  # 30 %
    with pytest.raises(TerrainError, match=r"part\.tif covers only 30 %"):
        surfaces_from_raster(part, terrain, {1: "road"})
    codes = np.ones((20, 20))
    codes[:5] = 7
    mixed = write_raster(tmp_path / "mixed.tif", codes, "uint8")
    with pytest.raises(TerrainError, match=r"mixed\.tif has code\(s\) 7 that the mapping "
                                           r"\(1=road\) does not name"):
        surfaces_from_raster(mixed, terrain, {1: "road"})
    layer = surfaces_from_raster(mixed, terrain, {1: "road", 7: "mud"})
    assert layer.shares() == pytest.approx({**dict.fromkeys(layer.names, 0.0), "road": 0.75,
                                            "mud": 0.25})


def test_repeated_and_out_of_range_mapping_codes_are_refused(tmp_path, capsys):
    from ompl_terrain.terrain.surfaces import parse_mapping

    with pytest.raises(TerrainError, match="gives code 1 twice"):
        parse_mapping("1=road,1=mud")
    dtm = write_tif(tmp_path / "dtm.tif", ground(20, 20))
    cover = write_raster(tmp_path / "cover.tif", np.ones((20, 20)), "uint8")
    assert cli.main(["terrain", str(dtm), "--surfaces", str(cover),
                     "--surface-map", "1=road,1=mud"]) == 2
    assert "twice" in capsys.readouterr().err
    scenario = tmp_path / "s.toml"
    scenario.write_text(textwrap.dedent("""
        name = "s"
        [terrain]
        dtm = "dtm.tif"
        [surfaces]
        source = "cover.tif"
        mapping = { 1 = "road", 99999 = "mud" }
        [start]
        x = 5.0
        y = 10.0
        [goal]
        x = 15.0
        y = 10.0
        """))
    from ompl_terrain.scenario.files import load_scenario

    with pytest.raises(ScenarioError, match=r"s\.toml: surfaces: .*code 99999 is not an "
                                            r"integer in \[0, 65534\]"):
        load_scenario(scenario).terrain()
    scenario.write_text(scenario.read_text().replace("99999", '"01"'))
    with pytest.raises(ScenarioError, match="code 1 is given twice"):
        load_scenario(scenario).terrain()


# --- 7: --dtm mode names the options ---------------------------------------------------------
@pytest.mark.parametrize("extra, option", [
    (["--goal-tolerance", "-1"], "--goal-tolerance"),
    (["--planner", "nope"], "--planner"),
    (["--vehicle", "friction_coeff=-1"], "--vehicle"),
    (["--planner-param", "bogus=1"], "--planner-param"),
])
def test_dtm_mode_errors_name_the_options_not_a_scenario_file(tmp_path, capsys, extra, option):
    """Item 7: errors named ``dtm.scenario.toml`` (which exists nowhere) and its keys."""
    dtm = write_tif(tmp_path / "dtm.tif", ground(ROWS, COLS))
    assert cli.main(plan_args(dtm, *extra, "--out", str(tmp_path / "o"))) == 2
    err = capsys.readouterr().err
    assert option in err and ".scenario.toml" not in err, err
    assert not (tmp_path / "o").exists()


def test_an_off_map_start_in_map_coordinates_is_reported_in_map_coordinates(tmp_path, capsys):
    dtm = write_tif(tmp_path / "dtm.tif", ground(ROWS, COLS))
    args = plan_args(dtm)
    args[args.index("--start") + 1] = f"{X0 - 5},{Y0 + 20}"
    assert cli.main(args) == 2
    err = capsys.readouterr().err
    assert f"--start ({X0 - 5:.2f}, {Y0 + 20:.2f}) is off the map" in err, err
    assert f"x [{X0:.2f}, {X0 + COLS:.2f})" in err and ".scenario.toml" not in err


def test_a_dsm_on_another_grid_names_the_resample_option_and_it_works(tmp_path, capsys):
    """Item 12: the advice was ``resample_dsm=True``, which has no flag in --dtm mode."""
    dtm = write_tif(tmp_path / "dtm.tif", ground(ROWS, COLS))
    half = np.tile(100.0 + 0.005 * np.arange(2 * COLS), (2 * ROWS, 1))  # ground, 0.5 m pixels
    dsm = write_tif(tmp_path / "dsm.tif", half + 0.2, res=0.5)
    args = plan_args(dtm, "--dsm", str(dsm), "--out", str(tmp_path / "o"))
    assert cli.main(args) == 2
    err = capsys.readouterr().err
    assert "--resample-dsm" in err and "resample_dsm=True" not in err
    assert cli.main([*args, "--resample-dsm"]) == 0
    assert cli.main(["terrain", str(dtm), "--dsm", str(dsm)]) == 2
    assert "--resample-dsm" in capsys.readouterr().err
    assert cli.main(["terrain", str(dtm), "--dsm", str(dsm), "--resample-dsm"]) == 0


# --- 8: bounds name file and key, are in the schema, leave no folder -------------------------
def test_every_bound_is_in_the_schema_and_agrees_with_the_planner():
    from ompl_terrain.ompl_glue import limits as planning
    from ompl_terrain.scenario import files as scenario

    props = json.loads(scenario.SCHEMA_PATH.read_text())["properties"]
    assert props["planning"]["properties"]["time_limit_s"]["maximum"] == \
        planning.MAX_TIME_LIMIT_S == scenario.MAX_TIME_LIMIT_S
    assert props["planning"]["properties"]["seed"]["maximum"] == planning.MAX_SEED == \
        scenario.MAX_SEED
    planner_limit = props["planners"]["additionalProperties"]["properties"]["time_limit_s"]
    assert planner_limit["maximum"] == planning.MAX_TIME_LIMIT_S


@pytest.mark.parametrize("planning_table, key", [
    ("seed = 1180591620717411303424", "planning.seed"),
    ("time_limit_s = 1e12", "planning.time_limit_s"),
    ("seed = 4294967294\nruns = 2", "planning.seed"),
])
def test_out_of_range_scenario_values_name_file_and_key(tmp_path, capsys, planning_table, key):
    path = tmp_path / "s.toml"
    path.write_text(f'name = "s"\n[terrain]\nsynthetic = "smoke"\n[start]\nx = 8.0\ny = 30.0\n'
                    f'[goal]\nx = 52.0\ny = 30.0\n[planning]\n{planning_table}\n')
    assert cli.main(["plan", str(path), "--out", str(tmp_path / "o" / "deep")]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and key in err, err
    assert not (tmp_path / "o").exists()  # no empty output folder left behind


@pytest.mark.parametrize("option, value", [("--seed", "-1"), ("--seed", "4294967295"),
                                           ("--time-limit", "1e12")])
def test_out_of_range_options_name_the_option(tmp_path, capsys, option, value):
    assert cli.main(["plan", "smoke", option, value, "--out", str(tmp_path / "o")]) == 2
    assert f"{option} must be" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


# --- 10: the body polygon --------------------------------------------------------------------
def test_a_polygon_with_its_closing_vertex_repeated_is_the_same_polygon():
    """Item 10: a repeated closing vertex gave a NaN inscribed radius (with a numpy warning)
    and counted against the 12-vertex limit."""
    from ompl_terrain.vehicle.footprint import body_polygon_m, inscribed_radius_m
    from ompl_terrain.vehicle.params import VehicleParams

    square = [[-0.3, -0.4], [0.9, -0.4], [0.9, 0.4], [-0.3, 0.4]]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        closed = body_polygon_m(VehicleParams(footprint_polygon_m=square + [square[0]]))
        np.testing.assert_array_equal(
            closed, body_polygon_m(VehicleParams(footprint_polygon_m=square)))
        assert np.isfinite(inscribed_radius_m(closed))
        angles = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)
        ring = [[0.3 + 0.6 * np.cos(a), 0.6 * np.sin(a)] for a in angles]
        assert len(body_polygon_m(VehicleParams(footprint_polygon_m=ring + [ring[0]]))) == 12
    with pytest.raises(OmplTerrainError, match=r"repeats vertex 1"):
        VehicleParams(footprint_polygon_m=[square[0], square[1], square[1], *square[2:]])


def test_a_bow_tie_error_shows_the_users_numbers():
    from ompl_terrain.vehicle.params import VehicleParams

    for bow_tie in ([[-0.3, -0.4], [0.9, 0.4], [0.9, -0.4], [-0.3, 0.4]],
                    [[-0.3, -0.4], [0.9, 0.4], [0.9, -0.6], [-0.3, 0.4]]):
        with pytest.raises(OmplTerrainError) as info:
            VehicleParams(footprint_polygon_m=bow_tie)
        assert str(bow_tie) in str(info.value)


# --- 11: the API ------------------------------------------------------------------------------
def test_api_calls_on_nothing_give_clear_errors():
    from ompl_terrain.outputs.figures import profile_figure
    from ompl_terrain.run.result import PlanResult
    from ompl_terrain.terrain.loaders import load_terrain

    failed = PlanResult(planner="rrt", seed=1, status="none", reason="no solution",
                        planner_status="Timeout", compute_time_s=1.0, time_limit_s=1.0)
    with pytest.raises(ProblemError, match="profile_figure needs a result with a path"):
        profile_figure(failed)
    for source in (None, "", 3):
        with pytest.raises(TerrainError, match="load_terrain expects the path"):
            load_terrain(source)


# --- 12: smaller ------------------------------------------------------------------------------
def test_empty_or_folder_terrain_options_are_named(tmp_path, capsys):
    dtm = write_tif(tmp_path / "dtm.tif", ground(ROWS, COLS))
    assert cli.main(plan_args(dtm, "--dsm", "")) == 2
    assert "--dsm is empty" in capsys.readouterr().err
    empty = tmp_path / "empty"  # (a folder is a mosaic of its tiles: an empty one has none)
    empty.mkdir()
    assert cli.main(plan_args(empty)) == 2
    assert f"--dtm: DTM directory {empty} holds no GeoTIFF tile" in capsys.readouterr().err


def test_terrain_warnings_print_as_one_line(tmp_path):
    """Item 12: warnings printed in Python's ``file:line: UserWarning`` form with a source
    line. (A process of its own: pytest records warnings instead of printing them.)"""
    dtm = write_tif(tmp_path / "dtm.tif", ground(20, 20))
    same = write_tif(tmp_path / "same.tif", ground(20, 20))
    run = subprocess.run([sys.executable, "-m", "ompl_terrain.cli.main", "terrain", str(dtm),
                          "--dsm", str(same)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert run.stderr.startswith("ompl-terrain: warning: ") and "adds no obstacle" in run.stderr
    assert "Warning" not in run.stderr and ".py:" not in run.stderr


def test_an_unset_variable_in_a_path_is_named(tmp_path, monkeypatch):
    from ompl_terrain.scenario.files import load_scenario

    monkeypatch.delenv("NOPE_UNDEFINED", raising=False)
    path = tmp_path / "s.toml"
    path.write_text('name = "s"\n[terrain]\ndtm = "${NOPE_UNDEFINED}/dtm.tif"\n'
                    '[start]\nx = 1.0\ny = 1.0\n[goal]\nx = 5.0\ny = 5.0\n')
    with pytest.raises(ScenarioError, match=r"terrain\.dtm .*NOPE_UNDEFINED is not set"):
        load_scenario(path)
    monkeypatch.setenv("NOPE_UNDEFINED", os.fspath(tmp_path))
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(path)
