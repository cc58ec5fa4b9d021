"""The guidance grids' tilt walls: grid steps the vehicle envelope forbids by tip-over, wheel
step or side slip, judged by the simulator's own envelope checks.

A guidance grid (``terrain``, ``momentum``) drives each 8-connected grid step straight from
one cell centre to the next. Without these walls it crossed embankments the vehicle cannot:
on the 250 m crop of ``slovenia_hill`` its route ran straight down two 40-45 degree banks
(simulated as straight 2 m primitives, 6 of its 160 steps failed the wheel-step limit and 2
the tip-over limit), so its estimate at the start was 48 s against the 59.6 s the vehicle
needs round them, and the search expanded 2.2 M nodes before its first path.

:func:`step_pose_status` places the vehicle at the step's midpoint, heading along the step,
and asks the envelope (:mod:`ompl_terrain.vehicle.envelope`) what the simulator asks at a
substep's end: the body plane through the four wheel contacts against the tip-over limits,
each wheel's height change over one substep (``SUBSTEP_M``, centred on the midpoint) against
the step limit, and the cross slope's gravity against the grip at rest (a side slip). Each
check is off when the vehicle's is.

One pose per grid step, at eight headings: a guidance wall, not a proof (the admissible
grids have none of these walls). The vehicle may pass a slope between the grid's headings,
or meet a limit between two cell centres that the midpoint misses.

The pose costs eight bilinear lookups, which doubled the steady-state grid's time. Most
cells cannot hold a wall at all: :func:`cells_to_check` marks the cells where the map's bound
on the gradient within the wheels' reach exceeds the gentlest slope at which any of the four
checks can fire (the same mean-value argument as the search's envelope shortcut,
:mod:`ompl_terrain.planners.envelope_grid`); the grids pose the vehicle only on steps from
those cells.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ompl_terrain.terrain.gradient_window import CellWindow
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle import envelope as env
from ompl_terrain.vehicle.layout import (
    P_MAX_STEP,
    P_MU,
    P_SURF,
    P_SURF_N,
    P_TAN_PITCH_DOWN,
    P_TAN_PITCH_UP,
    P_TAN_ROLL,
    P_WHEEL_REACH,
    SURF_STRIDE,
)
from ompl_terrain.vehicle.motion_model import SUBSTEP_M
from ompl_terrain.vehicle.status import LATERAL, OK


def gentlest_wall_tan(p: np.ndarray) -> float:
    """The least gradient (tan) at which :func:`step_pose_status` can refuse a pose, from
    kernel parameters ``p``: the body plane's pitch and roll and a wheel's rise over a
    substep are each at most the gradient bound times their span; the side slip needs
    tan φ > μ cos θ, so a gradient b with b √(1 + b²) > μ (μ the least of the map's classes).
    inf when every check is off."""
    mu = p[P_MU]
    for k in range(int(p[P_SURF_N])):
        mu = min(mu, p[P_SURF + SURF_STRIDE * k + 1])
    slip = math.sqrt(0.5 * (math.sqrt(1.0 + 4.0 * mu * mu) - 1.0)) if math.isfinite(mu) \
        else math.inf
    return min(p[P_TAN_PITCH_UP], p[P_TAN_PITCH_DOWN], p[P_TAN_ROLL],
               p[P_MAX_STEP] / SUBSTEP_M, slip)


def cells_to_check(terrain: TerrainMap, p: np.ndarray, window: CellWindow | None = None
                   ) -> np.ndarray:
    """``uint8`` per cell: 1 where a grid step from the cell can meet a tilt wall (the map's
    gradient bound within the wheels' reach of the step's midpoint pose exceeds
    :func:`gentlest_wall_tan`), 0 where it provably cannot. With ``window`` (cells; for a
    grid search that steps from no other cell) the bound is computed there only and every
    other cell is 1: checked, so the grid is the same."""
    limit = gentlest_wall_tan(p)
    if not math.isfinite(limit):
        return np.zeros(terrain.shape, dtype=np.uint8)
    # The midpoint lies within half a diagonal of the cell; the wheels within their reach
    # of it, each over half a substep either way.
    reach = p[P_WHEEL_REACH] + 0.5 * SUBSTEP_M + 0.5 * math.sqrt(2.0) * terrain.resolution_m
    return (terrain.max_gradient_within(reach, window) > limit).astype(np.uint8)


@njit(cache=True)
def step_pose_status(p: np.ndarray, elevation_m: np.ndarray, res: float, a: int, b: int,
                     i: int, j: int, mu: float) -> int:
    """The envelope's verdict on driving the grid step from cell ``(a, b)`` to the
    neighbouring cell ``(i, j)``, at the step's midpoint, on ground of friction ``mu``:
    ``envelope.OK``, ``TIP_OVER``, ``STEP`` or ``LATERAL`` (the cross slope alone slides the
    vehicle)."""
    dx = float(j - b)
    dy = float(i - a)
    norm = (dx * dx + dy * dy) ** 0.5
    c = dx / norm
    s = dy / norm
    x = 0.5 * (b + j + 1) * res
    y = 0.5 * (a + i + 1) * res
    h = 0.5 * SUBSTEP_M
    r0, r1, r2, r3 = env.wheel_heights(elevation_m, res, p, x - h * c, y - h * s, c, s)
    f0, f1, f2, f3 = env.wheel_heights(elevation_m, res, p, x + h * c, y + h * s, c, s)
    tan_pitch, tan_roll = env.plane_tilt(p, f0, f1, f2, f3)
    status = env.geometry_status(p, tan_pitch, tan_roll, f0 - r0, f1 - r1, f2 - r2, f3 - r3)
    if status != OK:
        return status
    cos_slope = 1.0 / (1.0 + tan_pitch * tan_pitch) ** 0.5
    f_z, f_y = env.specific_forces(p, cos_slope, tan_roll)
    if env.free_long_force_mu(p, mu, f_z, f_y) < 0.0:
        return LATERAL
    return OK
