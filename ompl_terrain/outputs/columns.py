"""The per-point values the GIS and field formats share, under one set of names.

The GeoPackage's ``trajectory`` layer and the GeoJSON ``trajectory`` feature carry the same
columns (:func:`trajectory_columns`); the GeoPackage's ``path`` layer and the GeoJSON ``path``
feature the same line fields (:func:`path_line_fields`). Headings come twice: ``yaw_deg``, the
grid heading (counter-clockwise from the map grid's east, as the planner uses it), and
``azimuth_deg``, clockwise from true north, as a GIS or a compass reads it
(:func:`~ompl_terrain.outputs.wgs84.azimuth_deg`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ompl_terrain.outputs.wgs84 import azimuth_deg

if TYPE_CHECKING:
    from ompl_terrain.run.result import PlanResult
    from ompl_terrain.terrain.map import TerrainMap
    from ompl_terrain.trajectory import Trajectory


def direction(v_m_s: np.ndarray) -> np.ndarray:
    """+1 forward, −1 reverse, 0 at rest, from a signed speed (m/s)."""
    return np.sign(np.asarray(v_m_s, dtype=np.float64)).astype(np.int32)


def path_line_fields(result: PlanResult) -> dict[str, object]:
    """The fields of the path line: planner, status, re-simulated travel time (s), 2-D
    length (m)."""
    return {"planner": result.planner, "status": result.status,
            "travel_time_s": float(result.resim_travel_time_s or math.nan),
            "length_2d_m": float(result.path_length_2d_m or math.nan)}


def trajectory_columns(traj: Trajectory, terrain: TerrainMap) -> dict[str, np.ndarray]:
    """One array per trajectory sample and name, in order: ``t_s`` (s from the start),
    ``v_m_s`` (signed, < 0 in reverse), ``direction``, ``a_m_s2``, ``kappa_per_m``,
    ``yaw_rad`` and ``yaw_deg`` (grid heading, counter-clockwise from grid east),
    ``azimuth_deg`` (clockwise from north,
    :func:`~ompl_terrain.outputs.wgs84.azimuth_deg`) and ``z_m`` (the DTM's
    height). The formats add the time of day (``time``) from the run's start time."""
    yaw = np.asarray(traj.yaw, dtype=np.float64)
    return {"t_s": np.asarray(traj.t, float), "v_m_s": np.asarray(traj.v, float),
            "direction": direction(traj.v), "a_m_s2": np.asarray(traj.a, float),
            "kappa_per_m": np.asarray(traj.kappa, float), "yaw_rad": yaw,
            "yaw_deg": np.degrees(yaw),
            "azimuth_deg": azimuth_deg(terrain, traj.x, traj.y, yaw),
            "z_m": np.asarray(traj.z, float)}


def speed_segments(traj: Trajectory) -> dict[str, np.ndarray]:
    """Per segment ``k -> k+1`` of the trajectory: ``speed_m_s`` (the mean of its ends'
    ``|v|``), ``v_m_s`` (the mean signed speed) and ``t_start_s`` (s): what the line layers
    are coloured and timed by."""
    v = np.asarray(traj.v, dtype=np.float64)
    return {"speed_m_s": 0.5 * (np.abs(v[:-1]) + np.abs(v[1:])),
            "v_m_s": 0.5 * (v[:-1] + v[1:]),
            "t_start_s": np.asarray(traj.t, float)[:-1]}
