"""Issue 39: the plan read back by the tools robotics and field-GIS people use, each file
read with a library other than the one that wrote it.

* ``trajectory_ros.json`` / ``trajectory_ros_utm.json``: built field by field into rosbags'
  ``nav_msgs/msg/Path`` (a strict dict -> message builder: no key left over, none missing)
  and CDR-serialised by rosbags;
* ``plan.mcap``: records read by ``mcap``'s reader, every message decoded by rosbags' CDR
  deserialiser against rosbags' own ROS 2 types;
* ``path.gpx`` by gpxpy, ``path.kml`` by GDAL (the LIBKML reader) and by ElementTree;
* ``path.geojson`` as JSON, ``path.gpkg`` by GDAL and by sqlite3 + shapely (M values,
  ``layer_styles``).

The oracles: ``trajectory.csv`` (poses within 1 mm), the GeoTIFFs read with rasterio (the
obstacle grid), pyproj (positions back in the map's CRS), a spherical formula for the
meridian convergence (the azimuths) and the start time given on the command line.
"""

from __future__ import annotations

import csv
import json
import math
import sqlite3
import sys
import xml.etree.ElementTree as ET
from datetime import UTC, datetime, timedelta
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from test_cli import one_line_error, strict_json
from test_scenario import write, write_tif

from ompl_terrain.cli import main as cli

# pyogrio reads the M layer back as Z, and says so; sqlite3 + shapely read its M values
pytestmark = pytest.mark.filterwarnings("ignore:Measured \\(M\\) geometry:UserWarning")

X0, Y0 = 700_000.0, 5_460_000.0
"""A UTM 33N map 2.7° east of the zone's central meridian: about 2° of meridian convergence."""
START_TIME = "2024-05-01T10:00:00+02:00"
T0 = datetime(2024, 5, 1, 8, 0, 0, tzinfo=UTC)
BLOCK = (slice(5, 12), slice(40, 48))
"""File rows (north-up) and columns of a 3 m high block in the DSM, away from the path."""
PLAN = f"""\
    name = "east-plan"
    frame = "crs"
    [terrain]
    dtm = "dtm.tif"
    dsm = "dsm.tif"
    [start]
    x = {X0 + 10.0}
    y = {Y0 + 30.0}
    [goal]
    x = {X0 + 50.0}
    y = {Y0 + 30.0}
    [planning]
    planners = ["hybrid_astar"]
    time_limit_s = 20.0
"""


def dtm_grid(rows: int = 60, cols: int = 60) -> np.ndarray:
    jj, ii = np.meshgrid(np.arange(cols, dtype=float), np.arange(rows, dtype=float))
    return 300.0 + 1.5 * np.sin(jj / 6.0) * np.cos(ii / 8.0)


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    """One plan on a UTM map east of the central meridian, every format written."""
    pytest.importorskip("mcap_ros2")
    pytest.importorskip("rosbags")
    d = tmp_path_factory.mktemp("east")
    dtm = dtm_grid()
    dsm = dtm.copy()
    dsm[BLOCK] += 3.0
    write_tif(d / "dtm.tif", dtm, x0=X0, y0=Y0)
    write_tif(d / "dsm.tif", dsm, x0=X0, y0=Y0)
    scn = write(d / "east.toml", PLAN)
    out = d / "out"
    code = cli.main(["plan", str(scn), "--out", str(out), "--no-figures", "--quiet",
                     "--formats", "csv,gpkg,geojson,ros,mcap,gpx,kml",
                     "--start-time", START_TIME])
    assert code == 0
    with open(out / "trajectory.csv") as fh:
        rows = list(csv.DictReader(fh))
    traj = {k: np.array([float(r[k]) for r in rows]) for k in rows[0] if k != "limited_by"}
    return out, traj, d


