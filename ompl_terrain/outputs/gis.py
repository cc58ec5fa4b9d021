"""Plan results for GIS tools: RFC 7946 GeoJSON in WGS84, and a GeoPackage in the map's CRS.

Both carry the same fields under the same names (:mod:`ompl_terrain.outputs.columns`), with
each point's time of day (the run's start time + the sample's time, UTC).

* ``path.geojson`` follows RFC 7946: longitude and latitude (WGS84, reprojected from the map's
  CRS with pyproj, rounded to 1e-7 degrees: about 1 cm), no ``crs`` member, and LineString
  features only (the path, and the trajectory when there is one), so every reader loads it as
  one layer. Per-vertex values are arrays in the feature's properties, one entry per vertex.
  **No third coordinate**: RFC 7946 defines it as the height above the WGS84 ellipsoid, and
  the DTM's heights are above its own vertical datum (a national geoid, tens of metres away
  from the ellipsoid, which the map's CRS does not record and pyproj could not convert
  without it); they stay, unchanged, in the ``z_m`` property, ``z_reference`` saying so.
  A map without a CRS (the bundled synthetic maps) has no place on Earth: it gets no GeoJSON
  rather than coordinates a reader would take for degrees.
* ``path.gpkg`` (written by pyogrio/GDAL) holds the path line, the trajectory's timed points,
  the trajectory as a line with M = time and the start and goal, in the map's own CRS, with
  a default QGIS style (:mod:`ompl_terrain.outputs.qgis_style`); a map without a CRS is
  written in a local engineering CRS (metres east and north of the map's south-west corner).
"""

from __future__ import annotations

import os
import struct
import warnings
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from ompl_terrain.outputs.clock import iso_times, utc_times
from ompl_terrain.outputs.columns import (
    direction,
    path_line_fields,
    speed_segments,
    trajectory_columns,
)
from ompl_terrain.outputs.qgis_style import GDAL_TZ_UTC, write_speed_style
from ompl_terrain.outputs.wgs84 import azimuth_deg, lonlat
from ompl_terrain.run.result import PlanResult
from ompl_terrain.terrain.map import TerrainMap

LOCAL_ENGINEERING_CRS_WKT = (
    'ENGCRS["ompl_terrain local metres",'
    'EDATUM["south-west corner of the map grid"],'
    'CS[Cartesian,2],'
    'AXIS["easting (E)",east,ORDER[1],LENGTHUNIT["metre",1]],'
    'AXIS["northing (N)",north,ORDER[2],LENGTHUNIT["metre",1]]]')
"""The CRS of a map that has none: local metres from its south-west corner (WKT2)."""


def crs_summary(terrain: TerrainMap) -> dict[str, Any]:
    """What ``summary.json`` records of the coordinates: the map's CRS (EPSG code and WKT,
    or the local engineering CRS), the local frame's origin in it, and the units."""
    return {
        "epsg": terrain.epsg,
        "wkt": terrain.crs.to_wkt() if terrain.crs is not None else LOCAL_ENGINEERING_CRS_WKT,
        "has_map_crs": terrain.crs is not None,
        "local_origin_m": [terrain.origin_x_m, terrain.origin_y_m],
        "local_frame": "x east, y north, metres from the map grid's south-west corner; map "
                       "coordinates = local + local_origin_m",
        "units": {"length": "m", "time": "s", "speed": "m/s", "angle": "rad unless *_deg"},
    }


LONLAT_DECIMALS = 7
"""Decimals of longitude and latitude in the GeoJSON: 1e-7° is 1.1 cm of latitude."""
VALUE_DECIMALS = {"t_s": 3, "v_m_s": 3, "a_m_s2": 3, "z_m": 3, "kappa_per_m": 5,
                  "yaw_rad": 5, "yaw_deg": 3, "azimuth_deg": 3, "steer_deg": 3,
                  "drive_command": 4}
"""Decimals of the GeoJSON's per-vertex values (mm, ms, mm/s, 0.001°)."""


def vertical_reference(terrain: TerrainMap) -> str:
    """What the heights ``z_m`` are measured from: the vertical datum of the map's CRS when
    it has one (a compound CRS), else the DTM's own, unrecorded."""
    crs = terrain.crs
    if crs is not None:
        from pyproj import CRS

        for sub in CRS.from_wkt(crs.to_wkt()).sub_crs_list:
            if sub.is_vertical:
                return f"m above {sub.name}, not an ellipsoidal height"
    return ("m above the DTM's vertical datum (not recorded in the map's CRS; usually a "
            "national geoid), not an ellipsoidal height")


