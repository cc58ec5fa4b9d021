"""The ``ompl-terrain`` command end to end: plan, compare, scenarios, planners, terrain, exit
codes and error messages."""

from __future__ import annotations

import csv
import json
import os
import shutil
import struct
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread
from test_scenario import BAD_CASES, GOOD, X0, Y0, ground, write, write_tif

from ompl_terrain.cli import main as cli
from ompl_terrain.outputs.files import CSV_COLUMNS
from ompl_terrain.scenario.files import bundled_dir, load_scenario
from ompl_terrain.terrain.raster import load_geotiff

PLAN_FILES = ("path.gpkg", "path.csv", "summary.json", "path.png", "profile.png")
"""What ``plan`` writes on a map without a CRS (a map in a CRS adds ``path.geojson``)."""
SMOKE_PLANNERS = ("hybrid_astar", "rrt", "kpiece", "est")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def console_script() -> str:
    here = Path(sys.executable).parent / "ompl-terrain"
    found = str(here) if here.exists() else shutil.which("ompl-terrain")
    if not found:
        pytest.skip("the ompl-terrain console script is not installed")
    return found


def run(args: list[str], *, cwd: Path | None = None, script: bool = False,
        timeout: float = 300.0) -> subprocess.CompletedProcess:
    """Run the CLI in a subprocess (``python -m ompl_terrain.cli.main`` or the console script)."""
    cmd = [console_script()] if script else [sys.executable, "-m", "ompl_terrain.cli.main"]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(cmd + args, cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)


def check_png(path: Path, min_bytes: int = 10_000, min_side: int = 300) -> None:
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, f"{path} is not a PNG"
    assert len(data) >= min_bytes, f"{path}: only {len(data)} bytes"
    assert data[12:16] == b"IHDR"
    width, height = struct.unpack(">II", data[16:24])
    assert width >= min_side and height >= min_side, (width, height)
    img = imread(path)
    assert img.shape[:2] == (height, width)
    assert float(np.std(img[..., :3])) > 0.02, f"{path} is (nearly) uniform"


def strict_json(text: str):
    def no_constants(name):
        raise ValueError(f"non-standard JSON constant {name}")
    return json.loads(text, parse_constant=no_constants)


COLD_CACHE_NOTICE = "ompl-terrain: compiling the planning kernels, once,"
"""The start of the one line a plan prints when numba's cache is empty (``run.precompile.
cold_cache_notice``): this file run without ``ompl-terrain compile`` first."""


def quiet_stderr(stderr: str) -> str:
    """``stderr`` without the cold-cache notice: what a run that is not on a terminal may
    print otherwise (nothing)."""
    return "\n".join(line for line in stderr.splitlines()
                     if not line.startswith(COLD_CACHE_NOTICE)).strip()


def one_line_error(stderr: str) -> str:
    assert "Traceback" not in stderr, stderr
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    assert lines[0].startswith("ompl-terrain: error: "), lines[0]
    return lines[0]