# ------------------------------------------------------------------------------------------
# ROS 2: a strict dict -> message builder over rosbags' type store
# ------------------------------------------------------------------------------------------
def typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def build(store, typename: str, data: dict):
    """``data`` as a rosbags message of ``typename``: every field given, no other key."""
    from rosbags.typesys.store import Nodetype

    _, fields = store.fielddefs[typename]
    names = [name for name, _ in fields]
    assert sorted(data) == sorted(names), f"{typename}: keys {sorted(data)} != {names}"
    kwargs = {}
    for name, (kind, detail) in fields:
        value = data[name]
        if kind == Nodetype.NAME:
            kwargs[name] = build(store, detail, value)
        elif kind == Nodetype.BASE:
            kwargs[name] = value
        else:  # a sequence or an array
            (sub_kind, sub), _ = detail
            kwargs[name] = ([build(store, sub, v) for v in value] if sub_kind == Nodetype.NAME
                            else np.asarray(value))
    return store.types[typename](**kwargs)


def stamp_s(stamp) -> float:
    """Seconds from T0 of a builtin_interfaces/Time."""
    return (stamp.sec - T0.timestamp()) + stamp.nanosec * 1e-9


def yaw_of(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y ** 2 + q.z ** 2))


def check_poses(poses, traj: dict, dx: float, dy: float, frame: str) -> None:
    """Poses against trajectory.csv: positions within 1 mm, stamps within 0.1 ms (the CSV's
    4 decimals), headings within 1e-5 rad."""
    assert len(poses) == len(traj["t_s"])
    xy = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in poses])
    assert np.abs(xy[:, 0] - (traj["x_local_m"] + dx)).max() < 1e-3
    assert np.abs(xy[:, 1] - (traj["y_local_m"] + dy)).max() < 1e-3
    assert np.abs(xy[:, 2] - traj["z_m"]).max() < 1e-3
    assert {p.header.frame_id for p in poses} == {frame}
    t = np.array([stamp_s(p.header.stamp) for p in poses])
    assert np.abs(t - traj["t_s"]).max() < 1e-4
    yaw = np.array([yaw_of(p.pose.orientation) for p in poses])
    assert np.abs(np.remainder(yaw - traj["yaw_rad"] + math.pi, 2 * math.pi) - math.pi
                  ).max() < 1e-5


def test_trajectory_ros_json_builds_into_a_nav_msgs_path(planned):
    out, traj, _ = planned
    store = typestore()
    summary = strict_json((out / "summary.json").read_text())["coordinates"]
    frames = summary["ros_frames"]
    assert frames["utm_to_map_translation_m"] == [X0, Y0, 0.0]
    assert frames["files"] == {"map": "trajectory_ros.json", "utm": "trajectory_ros_utm.json"}
    assert summary["time_origin_utc"] == "2024-05-01T08:00:00Z"
    for name, frame, (dx, dy) in (("trajectory_ros.json", "map", (0.0, 0.0)),
                                  ("trajectory_ros_utm.json", "utm", (X0, Y0))):
        data = strict_json((out / name).read_text())
        assert set(data) == {"header", "poses"}
        msg = build(store, "nav_msgs/msg/Path", data)
        assert msg.header.frame_id == frame and stamp_s(msg.header.stamp) == 0.0
        check_poses(msg.poses, traj, dx, dy, frame)
        back = store.deserialize_cdr(store.serialize_cdr(msg, "nav_msgs/msg/Path"),
                                     "nav_msgs/msg/Path")
        assert len(back.poses) == len(msg.poses)
    # The local frame keeps RViz's float32 to a millimetre; map coordinates would not.
    local = strict_json((out / "trajectory_ros.json").read_text())["poses"]
    assert max(abs(p["pose"]["position"]["x"]) for p in local) < 1e3


def test_the_path_json_is_refused_by_the_builder_when_a_key_is_added(planned):
    """The builder above is strict: the old file's extra key fails it."""
    out, _, _ = planned
    data = strict_json((out / "trajectory_ros.json").read_text())
    data["ompl_terrain"] = {"crs": "EPSG:32633"}
    with pytest.raises(AssertionError, match="keys"):
        build(typestore(), "nav_msgs/msg/Path", data)


def mcap_messages(path: Path):
    """(topic, schema name, schema text, log time, rosbags message) of every message."""
    from mcap.reader import make_reader

    store = typestore()
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        assert reader.get_header().profile == "ros2"
        return [(channel.topic, schema.name, schema.data.decode(), msg.log_time,
                 store.deserialize_cdr(msg.data, schema.name))
                for schema, channel, msg in reader.iter_messages()
                if channel.message_encoding == "cdr" and schema.encoding == "ros2msg"]