def _rounded(columns: dict[str, Any]) -> dict[str, list]:
    """The per-vertex arrays as JSON lists, rounded by :data:`VALUE_DECIMALS`."""
    out: dict[str, list] = {}
    for name, values in columns.items():
        if name in VALUE_DECIMALS:
            out[name] = [round(float(v), VALUE_DECIMALS[name]) for v in values]
        else:
            out[name] = [v.item() if isinstance(v, np.generic) else v for v in values]
    return out


def _line(terrain: TerrainMap, x: np.ndarray, y: np.ndarray) -> dict[str, Any]:
    lon, lat = lonlat(terrain, x, y)
    return {"type": "LineString", "coordinates": [
        [round(float(a), LONLAT_DECIMALS), round(float(b), LONLAT_DECIMALS)]
        for a, b in zip(lon, lat, strict=True)]}


def path_geojson(result: PlanResult, terrain: TerrainMap, start_time: datetime
                 ) -> dict[str, Any]:
    """The re-simulated path (and the trajectory) as an RFC 7946 FeatureCollection; times of
    day count from ``start_time``.

    Feature ``path``: the run's summary and the GeoPackage ``path`` layer's fields
    (:func:`~ompl_terrain.outputs.columns.path_line_fields`), and per vertex ``t_s``,
    ``time`` (ISO 8601 UTC), ``v_m_s`` (signed: < 0 in reverse), ``direction`` (+1 forward,
    −1 reverse, 0 at rest), ``z_m``, ``yaw_deg`` (grid heading), ``azimuth_deg`` (clockwise
    from north), ``steer_deg`` and ``drive_command`` (the torque command, a fraction of the
    maximum drive, −1..1). Feature ``trajectory`` (when there is one): the GeoPackage
    ``trajectory`` layer's fields per vertex
    (:func:`~ompl_terrain.outputs.columns.trajectory_columns` and ``time``). Both say what
    ``z_m`` is measured from in ``z_reference``. Raises ValueError without a path or a map
    CRS.
    """
    if result.x is None:
        raise ValueError(f"{result.planner}: no path to export ({result.reason})")
    summary = {k: v for k, v in result.to_dict(include_path=False).items() if k != "stats"}
    heights = vertical_reference(terrain)
    yaw = np.asarray(result.yaw, dtype=np.float64)
    per_vertex = {"t_s": result.t, "time": iso_times(start_time, result.t), "v_m_s": result.v,
                  "direction": direction(result.v), "z_m": result.z,
                  "yaw_deg": np.degrees(yaw),
                  "azimuth_deg": azimuth_deg(terrain, result.x, result.y, yaw),
                  "steer_deg": np.degrees(result.steer), "drive_command": result.torque}
    features: list[dict[str, Any]] = [{
        "type": "Feature", "geometry": _line(terrain, result.x, result.y),
        "properties": {"kind": "path", **summary, **path_line_fields(result),
                       "z_reference": heights, **_rounded(per_vertex)}}]
    traj = result.trajectory
    if traj is not None and len(traj.x) > 1:
        columns = trajectory_columns(traj, terrain)
        columns = {"t_s": columns.pop("t_s"), "time": iso_times(start_time, traj.t), **columns}
        features.append({
            "type": "Feature", "geometry": _line(terrain, traj.x, traj.y),
            "properties": {"kind": "trajectory", "travel_time_s": traj.travel_time_s,
                           "passed": traj.passed, "z_reference": heights,
                           **_rounded(columns)}})
    return {"type": "FeatureCollection", "features": features}


def write_geojson(result: PlanResult, terrain: TerrainMap, path: str | os.PathLike[str],
                  start_time: datetime) -> Path:
    """Write :func:`path_geojson` to ``path`` (atomically)."""
    import json

    from ompl_terrain.outputs.files import atomic_write
    from ompl_terrain.run.result import jsonable

    data = jsonable(path_geojson(result, terrain, start_time))
    return atomic_write(path, lambda fh: json.dump(data, fh))


def linestring_zm_wkb(xyzm: np.ndarray) -> bytes:
    """ISO WKB of a LineString ZM from ``(n, 4)`` x, y, z, m (shapely builds no M)."""
    coords = np.ascontiguousarray(xyzm, dtype="<f8")
    return struct.pack("<BII", 1, 3002, len(coords)) + coords.tobytes()


