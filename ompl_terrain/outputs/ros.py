"""The trajectory as ROS 2 ``nav_msgs/Path`` messages, written as JSON with no ROS install.

Frames follow REP 105: ``map`` is local, metres east and north of the map grid's south-west
corner (small numbers, so RViz's float32 keeps millimetres; at a UTM northing of 5.4e6 it
would step by 0.5 m); ``utm`` is the map's projected CRS (for a UTM map, the UTM zone's
grid), the fixed transform ``utm -> map`` being the origin offset ``(origin_x_m,
origin_y_m, 0)`` that ``summary.json`` records (:func:`frames_summary`). Heights are the
DTM's (m above its vertical datum) in both. Stamps are the run's start time plus each
sample's trajectory time.

* ``trajectory_ros.json``: exactly a ``nav_msgs/Path`` (``header``, ``poses``), frame ``map``;
* ``trajectory_ros_utm.json``: the same poses in frame ``utm``, for a map with a CRS.
"""

from __future__ import annotations

import json
import math
import os
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ompl_terrain.outputs.clock import NS_PER_S, epoch_ns, stamps_ns

if TYPE_CHECKING:
    from ompl_terrain.terrain.map import TerrainMap
    from ompl_terrain.trajectory import Trajectory

MAP_FRAME = "map"
UTM_FRAME = "utm"
ROS_PATH_FILES = {MAP_FRAME: "trajectory_ros.json", UTM_FRAME: "trajectory_ros_utm.json"}
"""The JSON Path of each frame."""


def stamp(ns: int) -> dict[str, int]:
    """A ``builtin_interfaces/Time`` from nanoseconds since the epoch."""
    return {"sec": int(ns) // NS_PER_S, "nanosec": int(ns) % NS_PER_S}


def header(ns: int, frame_id: str) -> dict[str, Any]:
    """A ``std_msgs/Header``."""
    return {"stamp": stamp(ns), "frame_id": frame_id}


def yaw_quaternion(yaw_rad: float) -> dict[str, float]:
    """A ``geometry_msgs/Quaternion`` turning by ``yaw_rad`` about z."""
    half = 0.5 * float(yaw_rad)
    return {"x": 0.0, "y": 0.0, "z": math.sin(half), "w": math.cos(half)}


def frame_offset_m(terrain: TerrainMap, frame_id: str) -> tuple[float, float]:
    """What a frame adds to local metres: nothing for ``map``, the origin for ``utm``."""
    if frame_id == MAP_FRAME:
        return 0.0, 0.0
    if frame_id == UTM_FRAME and terrain.crs is not None:
        return terrain.origin_x_m, terrain.origin_y_m
    raise ValueError(f"{terrain.name}: no frame {frame_id!r} (a map without a CRS has only "
                     f"{MAP_FRAME!r})")


def path_message(traj: Trajectory, terrain: TerrainMap, start: datetime,
                 frame_id: str = MAP_FRAME) -> dict[str, Any]:
    """The trajectory as a ``nav_msgs/Path`` (a dict of exactly its fields) in ``frame_id``
    (``map``: local metres; ``utm``: the map's CRS), stamped ``start`` + the sample's time."""
    ox, oy = frame_offset_m(terrain, frame_id)
    ns = stamps_ns(start, traj.t)
    poses = [{"header": header(int(ns[k]), frame_id),
              "pose": {"position": {"x": float(traj.x[k]) + ox, "y": float(traj.y[k]) + oy,
                                    "z": float(traj.z[k])},
                       "orientation": yaw_quaternion(float(traj.yaw[k]))}}
             for k in range(len(traj.t))]
    return {"header": header(epoch_ns(start), frame_id), "poses": poses}


def frames(terrain: TerrainMap) -> tuple[str, ...]:
    """The frames a map's poses can be given in: ``map``, and ``utm`` with a CRS."""
    return (MAP_FRAME, UTM_FRAME) if terrain.crs is not None else (MAP_FRAME,)


def frames_summary(terrain: TerrainMap) -> dict[str, Any]:
    """What ``summary.json`` says of the ROS frames: their names and meaning, and the
    static transform ``utm -> map`` (the origin offset, m; null without a CRS)."""
    return {"map": "local metres: x east, y north from the map grid's south-west corner",
            "utm": "the map's projected CRS (metres)" if terrain.crs is not None else None,
            "utm_to_map_translation_m": [terrain.origin_x_m, terrain.origin_y_m, 0.0]
            if terrain.crs is not None else None,
            "files": {f: ROS_PATH_FILES[f] for f in frames(terrain)}}


def write_ros_paths(traj: Trajectory, terrain: TerrainMap, folder: str | os.PathLike[str],
                    start: datetime) -> list[Path]:
    """Write :data:`ROS_PATH_FILES` (each frame of :func:`frames`) into ``folder``."""
    from ompl_terrain.outputs.files import atomic_write

    written = []
    for frame_id in frames(terrain):
        data = path_message(traj, terrain, start, frame_id)
        written.append(atomic_write(Path(folder) / ROS_PATH_FILES[frame_id],
                                    lambda fh, d=data: json.dump(d, fh)))
    return written