def test_plan_mcap_decodes_and_matches_the_csv(planned):
    import rasterio
    from rosbags.typesys import get_types_from_msg

    out, traj, d = planned
    messages = mcap_messages(out / "plan.mcap")
    topics = {}
    for topic, schema, _, _, _ in messages:
        topics.setdefault(topic, schema)
    assert topics == {"/tf_static": "tf2_msgs/msg/TFMessage",
                      "/terrain": "nav_msgs/msg/OccupancyGrid",
                      "/plan": "nav_msgs/msg/Path", "/plan_utm": "nav_msgs/msg/Path",
                      "/trajectory": "nav_msgs/msg/Odometry"}
    # The schemas the file declares are the standard ones (rosbags' copy), field for field.
    store = typestore()
    for topic, schema, text, _, _ in messages[:5]:
        declared = get_types_from_msg(text, schema)
        for name, fields in declared.items():
            assert fields[1] == store.fielddefs[name][1], (topic, name)
    by_topic: dict[str, list] = {}
    for topic, _, _, log_time, msg in messages:
        by_topic.setdefault(topic, []).append((log_time, msg))
    (tf,) = [m for _, m in by_topic["/tf_static"]]
    (link,) = tf.transforms
    assert (link.header.frame_id, link.child_frame_id) == ("utm", "map")
    assert (link.transform.translation.x, link.transform.translation.y) == (X0, Y0)
    check_poses(by_topic["/plan"][0][1].poses, traj, 0.0, 0.0, "map")
    check_poses(by_topic["/plan_utm"][0][1].poses, traj, X0, Y0, "utm")
    odometry = by_topic["/trajectory"]
    poses = [SimpleNamespace(header=m.header, pose=m.pose.pose) for _, m in odometry]
    check_poses(poses, traj, 0.0, 0.0, "map")
    v = np.array([m.twist.twist.linear.x for _, m in odometry])
    assert np.abs(v - traj["v_m_s"]).max() < 1e-4
    yaw_rate = np.array([m.twist.twist.angular.z for _, m in odometry])
    assert np.abs(yaw_rate - traj["kappa_per_m"] * traj["v_m_s"]).max() < 1e-4
    log_s = (np.array([t for t, _ in odometry]) - T0.timestamp() * 1e9) * 1e-9
    assert np.all(np.diff(log_s) > 0) and np.abs(log_s - traj["t_s"]).max() < 1e-4
    # /terrain: the DSM's block (DSM - DTM > 0.5 m, read by rasterio), south-up rows.
    grid = by_topic["/terrain"][0][1]
    with rasterio.open(d / "dtm.tif") as a, rasterio.open(d / "dsm.tif") as b:
        blocked = (b.read(1) - a.read(1) > 0.5)[::-1]
    assert (grid.info.width, grid.info.height, grid.info.resolution) == (60, 60, 1.0)
    cells = np.asarray(grid.data).reshape(60, 60)
    assert set(np.unique(cells)) <= {-1, 0, 100}
    assert np.array_equal(cells == 100, blocked)


def test_plan_gpx_has_time_and_elevation_per_point(planned):
    import gpxpy
    from pyproj import Transformer

    out, traj, _ = planned
    with open(out / "path.gpx") as fh:
        gpx = gpxpy.parse(fh)
    (track,) = gpx.tracks
    (segment,) = track.segments
    points = segment.points
    assert len(points) == len(traj["t_s"])
    t = np.array([(p.time - T0).total_seconds() for p in points])
    assert all(p.time.utcoffset() == timedelta(0) for p in points)
    assert np.abs(t - traj["t_s"]).max() <= 1e-3  # (milliseconds in the GPX)
    assert np.abs(np.array([p.elevation for p in points]) - traj["z_m"]).max() < 1e-3
    to_utm = Transformer.from_crs("EPSG:4326", "EPSG:32633", always_xy=True)
    e, n = to_utm.transform([p.longitude for p in points], [p.latitude for p in points])
    assert np.abs(np.asarray(e) - traj["easting_m"]).max() < 0.01
    assert np.abs(np.asarray(n) - traj["northing_m"]).max() < 0.01