# ----------------------------------------------------------------------------------------
# plan smoke: python -m and the console script
# ----------------------------------------------------------------------------------------
@pytest.fixture(scope="module", params=["module", "script"])
def smoke_plan(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(f"plan-{request.param}") / "out"
    proc = run(["plan", "smoke", "--planner", "hybrid_astar", "--out", str(out)],
               script=request.param == "script")
    return proc, out


def test_plan_smoke_exit_and_summary(smoke_plan):
    proc, out = smoke_plan
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert quiet_stderr(proc.stderr) == ""  # not a terminal: no progress output
    lines = proc.stdout.splitlines()
    assert len(lines) <= 24  # one screen
    text = proc.stdout
    for label in ("status", "travel time", "path length", "pitch", "envelope", "compute time",
                  "nodes"):
        assert any(line.startswith(label) for line in lines), f"no {label!r} line:\n{text}"
    assert "exact" in next(line for line in lines if line.startswith("status"))
    assert "expanded" in next(line for line in lines if line.startswith("nodes"))
    for name in PLAN_FILES:
        assert (out / name).is_file(), f"{name} not written"
        assert name in text
    # No CRS: the WGS84 formats are skipped, on one line that says why.
    (skipped,) = [line for line in lines if line.startswith("skipped")]
    assert "path.geojson, path.gpx, path.kml" in skipped and "no CRS" in skipped


def test_plan_smoke_geopackage_in_the_local_frame(smoke_plan):
    import pyogrio
    import shapely

    _, out = smoke_plan
    terrain = load_scenario("smoke").terrain()
    assert terrain.crs is None and (terrain.origin_x_m, terrain.origin_y_m) == (0.0, 0.0)
    # No CRS: no RFC 7946 GeoJSON (it would be read as degrees near 0 N, 0 E).
    assert not (out / "path.geojson").exists()
    layers = dict(pyogrio.list_layers(out / "path.gpkg"))
    assert layers == {"path": "LineString Z", "trajectory": "Point Z", "start_goal": "Point Z",
                      "trajectory_line": "LineString Z", "layer_styles": None}
    info = pyogrio.read_info(out / "path.gpkg", layer="path")
    assert "LOCAL_CS" in info["crs"] or "ENGCRS" in info["crs"], info["crs"]
    meta, _, geometry, fields = pyogrio.raw.read(out / "path.gpkg", layer="path")
    line = np.array(shapely.from_wkb(geometry[0]).coords)
    assert line.shape[1] == 3 and len(line) >= 10
    assert line[0, :2] == pytest.approx([8.0, 30.0])
    assert np.hypot(line[-1, 0] - 52.0, line[-1, 1] - 30.0) <= 2.0 + 1e-6
    assert line[:, 2] == pytest.approx([terrain.elevation_at(x, y) for x, y in line[:, :2]],
                                       abs=1e-6)
    assert list(meta["fields"]) == ["planner", "status", "travel_time_s", "length_2d_m"]
    assert fields[1][0] == "exact"
    _, _, points, traj_fields = pyogrio.raw.read(out / "path.gpkg", layer="trajectory")
    traj = np.array([shapely.from_wkb(g).coords[0] for g in points])
    assert traj[0, :2] == pytest.approx([8.0, 30.0])
    t = np.asarray(traj_fields[0])
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    _, _, ends, end_fields = pyogrio.raw.read(out / "path.gpkg", layer="start_goal")
    assert list(end_fields[0]) == ["start", "goal"]
    assert shapely.from_wkb(ends[1]).coords[0][:2] == pytest.approx((52.0, 30.0))
    summary = strict_json((out / "summary.json").read_text())
    coords = summary["coordinates"]
    assert coords["has_map_crs"] is False and coords["epsg"] is None
    assert coords["local_origin_m"] == [0.0, 0.0] and "ENGCRS" in coords["wkt"]


def test_plan_smoke_csv(smoke_plan):
    _, out = smoke_plan
    with open(out / "path.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == list(CSV_COLUMNS)
    assert rows[0] == ["t_s", "x_local_m", "y_local_m", "easting_m", "northing_m", "z_m",
                       "yaw_rad", "v_m_s", "steer_rad", "drive_command"]
    arr = np.array(rows[1:], dtype=float)
    assert arr.shape[1] == 10 and len(arr) >= 10
    t, x, y = arr[:, 0], arr[:, 1], arr[:, 2]
    assert t[0] == 0.0 and np.all(np.diff(t) > 0), "times must strictly increase"
    assert (x[0], y[0]) == pytest.approx((8.0, 30.0))
    assert arr[:, 3:5] == pytest.approx(arr[:, 1:3])  # no CRS: map coordinates are local
    assert np.all(np.abs(arr[:, 9]) <= 1.0)
    assert np.all(np.abs(arr[:, 8]) <= np.radians(40.0) + 1e-6)
    summary = strict_json((out / "summary.json").read_text())
    assert t[-1] == pytest.approx(summary["result"]["resim_travel_time_s"], abs=1e-5)


def test_plan_smoke_summary_json(smoke_plan):
    _, out = smoke_plan
    s = strict_json((out / "summary.json").read_text())
    assert s["scenario"] == "smoke" and s["variant"] == "default"
    r = s["result"]
    assert r["planner"] == "hybrid_astar" and r["status"] == "exact" and r["success"] is True
    for key in ("resim_travel_time_s", "path_length_2d_m", "max_slope_deg", "compute_time_s",
                "expanded_nodes", "max_pitch_up_deg", "max_roll_deg", "min_wheel_load_fraction"):
        assert isinstance(r[key], (int, float)) and r[key] > 0, key
    assert r["max_pitch_down_deg"] <= 0.0
    assert 0.0 < r["min_traction_margin"] <= 1.0
    assert r["seed"] == 1 and r["time_limit_s"] == 5.0
    assert 44.0 <= r["path_length_2d_m"] <= 80.0


def test_plan_smoke_pngs(smoke_plan):
    _, out = smoke_plan
    check_png(out / "path.png")
    check_png(out / "profile.png")


# ----------------------------------------------------------------------------------------
# plan on a map in a CRS (GeoTIFF, EPSG:32633), and the quiet flag
# ----------------------------------------------------------------------------------------
UTM_PLAN = """\
    name = "utm-plan"
    frame = "crs"
    [terrain]
    dtm = "dtm.tif"
    [start]
    x = 500010.0
    y = 5460030.0
    [goal]
    x = 500050.0
    y = 5460030.0
    [planning]
    planners = ["hybrid_astar"]
    time_limit_s = 20.0
    [planners.hybrid_astar]
    heuristic = "terrain"
"""


def bumpy(rows: int = 60, cols: int = 60) -> np.ndarray:
    """Rolling ground (north-up file rows): curved enough that a misplaced vertex samples
    a different elevation."""
    jj, ii = np.meshgrid(np.arange(cols, dtype=float), np.arange(rows, dtype=float))
    return 100.0 + 1.5 * np.sin(jj / 6.0) * np.cos(ii / 8.0)


def _dtm_bilinear(tif: Path, easting: np.ndarray, northing: np.ndarray) -> np.ndarray:
    """The DTM's elevation at map coordinates, bilinear between cell centres, read straight
    from the GeoTIFF with rasterio (not through the project's loader)."""
    import rasterio
    from scipy.interpolate import RegularGridInterpolator

    with rasterio.open(tif) as ds:
        z = ds.read(1)
        t = ds.transform
    cx = t.c + (np.arange(z.shape[1]) + 0.5) * t.a
    cy = t.f + (np.arange(z.shape[0]) + 0.5) * t.e  # decreasing (north-up)
    f = RegularGridInterpolator((cy[::-1], cx), z[::-1], bounds_error=True)
    return f(np.column_stack([northing, easting]))


def test_plan_outputs_in_map_crs_place_the_path_on_the_dtm(tmp_path, capsys):
    """RFC 7946 GeoJSON (WGS84 lon/lat) and a GeoPackage in EPSG:32633: every vertex,
    transformed back to the map CRS, samples the DTM within 1 cm of its elevation."""
    import geojson
    import pyogrio
    import shapely
    from pyproj import Transformer

    tif = write_tif(tmp_path / "dtm.tif", bumpy())
    scn = write(tmp_path / "utm.toml", UTM_PLAN)
    out = tmp_path / "out"
    assert cli.main(["plan", str(scn), "--out", str(out)]) == 0
    assert "exact" in capsys.readouterr().out
    text = (out / "path.geojson").read_text()
    data = strict_json(text)
    assert geojson.loads(text).is_valid, geojson.loads(text).errors()
    assert "crs" not in data  # RFC 7946 section 4: always WGS84, no crs member
    kinds = [f["properties"]["kind"] for f in data["features"]]
    assert kinds == ["path", "trajectory"]
    assert {f["geometry"]["type"] for f in data["features"]} == {"LineString"}
    path = data["features"][0]
    lonlat = np.array(path["geometry"]["coordinates"])
    assert np.all((14.9 < lonlat[:, 0]) & (lonlat[:, 0] < 15.1))  # UTM 33N's meridian, 15 E
    assert np.all((49.2 < lonlat[:, 1]) & (lonlat[:, 1] < 49.4))
    to_utm = Transformer.from_crs("EPSG:4326", "EPSG:32633", always_xy=True)
    e, n = to_utm.transform(lonlat[:, 0], lonlat[:, 1])
    cm = 0.01  # the GeoJSON's degrees are rounded to 1e-7 (7 mm of longitude here)
    assert e[0] == pytest.approx(X0 + 10.0, abs=cm) and n[0] == pytest.approx(Y0 + 30.0,
                                                                              abs=cm)
    assert np.hypot(e[-1] - (X0 + 50.0), n[-1] - (Y0 + 30.0)) <= 2.0 + cm
    assert lonlat.shape[1] == 2  # no RFC 7946 (ellipsoidal) height: the DTM's is in z_m
    props = path["properties"]
    assert props["z_m"] == pytest.approx(_dtm_bilinear(tif, e, n), abs=0.01)
    n_vertices = len(lonlat)
    for key in ("t_s", "v_m_s", "direction", "z_m", "yaw_deg", "steer_deg", "drive_command"):
        assert len(props[key]) == n_vertices, key
    assert set(props["direction"]) <= {-1, 0, 1}
    arr = np.loadtxt(out / "path.csv", delimiter=",", skiprows=1)
    assert arr[:, 3] == pytest.approx(e, abs=cm) and arr[:, 4] == pytest.approx(n, abs=cm)
    assert arr[:, 1:3] + [X0, Y0] == pytest.approx(arr[:, 3:5])
    # The GeoPackage, in the map's own CRS.
    assert pyogrio.read_info(out / "path.gpkg", layer="path")["crs"] == "EPSG:32633"
    _, _, geometry, _ = pyogrio.raw.read(out / "path.gpkg", layer="path")
    line = np.array(shapely.from_wkb(geometry[0]).coords)
    assert line[:, :2] == pytest.approx(arr[:, 3:5], abs=1e-6)
    assert line[:, 2] == pytest.approx(_dtm_bilinear(tif, line[:, 0], line[:, 1]), abs=0.01)
    summary = strict_json((out / "summary.json").read_text())
    assert summary["coordinates"]["epsg"] == 32633
    assert summary["coordinates"]["local_origin_m"] == [X0, Y0]
    for name in PLAN_FILES + ("path.geojson",):
        assert (out / name).is_file()


def test_plan_quiet(tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["plan", "smoke", "--planner", "hybrid_astar", "--quiet",
                     "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""
    assert all((out / name).is_file() for name in PLAN_FILES)


def test_plan_planner_outside_the_scenario_list_keeps_its_table(tmp_path, capsys):
    """``--planner X`` for a planner not in planning.planners still gets [planners.X] and the
    scenario's time limit."""
    scn = write(tmp_path / "t.toml", GOOD.replace('["hybrid_astar", "rrt"]', '["rrt"]')
                + '[planners.hybrid_astar]\nheuristic = "terrain"\ntime_limit_s = 7.0\n')
    out = tmp_path / "out"
    assert cli.main(["plan", str(scn), "--planner", "hybrid_astar", "--out", str(out)]) == 0
    r = strict_json((out / "summary.json").read_text())["result"]
    assert r["time_limit_s"] == 7.0
    assert r["stats"]["planner_params"] == {"heuristic": "terrain"}


# ----------------------------------------------------------------------------------------
# compare, scenarios, planners
# ----------------------------------------------------------------------------------------
def test_compare_smoke(tmp_path):
    out = tmp_path / "cmp"
    proc = run(["compare", "smoke", "--runs", "1", "--time-limit", "5", "--out", str(out)])
    assert proc.returncode == 0, proc.stderr
    assert quiet_stderr(proc.stderr) == ""  # not a terminal: no progress output
    lines = proc.stdout.splitlines()
    head = next(i for i, line in enumerate(lines) if line.startswith("variant"))
    for col in ("planner", "success", "travel", "compute", "length"):
        assert col in lines[head]
    rows = {line.split()[1]: line.split() for line in lines[head + 2:head + 2 + 4]}
    assert set(rows) == set(SMOKE_PLANNERS), proc.stdout
    assert all(r[0] == "default" for r in rows.values())
    assert rows["hybrid_astar"][2] == "100%"
    data = strict_json((out / "compare.json").read_text())
    assert {r["planner"] for r in data["rows"]} == set(SMOKE_PLANNERS)
    assert all(r["runs"] == 1 for r in data["rows"])
    assert all(r["time_limit_s"] == 5.0 for r in data["runs"])
    assert (out / "compare.txt").read_text().strip() == "\n".join(
        lines[head:head + 6]).strip()
    check_png(out / "paths.png")


def test_compare_variants_and_verbose_progress(tmp_path, capsys):
    scn = write(tmp_path / "v.toml", GOOD.replace('["hybrid_astar", "rrt"]', '["hybrid_astar"]')
                + '[planners.hybrid_astar]\nheuristic = "terrain"\n'
                + '[[variants]]\nname = "weak"\nvehicle = { drive_torque_nm = 50.0 }\n'
                + '[[variants]]\nname = "strong"\nvehicle = { drive_torque_nm = 120.0 }\n')
    out = tmp_path / "out"
    assert cli.main(["compare", str(scn), "--verbose", "--runs", "2", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert quiet_stderr(captured.err) == ""
    lines = captured.out.splitlines()
    assert [line.split()[0] for line in lines if line.startswith("[")] == \
        ["[1/4]", "[2/4]", "[3/4]", "[4/4]"]
    rows = [line.split() for line in lines if line.startswith(("weak", "strong"))]
    assert [(r[0], r[1], r[2]) for r in rows] == [("weak", "hybrid_astar", "100%"),
                                                  ("strong", "hybrid_astar", "100%")]
    data = strict_json((out / "compare.json").read_text())
    assert [(r["variant"], r["runs"]) for r in data["rows"]] == [("weak", 2), ("strong", 2)]
    for name in ("paths.png", "paths-weak.png", "paths-strong.png"):
        check_png(out / name)


def test_scenarios_lists_bundled():
    proc = run(["scenarios"])
    assert proc.returncode == 0, proc.stderr
    bundled, _, examples = proc.stdout.partition("\n\n")
    names = [line.split()[0] for line in bundled.splitlines()]
    assert names == ["hill-torque-sweep", "quarry-floor-to-rim", "road-or-mud", "smoke",
                     "two-pits-passage"]
    assert all(len(line.split()) > 3 for line in bundled.splitlines())
    assert examples.startswith("real-data examples")
    assert [line.split()[0] for line in examples.splitlines()[1:]] == [
        "examples/isprs-samp53-floor-to-rim", "examples/isprs-samp53-surfaces",
        "examples/slovenia-hill-climb"]


def test_planners_lists_unavailable_with_reason():
    proc = run(["planners"])
    assert proc.returncode == 0, proc.stderr
    lines = {line.split()[0]: line for line in proc.stdout.splitlines() if line.strip()}
    for name in SMOKE_PLANNERS:
        assert name in lines and "unavailable" not in lines[name]
    for name in ("sst", "pdst"):
        assert name in lines
        assert "[unavailable: " in lines[name]
        reason = lines[name].split("[unavailable: ", 1)[1].rstrip("]").strip()
        assert len(reason) > 10, lines[name]


# ----------------------------------------------------------------------------------------
# terrain
# ----------------------------------------------------------------------------------------
@pytest.fixture
def dtm_dsm(tmp_path):
    z = ground(60, 70)
    dsm = z.copy()
    dsm[10:20, 30:40] += 4.0  # a 10 m x 10 m building
    return (write_tif(tmp_path / "in" / "dtm.tif", z),
            write_tif(tmp_path / "in" / "dsm.tif", dsm))


def _stats(stdout: str) -> dict:
    text = stdout[:stdout.index("\nwrote")] if "\nwrote" in stdout else stdout
    return strict_json(text)


def test_terrain_statistics_alone_write_nothing(dtm_dsm, tmp_path):
    dtm, dsm = dtm_dsm
    work = tmp_path / "work"
    work.mkdir()
    proc = run(["terrain", str(dtm), "--dsm", str(dsm)], cwd=work)
    assert proc.returncode == 0, proc.stderr
    stats = _stats(proc.stdout)
    assert (stats["rows"], stats["cols"]) == (60, 70)
    assert stats["resolution_m"] == 1.0
    assert "32633" in stats["crs"]
    assert stats["bounds_world"] == [X0, Y0, X0 + 70.0, Y0 + 60.0]
    assert stats["obstacle_fraction"] == pytest.approx(100 / 4200)
    assert stats["elevation_min_m"] == pytest.approx(100.0)
    assert list(work.iterdir()) == []  # without --out, nothing is written anywhere
    assert "wrote" not in proc.stdout


def test_terrain_out_geotiff_loads_back(dtm_dsm, tmp_path, capsys):
    dtm, dsm = dtm_dsm
    target = tmp_path / "out" / "new" / "map.tif"  # folders that do not exist yet
    assert cli.main(["terrain", str(dtm), "--dsm", str(dsm), "--out", str(target),
                     "--inflation", "1.0"]) == 0
    proc = capsys.readouterr()
    assert proc.err == ""
    original = load_geotiff(dtm, dsm, inflation_radius_m=1.0)
    back = load_geotiff(target)
    assert back.shape == original.shape == (60, 70)
    assert back.crs.to_epsg() == 32633
    assert (back.origin_x_m, back.origin_y_m) == (X0, Y0)
    assert np.array_equal(back.obstacle, original.obstacle) and back.obstacle.any()
    assert np.allclose(back.elevation_m, original.elevation_m)
    check_png(target.with_suffix(".png"), min_bytes=5_000)
    assert str(target) in proc.out
    umask = os.umask(0)
    os.umask(umask)
    for written in (target, target.with_suffix(".png")):
        assert written.stat().st_mode & 0o777 == 0o666 & ~umask, oct(written.stat().st_mode)
    assert sorted(p.name for p in target.parent.iterdir()) == ["map.png", "map.tif"]
    assert _stats(proc.out)["obstacle_fraction"] == pytest.approx(original.obstacle_fraction())


def test_terrain_prints_surface_class_shares(tmp_path, capsys):
    """``--surfaces heights``: DSM - DTM of 0.3 m over 8 x 10 cells of a 60 x 70 map is low
    vegetation; the 4 m block stays an obstacle (its class is ground). The shares are over
    the valid cells."""
    z = ground(60, 70)
    dsm = z.copy()
    dsm[10:20, 30:40] += 4.0
    dsm[40:48, 5:15] += 0.3
    dtm_path = write_tif(tmp_path / "in" / "dtm.tif", z)
    dsm_path = write_tif(tmp_path / "in" / "dsm.tif", dsm)
    assert cli.main(["terrain", str(dtm_path), "--dsm", str(dsm_path), "--surfaces",
                     "heights"]) == 0
    surfaces = _stats(capsys.readouterr().out)["surfaces"]
    assert surfaces["shares"]["low_vegetation"] == pytest.approx(80 / 4200)
    assert surfaces["shares"]["ground"] == pytest.approx(1 - 80 / 4200)
    assert surfaces["classes"]["mud"]["rolling_resistance_coeff"] == 0.25
    assert surfaces["classes"]["ground"]["speed_cap_m_s"] is None  # inf, as JSON null
    # Bad input: one line naming the problem, exit 2.
    assert cli.main(["terrain", str(dtm_path), "--surfaces", "heights"]) == 2
    assert "need a DSM" in one_line_error(capsys.readouterr().err)
    assert cli.main(["terrain", str(dtm_path), "--surfaces", str(dsm_path)]) == 2
    assert "give the mapping from its codes" in one_line_error(capsys.readouterr().err)
    assert cli.main(["terrain", str(dtm_path), "--surfaces", str(dsm_path), "--surface-map",
                     "one=road"]) == 2
    assert "'one=road' is not CODE=CLASS" in one_line_error(capsys.readouterr().err)


def test_terrain_bad_sources(tmp_path, capsys):
    assert cli.main(["terrain", str(tmp_path / "nope.tif")]) == 2
    assert "nope.tif" in one_line_error(capsys.readouterr().err)
    (tmp_path / "map.png").write_bytes(b"x")
    assert cli.main(["terrain", str(tmp_path / "map.png")]) == 2
    assert ".png" in one_line_error(capsys.readouterr().err)


# ----------------------------------------------------------------------------------------
# exit codes: bad input (2) and no path (1)
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("edit,expected", [c[1:] for c in BAD_CASES],
                         ids=[c[0] for c in BAD_CASES])
def test_bad_scenario_exit_2(tmp_path, capsys, edit, expected):
    scn = write(tmp_path / "bad-scenario.toml", edit(GOOD))
    code = cli.main(["plan", str(scn), "--out", str(tmp_path / "out")])
    msg = one_line_error(capsys.readouterr().err)
    assert code == 2
    assert "bad-scenario.toml" in msg
    for part in expected:
        assert part in msg, f"{part!r} not in {msg!r}"


@pytest.mark.parametrize("name", ["invalid-toml", "unknown-planner-param"])
def test_bad_scenario_subprocess(tmp_path, name):
    """The same in a real process (found at load time, and at plan time); --verbose adds
    the traceback."""
    edit, expected = next(c[1:] for c in BAD_CASES if c[0] == name)
    scn = write(tmp_path / "bad-scenario.toml", edit(GOOD))
    proc = run(["plan", str(scn), "--out", str(tmp_path / "out")])
    assert proc.returncode == 2
    msg = one_line_error(proc.stderr)
    assert all(part in msg for part in expected), msg
    if name == "unknown-planner-param":
        verbose = run(["plan", str(scn), "--verbose", "--out", str(tmp_path / "out")])
        assert verbose.returncode == 2 and "Traceback" in verbose.stderr
        assert verbose.stderr.strip().splitlines()[-1] == msg


def test_compare_bad_scenario_exit_2(tmp_path, capsys):
    edit, _ = next(c[1:] for c in BAD_CASES if c[0] == "unknown-ompl-planner-param")
    scn = write(tmp_path / "bad-scenario.toml", edit(GOOD))
    assert cli.main(["compare", str(scn), "--out", str(tmp_path / "out")]) == 2
    assert "bogus_param" in one_line_error(capsys.readouterr().err)


@pytest.mark.parametrize("command", ["plan", "compare"])
def test_time_limit_zero_exit_2(tmp_path, command):
    proc = run([command, "smoke", "--time-limit", "0", "--out", str(tmp_path / "out")])
    assert proc.returncode == 2
    assert "--time-limit" in one_line_error(proc.stderr)


@pytest.mark.parametrize("args,expected", [
    (["plan", "smoke", "--time-limit", "-1"], "--time-limit"),
    (["plan", "smoke", "--time-limit", "nan"], "--time-limit"),
    (["plan", "smoke", "--seed", "-1"], "seed"),
    (["plan", "smoke", "--planner", "warp"], "warp"),
    (["plan", "smoke", "--planner", "sst"], "not available"),
    (["plan", "smoke", "--variant", "nope"], "nope"),
    (["plan", "no-such-scenario"], "no-such-scenario"),
    (["compare", "smoke", "--runs", "0"], "--runs"),
    (["compare", "smoke", "--planners", "rrt,warp"], "warp"),
])
def test_bad_arguments_exit_2(tmp_path, capsys, args, expected):
    assert cli.main(args + ["--out", str(tmp_path / "out")]) == 2
    assert expected in one_line_error(capsys.readouterr().err)


def test_out_is_a_file_exit_2(tmp_path, capsys):
    blocker = tmp_path / "taken"
    blocker.write_text("x")
    assert cli.main(["plan", "smoke", "--out", str(blocker)]) == 2
    assert "taken" in one_line_error(capsys.readouterr().err)


RING = """\
    name = "ring"
    [terrain]
    dtm = "dtm.tif"
    dsm = "dsm.tif"
    [start]
    x = 20.0
    y = 30.0
    [goal]
    x = 50.0
    y = 30.0
    [planning]
    planners = ["hybrid_astar"]
    time_limit_s = 20.0
"""


def test_unreachable_goal_exit_1(tmp_path):
    """The start is enclosed by a 3 m wall ring (DSM): no path, exit code 1, summary and map
    still written."""
    z = ground(60, 60)
    rows, cols = np.mgrid[0:60, 0:60]
    xc, yc = cols + 0.5, 59 - rows + 0.5  # local cell centres (file row 0 = north)
    r = np.hypot(xc - 20.0, yc - 30.0)
    write_tif(tmp_path / "dtm.tif", z)
    write_tif(tmp_path / "dsm.tif", z + np.where((r >= 7.0) & (r <= 10.0), 3.0, 0.0))
    scn = write(tmp_path / "ring.toml", textwrap.dedent(RING))
    out = tmp_path / "out"
    proc = run(["plan", str(scn), "--out", str(out)])
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    status = next(line for line in proc.stdout.splitlines() if line.startswith("status"))
    assert "none" in status
    s = strict_json((out / "summary.json").read_text())
    assert s["result"]["status"] == "none" and s["result"]["success"] is False
    check_png(out / "path.png")
    assert not (out / "path.geojson").exists() and not (out / "path.csv").exists()
    assert not (out / "path.gpkg").exists()


def test_plan_vehicle_overrides_set_envelope_keys(tmp_path):
    out = tmp_path / "paper"
    proc = run(["plan", "smoke", "--planner", "hybrid_astar", "--out", str(out),
                "--vehicle", "profile=paper", "--vehicle", "max_reverse_speed_m_s=3.5"])
    assert proc.returncode == 0, proc.stderr
    r = strict_json((out / "summary.json").read_text())["result"]
    assert r["min_traction_margin"] is None  # the paper profile has no traction limit
    bad = run(["plan", "smoke", "--out", str(tmp_path / "bad"), "--vehicle",
               "friction_coeff=-0.5"])
    assert bad.returncode == 2
    assert "friction_coeff" in bad.stderr and "-0.5" in bad.stderr
    assert "Traceback" not in bad.stderr
    typo = run(["plan", "smoke", "--out", str(tmp_path / "typo"), "--vehicle", "tip_over=0"])
    assert typo.returncode == 2 and "tip_over" in typo.stderr


def test_plan_sets_the_body_from_the_command_line(tmp_path):
    out = tmp_path / "wide"
    proc = run(["plan", "smoke", "--planner", "hybrid_astar", "--out", str(out),
                "--vehicle", "footprint_polygon_m=[[-0.4, -0.8], [1.9, -0.8], [1.9, 0.8], "
                "[-0.4, 0.8]]"])
    assert proc.returncode == 0, proc.stderr
    r = strict_json((out / "summary.json").read_text())["result"]
    assert r["min_clearance_m"] > 0.0
    assert "clearance" in proc.stdout and "between the body" in proc.stdout
    bad = run(["plan", "smoke", "--out", str(tmp_path / "bad"), "--vehicle",
               "footprint_polygon_m=[[0, 0], [1, 0]]"])
    assert bad.returncode == 2
    assert "footprint_polygon_m" in bad.stderr and "Traceback" not in bad.stderr


def test_plan_replaces_the_whole_output_set(tmp_path):
    """A run without a path used to leave the previous run's path files beside its new
    summary.json; a read-only folder used to fail only after planning."""
    out = tmp_path / "out"
    assert run(["plan", "smoke", "--planner", "hybrid_astar", "--out", str(out)]).returncode == 0
    assert (out / "path.csv").exists() and (out / "path.gpkg").exists()
    # The same folder, a run that finds no path (a goal off the reachable ground).
    text = (bundled_dir() / "smoke.toml").read_text().replace("tolerance_m = 2.0",
                                                              "tolerance_m = 0.001")
    scenario = tmp_path / "tiny-goal.toml"
    scenario.write_text(text)
    proc = run(["plan", str(scenario), "--planner", "rrt", "--time-limit", "0.5",
                "--out", str(out)])
    assert proc.returncode == 1, proc.stderr
    assert not (out / "path.csv").exists() and not (out / "path.gpkg").exists()
    assert strict_json((out / "summary.json").read_text())["result"]["planner"] == "rrt"
    assert sorted(p.name for p in out.iterdir()) == ["path.png", "summary.json"]


def test_plan_into_a_read_only_folder_fails_before_planning(tmp_path, read_only):
    folder = tmp_path / "locked"
    folder.mkdir()
    locked = read_only(folder)
    t0 = time.perf_counter()
    proc = run(["plan", "smoke", "--out", str(locked)])
    assert proc.returncode == 2 and "not writable" in proc.stderr
    assert "Traceback" not in proc.stderr and "planning" not in proc.stdout
    assert time.perf_counter() - t0 < 60.0


def test_an_internal_error_exits_3_not_the_no_path_code(monkeypatch, capsys, tmp_path):
    """Every uncaught exception used to exit 1, which means "no path"."""
    import ompl_terrain.scenario.compare

    def broken(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(ompl_terrain.scenario.compare, "plan_case", broken)
    assert cli.main(["plan", "smoke", "--out", str(tmp_path / "out")]) == 3
    err = capsys.readouterr().err
    assert "internal error: RuntimeError: boom" in err and "please report" in err
    assert "Traceback" not in err
    assert "3 internal error" in cli.build_parser().format_help()


# ----------------------------------------------------------------------------------------
# plan straight from terrain files (--dtm), and the scenario.toml it writes
# ----------------------------------------------------------------------------------------
def test_plan_from_files_writes_a_scenario_that_repeats_the_run(tmp_path, capsys):
    dtm = write_tif(tmp_path / "maps" / "dtm.tif", bumpy())
    out = tmp_path / "out"
    args = ["plan", "--dtm", str(dtm), "--start", f"{X0 + 10},{Y0 + 30},0",
            "--goal", f"{X0 + 50},{Y0 + 30}", "--planner-param", "anytime=false",
            "--planner-param", "heuristic=terrain", "--vehicle", "drive_torque_nm=120",
            "--time-limit", "60", "--out", str(out)]
    assert cli.main(args) == 0
    assert "exact" in capsys.readouterr().out
    first = strict_json((out / "summary.json").read_text())["result"]
    scenario = load_scenario(out / "scenario.toml")
    assert scenario.raw["terrain"] == {"dtm": str(dtm.resolve())}
    assert scenario.raw["frame"] == "crs"
    assert scenario.raw["planners"]["hybrid_astar"] == {"anytime": False, "heuristic": "terrain"}
    assert scenario.raw["vehicle"] == {"drive_torque_nm": 120}
    case = scenario.case()
    assert case.start[:2] == pytest.approx((10.0, 30.0))  # map coordinates -> local metres
    # The scenario file alone repeats the run (a copy elsewhere: its paths are absolute).
    copy = tmp_path / "elsewhere" / "again.toml"
    copy.parent.mkdir()
    copy.write_text((out / "scenario.toml").read_text())
    assert cli.main(["plan", str(copy), "--out", str(tmp_path / "again")]) == 0
    again = strict_json((tmp_path / "again" / "summary.json").read_text())["result"]
    assert again["resim_travel_time_s"] == pytest.approx(first["resim_travel_time_s"],
                                                         rel=1e-9)
    assert not (tmp_path / "again" / "scenario.toml").exists()  # a file run writes none


@pytest.mark.parametrize("extra, message", [
    ([], "--start"),                                               # no poses
    (["--start", "1,2,3,4", "--goal", "5,6"], "X,Y[,YAW_DEG]"),
    (["--start", "1,a", "--goal", "5,6"], "numbers"),
    (["--start", "1,2", "--goal", "5,6,7"], "--goal expects X,Y"),
    (["--start", "1,2", "--goal", "5,6", "--dsm", "missing.tif"], "missing.tif"),
])
def test_plan_from_files_bad_options_name_themselves(tmp_path, capsys, extra, message):
    dtm = write_tif(tmp_path / "dtm.tif", bumpy())
    assert cli.main(["plan", "--dtm", str(dtm), "--out", str(tmp_path / "o")] + extra) == 2
    assert message in one_line_error(capsys.readouterr().err)


def test_plan_needs_a_scenario_or_a_dtm_but_not_both(tmp_path, capsys):
    assert cli.main(["plan"]) == 2
    assert "--dtm" in one_line_error(capsys.readouterr().err)
    dtm = write_tif(tmp_path / "dtm.tif", bumpy())
    assert cli.main(["plan", "smoke", "--dtm", str(dtm)]) == 2
    assert "not both" in one_line_error(capsys.readouterr().err)
    assert cli.main(["plan", "smoke", "--start", "1,2"]) == 2
    assert "--start" in one_line_error(capsys.readouterr().err)
    assert cli.main(["plan", "--dtm", str(tmp_path / "nope.tif"), "--start", "1,2",
                     "--goal", "3,4"]) == 2
    assert "nope.tif" in one_line_error(capsys.readouterr().err)


def test_plan_without_figures_writes_every_other_output(tmp_path):
    out = tmp_path / "out"
    assert cli.main(["plan", "smoke", "--quiet", "--no-figures", "--out", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["path.csv", "path.gpkg", "summary.json", "trajectory.csv",
                     "trajectory_ros.json"]


def test_plan_reports_distance_and_time_per_surface_class(tmp_path, capsys):
    """``plan road-or-mud``: the summary's surfaces line and summary.json's per-class
    figures, which sum to the path's length and travel time."""
    out = tmp_path / "rm"
    assert cli.main(["plan", "road-or-mud", "--out", str(out), "--no-smooth"]) == 0
    text = capsys.readouterr().out
    line = next(x for x in text.splitlines() if x.startswith("surfaces"))
    assert "road" in line
    result = json.loads((out / "summary.json").read_text())["result"]
    per_class = result["surfaces"]
    assert set(per_class) <= {"ground", "road", "mud"}
    assert sum(c["distance_m"] for c in per_class.values()) == pytest.approx(
        result["path_length_2d_m"], rel=1e-3)
    assert sum(c["time_s"] for c in per_class.values()) == pytest.approx(
        result["resim_travel_time_s"], rel=1e-9)
    assert per_class["road"]["distance_m"] > 150.0