def write_geopackage(result: PlanResult, terrain: TerrainMap, path: str | os.PathLike[str],
                     start: tuple[float, ...], goal: tuple[float, ...],
                     start_time: datetime) -> Path:
    """Write ``path.gpkg``, in the map's CRS (or :data:`LOCAL_ENGINEERING_CRS_WKT`):

    * ``path``: the path's LineString Z with the fields of
      :func:`~ompl_terrain.outputs.columns.path_line_fields`;
    * ``trajectory`` (when there is one): a Point Z per sample with the columns of
      :func:`~ompl_terrain.outputs.columns.trajectory_columns` and ``time`` (a DateTime,
      UTC: ``start_time`` + ``t_s``), which QGIS's Temporal Controller replays;
    * ``trajectory_line``: a LineString ZM per segment between samples, M = ``t_s`` (s from
      the start) at each vertex, with ``speed_m_s`` (mean ``|v|``), ``v_m_s``,
      ``t_start_s`` and ``time_start``; QGIS colours it by ``speed_m_s`` (the default style
      in ``layer_styles``);
    * ``start_goal``: two points (``start``/``goal``: local (x, y[, ...]) metres).

    Written under a temporary name and renamed into place."""
    import shapely
    from pyogrio.raw import write

    if result.x is None:
        raise ValueError(f"{result.planner}: no path to export ({result.reason})")
    target = Path(path)
    tmp = target.with_name(f".{target.stem}.tmp-{os.getpid()}.gpkg")
    crs = terrain.crs.to_wkt() if terrain.crs is not None else LOCAL_ENGINEERING_CRS_WKT
    ox, oy = terrain.origin_x_m, terrain.origin_y_m

    def wkb(geoms: list) -> np.ndarray:
        return np.array([shapely.to_wkb(g) for g in geoms], dtype=object)

    def z_at(x: float, y: float) -> float:
        return float(terrain.elevation_at(x, y))

    def utc(n: int) -> np.ndarray:
        return np.full(n, GDAL_TZ_UTC, np.int32)

    try:
        line = shapely.LineString(np.column_stack([result.x + ox, result.y + oy, result.z]))
        fields = path_line_fields(result)
        write(str(tmp), wkb([line]), [np.array([v], dtype=object if isinstance(v, str)
                                               else float) for v in fields.values()],
              list(fields), layer="path", driver="GPKG", geometry_type="LineString Z", crs=crs)
        traj = result.trajectory
        if traj is not None and len(traj.t) > 1:
            xyz = np.column_stack([traj.x + ox, traj.y + oy, traj.z])
            columns = trajectory_columns(traj, terrain)
            columns["time"] = utc_times(start_time, traj.t)
            write(str(tmp), np.asarray(shapely.to_wkb(shapely.points(xyz)), dtype=object),
                  list(columns.values()), list(columns), layer="trajectory", driver="GPKG",
                  geometry_type="Point Z", crs=crs, append=True,
                  gdal_tz_offsets={"time": utc(len(traj.t))})
            xyzm = np.column_stack([xyz, traj.t])
            segments = speed_segments(traj)
            segments["time_start"] = utc_times(start_time, segments["t_start_s"])
            with warnings.catch_warnings():
                # pyogrio cannot declare an M layer; GDAL sets the GeoPackage's M flag
                # itself on seeing the geometries, and says so
                warnings.filterwarnings("ignore", message=".*contain geometries with M")
                write(str(tmp), np.array([linestring_zm_wkb(xyzm[k:k + 2])
                                          for k in range(len(xyzm) - 1)], dtype=object),
                      list(segments.values()), list(segments), layer="trajectory_line",
                      driver="GPKG", geometry_type="LineString Z", crs=crs, append=True,
                      gdal_tz_offsets={"time_start": utc(len(xyzm) - 1)})
            write_speed_style(tmp, "trajectory_line", "speed_m_s",
                              float(np.max(segments["speed_m_s"])))
        ends = [shapely.Point(start[0] + ox, start[1] + oy, z_at(start[0], start[1])),
                shapely.Point(goal[0] + ox, goal[1] + oy, z_at(goal[0], goal[1]))]
        write(str(tmp), wkb(ends), [np.array(["start", "goal"], dtype=object)], ["kind"],
              layer="start_goal", driver="GPKG", geometry_type="Point Z", crs=crs,
              append=True)
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()
    return target