def test_plan_kml_reads_in_gdal_with_the_speed(planned):
    import pyogrio
    import shapely

    out, traj, _ = planned
    meta, _, geometry, fields = pyogrio.raw.read(out / "path.kml")
    names = list(meta["fields"])
    assert meta["crs"] == "EPSG:4326"
    speed = np.asarray(fields[names.index("speed_m_s")], float)
    v = traj["v_m_s"]
    assert np.allclose(speed, 0.5 * (np.abs(v[:-1]) + np.abs(v[1:])), atol=1e-3)
    lines = [np.array(shapely.from_wkb(g).coords) for g in geometry]
    assert len(lines) == len(v) - 1 and all(len(c) == 2 for c in lines)
    # And as XML: one LineString per Placemark, coloured (KML aabbggrr).
    root = ET.parse(out / "path.kml").getroot()
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    marks = root.findall(".//k:Placemark", ns)
    assert len(marks) == len(lines)
    colours = {m.find(".//k:LineStyle/k:color", ns).text.lower() for m in marks}
    assert len(colours) >= 2 and "ff540144" in colours  # the slowest class: viridis's start


def test_geojson_has_no_ellipsoidal_heights_and_true_azimuths(planned):
    import pyogrio

    out, traj, _ = planned
    text = (out / "path.geojson").read_text()
    data = strict_json(text)
    path, trajectory = data["features"]
    for feature in data["features"]:
        coords = feature["geometry"]["coordinates"]
        assert {len(c) for c in coords} == {2}  # RFC 7946's third number is ellipsoidal
        assert "not an ellipsoidal height" in feature["properties"]["z_reference"]
    # ~1 cm: no coordinate has more than 7 decimals
    for number in (n for c in path["geometry"]["coordinates"] for n in c):
        assert len(repr(number).split(".")[1]) <= 7
    props = trajectory["properties"]
    assert np.abs(np.array(props["z_m"]) - traj["z_m"]).max() < 1e-3
    times = [datetime.fromisoformat(s) for s in props["time"]]
    assert np.abs(np.array([(s - T0).total_seconds() for s in times]) - traj["t_s"]).max() \
        <= 1e-3
    # Azimuth: the grid azimuth (90° − yaw) plus the meridian convergence, which on the
    # sphere is atan(tan(Δλ) sin φ), Δλ from 15° E (UTM 33's meridian): about 2°.
    lon, lat = np.array(trajectory["geometry"]["coordinates"]).T
    gamma = np.degrees(np.arctan(np.tan(np.radians(lon - 15.0)) * np.sin(np.radians(lat))))
    assert 1.5 < gamma.mean() < 2.5
    expected = np.mod(90.0 - np.degrees(traj["yaw_rad"]) + gamma, 360.0)
    diff = np.remainder(np.array(props["azimuth_deg"]) - expected + 180.0, 360.0) - 180.0
    assert np.abs(diff).max() < 0.05
    # The GeoPackage's fields, by the same names.
    for layer, feature in (("path", path), ("trajectory", trajectory)):
        gpkg_fields = set(pyogrio.read_info(out / "path.gpkg", layer=layer)["fields"])
        assert gpkg_fields <= set(feature["properties"]), (layer, gpkg_fields)


def gpkg_geometry(blob: bytes):
    """A GeoPackage geometry blob (header, envelope, ISO WKB) as a shapely geometry."""
    import shapely

    assert blob[:2] == b"GP"
    envelope = (0, 32, 48, 48, 64)[(blob[3] >> 1) & 0b111]
    return shapely.from_wkb(blob[8 + envelope:])


