"""The trajectory for the field: GPX for GPS units, phones and OsmAnd, KML for Google Earth.

Both are WGS84 (longitude, latitude; pyproj), written by GDAL through pyogrio, and only for
maps with a CRS.

* ``path.gpx``: one track, one segment, a point per trajectory sample with its ``<time>``
  (the run's start time + the sample's time, UTC, to the millisecond) and ``<ele>``: the
  DTM's height (m above the DTM's own vertical datum, usually a national geoid close to
  mean sea level, which is what GPX readers take ``<ele>`` for). GPX 1.1 has no speed:
  the signed speed ``v_m_s`` rides in each point's ``<extensions>`` (GDAL's ``ogr:``
  namespace).
* ``path.kml``: one placemark per trajectory segment (a 2-point line every 0.25 m) with its
  speed as attributes (``speed_m_s``, mean ``|v|``; ``v_m_s``, signed; ``t_start_s``), so a
  click in Google Earth reads the speed there, and coloured by it as the GeoPackage's QGIS
  style is (:mod:`ompl_terrain.outputs.qgis_style`). No altitude (KML's is above the EGM96 geoid,
  and the DTM's datum is not known to be that): Google Earth drapes the line on its ground.
"""

from __future__ import annotations

import os
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ompl_terrain.outputs.clock import iso_times
from ompl_terrain.outputs.columns import speed_segments
from ompl_terrain.outputs.qgis_style import SPEED_COLOURS, class_edges
from ompl_terrain.outputs.wgs84 import lonlat

if TYPE_CHECKING:
    from ompl_terrain.terrain.map import TerrainMap
    from ompl_terrain.trajectory import Trajectory

GPX_FILE = "path.gpx"
KML_FILE = "path.kml"


def _staged(target: Path) -> Path:
    """A temporary name beside ``target``, with its suffix (GDAL picks the driver's
    behaviour by it)."""
    return target.with_name(f".{target.stem}.tmp-{os.getpid()}{target.suffix}")


def _wkb(geoms: np.ndarray) -> np.ndarray:
    import shapely

    return np.asarray(shapely.to_wkb(geoms), dtype=object)


def write_gpx(traj: Trajectory, terrain: TerrainMap, path: str | os.PathLike[str],
              start: datetime) -> Path:
    """Write the trajectory as a GPX track (see the module's notes) to ``path``."""
    import shapely
    from pyogrio.raw import write

    lon, lat = lonlat(terrain, traj.x, traj.y)
    n = len(lon)
    target = Path(path)
    tmp = _staged(target)
    try:
        # GDAL writes a layer named track_points with track_fid and track_seg_id as <trkpt>s
        # of one <trk>; time as ISO text with its Z (a datetime64 would lose the zone)
        write(str(tmp), _wkb(shapely.points(np.column_stack([lon, lat]))),
              [np.zeros(n, np.int32), np.zeros(n, np.int32), np.asarray(traj.z, float),
               np.array(iso_times(start, traj.t), dtype=object), np.asarray(traj.v, float)],
              ["track_fid", "track_seg_id", "ele", "time", "v_m_s"], layer="track_points",
              driver="GPX", geometry_type="Point", crs="EPSG:4326",
              dataset_options={"GPX_USE_EXTENSIONS": "YES"})
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)
    return target


def write_kml(traj: Trajectory, terrain: TerrainMap, path: str | os.PathLike[str],
              start: datetime) -> Path:
    """Write the trajectory as KML line segments with their speed (see the module's
    notes) to ``path``."""
    import shapely
    from pyogrio.raw import write

    lon, lat = lonlat(terrain, traj.x, traj.y)
    ends = np.stack([np.column_stack([lon[:-1], lat[:-1]]),
                     np.column_stack([lon[1:], lat[1:]])], axis=1)  # (segments, 2, 2)
    seg = speed_segments(traj)
    names = np.array([f"{t:.1f} s: {s:.2f} m/s" for t, s in
                      zip(seg["t_start_s"], seg["speed_m_s"], strict=True)], dtype=object)
    # the QGIS style's colour classes, as GDAL's style strings (KML LineStyle colours)
    edges = class_edges(float(np.max(seg["speed_m_s"])))
    classes = np.clip(np.searchsorted(edges, seg["speed_m_s"], side="right") - 1, 0,
                      len(SPEED_COLOURS) - 1)
    pens = np.array([f"PEN(c:#{r:02x}{g:02x}{b:02x},w:4px)" for r, g, b in SPEED_COLOURS],
                    dtype=object)[classes]
    target = Path(path)
    tmp = _staged(target)
    try:
        write(str(tmp), _wkb(shapely.linestrings(ends)),
              [names, pens, seg["speed_m_s"], seg["v_m_s"], seg["t_start_s"],
               np.array(iso_times(start, seg["t_start_s"]), dtype=object)],
              ["Name", "OGR_STYLE", "speed_m_s", "v_m_s", "t_start_s", "time_start"],
              layer="trajectory",
              driver="KML", geometry_type="LineString", crs="EPSG:4326")
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)
    return target
