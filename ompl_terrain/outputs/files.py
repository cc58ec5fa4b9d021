"""Writing plan results: CSV and the JSON summary (the GIS formats are in
:mod:`ompl_terrain.outputs.gis`, the ROS ones in :mod:`ompl_terrain.outputs.ros` and
:mod:`ompl_terrain.outputs.mcap`, GPX and KML in :mod:`ompl_terrain.outputs.field`).

Nothing half-written: every file goes to a temporary name beside its target and is renamed
into place once complete.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from ompl_terrain.run.result import PlanResult, jsonable
from ompl_terrain.terrain.map import TerrainMap

if TYPE_CHECKING:
    from ompl_terrain.trajectory import Trajectory

CSV_COLUMNS = ("t_s", "x_local_m", "y_local_m", "easting_m", "northing_m", "z_m", "yaw_rad",
               "v_m_s", "steer_rad", "drive_command")
"""Columns of ``path.csv``: time; local metres (from the map's south-west corner) and map
coordinates (the map's CRS, or local metres again for a map without one); elevation;
heading; signed speed (< 0 in reverse); steering angle; the drive (torque) command as a
fraction of the maximum, −1..1 (negative: braking or driving backwards)."""


def atomic_write(path: str | os.PathLike[str], write: Callable[[IO[str]], None]) -> Path:
    """Call ``write(file)`` on a temporary file beside ``path``, then rename it into place."""
    target = Path(path)
    tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "w", newline="") as fh:
            write(fh)
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()
    return target


def write_csv(result: PlanResult, terrain: TerrainMap, path: str | os.PathLike[str]) -> Path:
    """Write the re-simulated path as CSV with the columns of :data:`CSV_COLUMNS`: local and
    map coordinates (the map's CRS: local + the map's origin), SI units."""
    arr = result.path_array()
    if arr is None:
        raise ValueError(f"{result.planner}: no path to export ({result.reason})")

    def write(fh: IO[str]) -> None:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for t, x, y, z, yaw, v, steer, u in arr:
            w.writerow([f"{t:.6f}", f"{x:.6f}", f"{y:.6f}", f"{x + terrain.origin_x_m:.6f}",
                        f"{y + terrain.origin_y_m:.6f}", f"{z:.6f}", f"{yaw:.6f}",
                        f"{v:.6f}", f"{steer:.6f}", f"{u:.6f}"])

    return atomic_write(path, write)


TRAJECTORY_CSV_COLUMNS = ("t_s", "x_local_m", "y_local_m", "easting_m", "northing_m", "z_m",
                          "yaw_rad", "kappa_per_m", "v_m_s", "a_m_s2", "speed_cap_m_s",
                          "limited_by")
"""Columns of ``trajectory.csv``: time, local and map coordinates (the map's CRS; local + the
map's origin), heading, curvature, signed speed and acceleration, the speed cap and what
bounds the speed."""


def write_trajectory_csv(result: PlanResult, terrain: TerrainMap,
                         path: str | os.PathLike[str]) -> Path:
    """Write the result's trajectory as timed poses (:data:`TRAJECTORY_CSV_COLUMNS`)."""
    traj = _trajectory_of(result)

    def write(fh: IO[str]) -> None:
        w = csv.writer(fh)
        w.writerow(TRAJECTORY_CSV_COLUMNS)
        for k in range(len(traj.t)):
            w.writerow([f"{traj.t[k]:.4f}", f"{traj.x[k]:.4f}", f"{traj.y[k]:.4f}",
                        f"{traj.x[k] + terrain.origin_x_m:.4f}",
                        f"{traj.y[k] + terrain.origin_y_m:.4f}", f"{traj.z[k]:.4f}",
                        f"{traj.yaw[k]:.6f}", f"{traj.kappa[k]:.6f}", f"{traj.v[k]:.4f}",
                        f"{traj.a[k]:.4f}", f"{traj.cap_m_s[k]:.4f}", traj.limited_by[k]])

    return atomic_write(path, write)


def _trajectory_of(result: PlanResult) -> Trajectory:
    if result.trajectory is None or len(result.trajectory.t) == 0:
        raise ValueError(f"{result.planner}: no trajectory to export (plan with smooth=True "
                         f"and a path: {result.reason})")
    return result.trajectory


def write_json(data: Any, path: str | os.PathLike[str]) -> Path:
    """Write JSON (NaN/inf as null) atomically."""
    clean = jsonable(data)
    return atomic_write(path, lambda fh: json.dump(clean, fh, indent=2))
