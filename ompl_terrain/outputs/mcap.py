"""``plan.mcap``: the plan as a ROS 2 log (MCAP, rosbag2's default storage since Iron) that
Foxglove, ``ros2 bag info`` and ``ros2 bag play`` open, written with the ``mcap`` and
``mcap-ros2-support`` libraries (the ``[ros]`` extra) and no ROS install.

Topics (frames as in :mod:`ompl_terrain.outputs.ros`; every message CDR-encoded against the
definitions of :mod:`ompl_terrain.outputs.ros_messages`):

* ``/plan`` (``nav_msgs/msg/Path``, frame ``map``) and ``/plan_utm`` (the same in ``utm``;
  maps with a CRS only), once at the start time;
* ``/trajectory`` (``nav_msgs/msg/Odometry``), one message per trajectory sample at its own
  time: a standard type that carries the pose and the velocity together, which Foxglove draws
  as poses and a controller reads as its reference; ``child_frame_id`` ``base_link``, the
  twist in the body frame (``linear.x`` the signed speed, m/s, < 0 reversing; ``angular.z``
  the yaw rate κ·v, rad/s); covariances zero (a plan, not an estimate);
* ``/terrain`` (``nav_msgs/msg/OccupancyGrid``, frame ``map``): 100 obstacle, 0 free, −1 no
  data, one cell per map cell, row 0 the southern edge as ROS wants it;
* ``/tf_static`` (``tf2_msgs/msg/TFMessage``): ``utm -> map``, the origin offset (maps with
  a CRS only). rosbag2 would also record its latched (transient-local) QoS, which
  ``mcap-ros2-support`` cannot write; ``ros2 bag play`` then needs
  ``--qos-profile-overrides-path`` for a late subscriber to get it.
"""

from __future__ import annotations

import os
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ompl_terrain.errors import OmplTerrainError
from ompl_terrain.outputs.clock import epoch_ns, stamps_ns
from ompl_terrain.outputs.ros import (
    MAP_FRAME,
    UTM_FRAME,
    frame_offset_m,
    frames,
    header,
    path_message,
    yaw_quaternion,
)
from ompl_terrain.outputs.ros_messages import msgdef

if TYPE_CHECKING:
    from ompl_terrain.terrain.map import TerrainMap
    from ompl_terrain.trajectory import Trajectory

MCAP_FILE = "plan.mcap"
BODY_FRAME = "base_link"
ROS_EXTRA_HINT = ("plan.mcap needs the [ros] extra: pip install 'ompl_terrain[ros]' (the mcap "
                  "and mcap-ros2-support packages)")
OCCUPIED, FREE, UNKNOWN = 100, 0, -1
"""``nav_msgs/OccupancyGrid`` cell values."""


def require_ros_extra() -> None:
    """Raise :class:`OmplTerrainError` saying what to install when ``mcap`` or
    ``mcap-ros2-support`` is missing."""
    try:
        import mcap_ros2.writer  # noqa: F401
    except ImportError:
        raise OmplTerrainError(ROS_EXTRA_HINT) from None


def occupancy_grid(terrain: TerrainMap, ns: int) -> dict[str, Any]:
    """The map's obstacles as a ``nav_msgs/OccupancyGrid`` in frame ``map``."""
    rows, cols = terrain.shape
    cells = np.where(np.asarray(terrain.obstacle, bool), OCCUPIED, FREE).astype(np.int8)
    cells[~np.asarray(terrain.valid, bool)] = UNKNOWN
    origin = {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": yaw_quaternion(0.0)}
    return {"header": header(ns, MAP_FRAME),
            "info": {"map_load_time": header(ns, MAP_FRAME)["stamp"],
                     "resolution": float(terrain.resolution_m), "width": cols,
                     "height": rows, "origin": origin},
            # south-up rows, row-major: ROS's order (cell (0, 0) at the origin)
            "data": cells.ravel().tolist()}


def odometry(traj: Trajectory, k: int, ns: int) -> dict[str, Any]:
    """Sample ``k`` of the trajectory as a ``nav_msgs/Odometry`` in frame ``map``."""
    v = float(traj.v[k])
    zero = [0.0] * 36
    return {"header": header(ns, MAP_FRAME), "child_frame_id": BODY_FRAME,
            "pose": {"pose": {"position": {"x": float(traj.x[k]), "y": float(traj.y[k]),
                                           "z": float(traj.z[k])},
                              "orientation": yaw_quaternion(float(traj.yaw[k]))},
                     "covariance": zero},
            "twist": {"twist": {"linear": {"x": v, "y": 0.0, "z": 0.0},
                                "angular": {"x": 0.0, "y": 0.0,
                                            "z": float(traj.kappa[k]) * v}},
                      "covariance": zero}}


def tf_static(terrain: TerrainMap, ns: int) -> dict[str, Any]:
    """The static transform ``utm -> map`` as a ``tf2_msgs/TFMessage``."""
    ox, oy = frame_offset_m(terrain, UTM_FRAME)
    return {"transforms": [{"header": header(ns, UTM_FRAME), "child_frame_id": MAP_FRAME,
                            "transform": {"translation": {"x": ox, "y": oy, "z": 0.0},
                                          "rotation": yaw_quaternion(0.0)}}]}


def write_mcap(traj: Trajectory, terrain: TerrainMap, path: str | os.PathLike[str],
               start: datetime) -> Path:
    """Write ``plan.mcap`` (the topics above) to ``path``, under a temporary name renamed
    into place. Raises :class:`OmplTerrainError` without the ``[ros]`` extra."""
    require_ros_extra()
    from mcap_ros2.writer import Writer

    target = Path(path)
    tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}")
    t0 = epoch_ns(start)
    try:
        with open(tmp, "wb") as fh:
            writer = Writer(fh)
            schemas: dict[str, Any] = {}

            def put(topic: str, datatype: str, message: dict[str, Any], ns: int) -> None:
                if datatype not in schemas:
                    schemas[datatype] = writer.register_msgdef(datatype, msgdef(datatype))
                writer.write_message(topic, schemas[datatype], message, log_time=ns,
                                     publish_time=ns)

            with_crs = UTM_FRAME in frames(terrain)
            if with_crs:
                put("/tf_static", "tf2_msgs/msg/TFMessage", tf_static(terrain, t0), t0)
            put("/terrain", "nav_msgs/msg/OccupancyGrid", occupancy_grid(terrain, t0), t0)
            for frame_id, topic in ((MAP_FRAME, "/plan"), (UTM_FRAME, "/plan_utm")):
                if frame_id in frames(terrain):
                    put(topic, "nav_msgs/msg/Path",
                        path_message(traj, terrain, start, frame_id), t0)
            for k, ns in enumerate(stamps_ns(start, traj.t)):
                put("/trajectory", "nav_msgs/msg/Odometry", odometry(traj, k, int(ns)),
                    int(ns))
            writer.finish()
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()
    return target