def test_geopackage_time_m_values_and_style(planned):
    import pyogrio
    import shapely

    out, traj, _ = planned
    layers = dict(pyogrio.list_layers(out / "path.gpkg"))
    assert {"path", "trajectory", "trajectory_line", "start_goal", "layer_styles"} <= set(layers)
    meta, _, _, fields = pyogrio.raw.read(out / "path.gpkg", layer="trajectory",
                                          datetime_as_string=True)
    names = list(meta["fields"])
    assert meta["ogr_types"][names.index("time")] == "OFTDateTime"
    stamps = [datetime.fromisoformat(s) for s in fields[names.index("time")]]
    assert all(s.utcoffset() == timedelta(0) for s in stamps)  # stored with its Z
    assert np.abs(np.array([(s - T0).total_seconds() for s in stamps]) - traj["t_s"]).max() \
        <= 1e-3
    with sqlite3.connect(out / "path.gpkg") as db:
        (m_flag,) = db.execute("SELECT m FROM gpkg_geometry_columns "
                               "WHERE table_name = 'trajectory_line'").fetchone()
        blobs = [b for (b,) in db.execute("SELECT geom FROM trajectory_line ORDER BY fid")]
        styles = db.execute("SELECT f_table_name, f_geometry_column, useAsDefault, styleQML "
                            "FROM layer_styles").fetchall()
    assert m_flag in (1, 2)
    lines = [gpkg_geometry(b) for b in blobs]
    assert all(shapely.has_m(g) for g in lines)
    xyzm = np.concatenate([shapely.get_coordinates(g, include_z=True, include_m=True)
                           for g in lines])
    m = np.concatenate([xyzm[::2, 3], xyzm[-1:, 3]])
    assert np.abs(m - traj["t_s"]).max() < 1e-3
    assert np.abs(xyzm[::2, 0] - traj["easting_m"][:-1]).max() < 1e-3
    (table, column, default, qml), = styles
    geometry_column = pyogrio.read_info(out / "path.gpkg", layer=table)["geometry_name"]
    assert (column, default) == (geometry_column, 1)
    renderer = ET.fromstring(qml).find("renderer-v2")
    attr = renderer.get("attr")
    assert renderer.get("type") == "graduatedSymbol"
    assert attr in pyogrio.read_info(out / "path.gpkg", layer=table)["fields"]
    ranges = [(float(r.get("lower")), float(r.get("upper")))
              for r in renderer.find("ranges")]
    speed = np.abs(traj["v_m_s"])
    assert ranges[0][0] == 0.0 and ranges[-1][1] >= speed.max()
    assert all(a[1] == b[0] for a, b in zip(ranges, ranges[1:], strict=False))
    assert len(renderer.find("symbols")) == len(ranges)


# ------------------------------------------------------------------------------------------
# --formats and --start-time: bad input, before any planning
# ------------------------------------------------------------------------------------------
def test_formats_refuses_an_unknown_name_listing_the_valid_ones(tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["plan", "smoke", "--out", str(out), "--formats", "csv,shp"]) == 2
    line = one_line_error(capsys.readouterr().err)
    assert "'shp'" in line
    for name in ("csv", "gpkg", "geojson", "ros", "mcap", "gpx", "kml"):
        assert name in line
    assert not out.exists()
    assert cli.main(["plan", "smoke", "--out", str(out), "--start-time", "noon"]) == 2
    assert "--start-time" in one_line_error(capsys.readouterr().err)


def test_mcap_without_the_ros_extra_says_what_to_install(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "mcap_ros2", None)
    monkeypatch.setitem(sys.modules, "mcap_ros2.writer", None)
    assert cli.main(["plan", "smoke", "--out", str(tmp_path / "o"), "--formats", "mcap"]) == 2
    line = one_line_error(capsys.readouterr().err)
    assert "pip install 'ompl_terrain[ros]'" in line and "mcap" in line


def test_formats_select_the_files_and_a_map_without_crs_says_what_it_skips(tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["plan", "smoke", "--out", str(out), "--no-figures",
                     "--formats", "ros,gpx"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "trajectory_ros.json"]
    stdout = capsys.readouterr().out
    (skipped,) = [line for line in stdout.splitlines() if line.startswith("skipped")]
    assert "path.gpx" in skipped and "no CRS" in skipped and "path.kml" not in skipped
    summary = json.loads((out / "summary.json").read_text())
    assert summary["coordinates"]["ros_frames"]["utm"] is None
