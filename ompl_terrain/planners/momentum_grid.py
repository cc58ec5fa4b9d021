"""Momentum-aware guidance over (cell, speed): a backward search from the goal whose label
per cell is a vector over speed nodes, each grid step driven at full torque with the
longitudinal model's closed form (see :func:`_momentum_batch`), within the vehicle envelope
when it is on (:func:`_envelope_step_vt2`, and the tilt walls of
:mod:`ompl_terrain.planners.step_tilt`). Not admissible."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numba import njit

from ompl_terrain.planners.grid_search import (
    DI,
    DJ,
    POPS_PER_BATCH,
    drain,
    full,
    passable_and_goal,
    start_heap,
)
from ompl_terrain.planners.search_core import heap_pop, heap_push
from ompl_terrain.planners.step_tilt import cells_to_check, step_pose_status
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle import envelope as env
from ompl_terrain.vehicle import surface as sf
from ompl_terrain.vehicle.layout import (
    P_DRAG,
    P_ENVELOPE,
    P_GRAVITY,
    P_MASS,
    P_MU,
    P_ROLLING,
    P_VMAX,
    P_WHEEL_RADIUS,
)
from ompl_terrain.vehicle.longitudinal import net_force_cs
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.status import OK
from ompl_terrain.vehicle.surface import kernel_params


@njit(cache=True, inline="always")
def _envelope_step_vt2(p: np.ndarray, run: float, dz: float, s: float, xi_m: float,
                       mu: float) -> float:
    """A/b (m²/s²) of a grid step of horizontal ``run`` and rise ``dz`` (m) at full torque
    under the vehicle envelope (the drive within traction), on ground of lever arm ``xi_m``
    (m) and friction ``mu``, or NaN where the brakes cannot hold the forward speed cap
    downhill (a runaway). The tilt walls are
    :func:`~ompl_terrain.planners.step_tilt.step_pose_status`'s."""
    m = p[P_MASS]
    g = p[P_GRAVITY]
    cos_t = run / s
    sin_t = dz / s
    f_z = g * cos_t
    free = env.free_long_force_mu(p, mu, f_z, 0.0)
    force, _ = env.tyre_force(p, 1.0, free, 0.0, 0.0)  # (the drive: no resistances)
    rolling = m * f_z * xi_m / p[P_WHEEL_RADIUS]
    gravity = m * g * sin_t
    hold = rolling + gravity + p[P_DRAG] * p[P_VMAX] * p[P_VMAX]
    if env.hold_status_mu(p, mu, f_z, 0.0, hold) != OK:
        return math.nan
    return (force - rolling - gravity) / p[P_DRAG]


@njit(cache=True)
def _momentum_batch(elevation_m: np.ndarray, passable: np.ndarray, res: float, p: np.ndarray,
                    vmax: float, n_speeds: int, min_speed: float, check: np.ndarray,
                    di: np.ndarray, dj: np.ndarray, cost: np.ndarray, best: np.ndarray,
                    done: np.ndarray, vmin: np.ndarray, hf: np.ndarray, hi: np.ndarray,
                    size: int, max_pops: int) -> int:
    """Up to ``max_pops`` steps of the search for the cost-to-go J[i, j, k] = ``cost`` (s)
    from cell (i, j) at speed k·vmax/(n_speeds − 1); the state arrays are the caller's (see
    :func:`momentum_heuristic`), so it resumes where it stopped. Returns the heap size.

    A backward Dijkstra over cells whose label is a vector over speeds. Each grid step is
    driven at full torque with the closed-form speed of the longitudinal model (v² relaxes
    towards A/b over the length m/2b, capped at v_max), so the estimate knows the
    acceleration from rest and the momentum that carries over short steep runs; the step
    time is 2s/(v0 + v1) and the next cell's cost is interpolated linearly in speed.
    Feasibility is tracked exactly in continuous speed: ``vmin[c]``, the lowest speed from
    which the goal is reachable from c, goes back through each step by the inverse of the
    closed form, v0² = (v1² − (A/b)(1 − E)) / E with E = e^(−2bs/m). A speed node at or
    above a step's entry limit is feasible even when the lower node it interpolates from is
    not (it then takes the upper node's value): snapping feasibility to nodes instead walls
    off runs a vehicle reaches at a speed between two nodes. A cell is final when popped
    with its lowest cost over speeds; it then updates its neighbours' vectors, so every
    cell's values come from cells final before it (no cycles, one pass).
    """
    nrows, ncols = elevation_m.shape
    m = p[P_MASS]
    b = p[P_DRAG]
    dv = vmax / (n_speeds - 1)
    layer = sf.has_layer(p)
    envelope = p[P_ENVELOPE] != 0.0 or layer
    xi_own, mu_own = p[P_ROLLING], p[P_MU]
    for _ in range(max_pops):
        if size == 0:
            break
        f, c, size = heap_pop(hf, hi, size)
        i = c // ncols
        j = c - i * ncols
        if done[i, j] or f > best[i, j]:
            continue
        done[i, j] = True
        zb = elevation_m[i, j]
        for n in range(8):
            a = i + di[n]
            e_ = j + dj[n]
            if a < 0 or a >= nrows or e_ < 0 or e_ >= ncols or done[a, e_] \
                    or not passable[a, e_]:
                continue
            # The vehicle drives from (a, e_) into (i, j).
            run = res * (math.sqrt(2.0) if di[n] != 0 and dj[n] != 0 else 1.0)
            dz = zb - elevation_m[a, e_]
            s = math.sqrt(run * run + dz * dz)
            # On the ground of the cell it drives from (its class's ξ, μ and speed cap).
            xi_m, mu, v_top = xi_own, mu_own, vmax
            if layer:
                xi_m, mu, v_top = sf.surface_at(p, passable, a, e_)
                if v_top > vmax:
                    v_top = vmax
            # The tilt wall is asked about at the step's first write (below): a step that
            # changes nothing changes nothing, wall or not (the same grid, fewer poses).
            pose = envelope and check[a, e_] != 0
            if envelope:
                vt2 = _envelope_step_vt2(p, run, dz, s, xi_m, mu)
                if vt2 != vt2:  # NaN: the envelope forbids the step
                    continue
            else:
                vt2 = net_force_cs(p, 1.0, run / s, dz / s) / b
            e = math.exp(-2.0 * b * s / m)
            # Lowest entry speed that leaves the step fast enough to go on from (i, j).
            v_need = max(vmin[i, j], min_speed)
            if e < 1e-300:
                # A slope kilometres long in one step (a spike or an undeclared fill value in
                # the DTM): e underflows, and the end speed is the terminal one whatever the
                # entry speed.
                if vt2 < v_need * v_need:
                    continue
                v0_need = 0.0
            else:
                v0_need = math.sqrt(max((v_need * v_need - vt2 * (1.0 - e)) / e, 0.0))
            if v0_need > v_top:
                continue
            if v0_need < vmin[a, e_]:
                if pose and step_pose_status(p, elevation_m, res, a, e_, i, j, mu) != OK:
                    continue
                pose = False
                vmin[a, e_] = v0_need
            improved = False
            for k in range(n_speeds):
                v0 = k * dv
                if v0 < v0_need:
                    continue
                if layer and v0 > v_top:
                    v0 = v_top  # the class is entered at its cap (as the simulator does)
                v1 = math.sqrt(max(vt2 * (1.0 - e) + v0 * v0 * e, v_need * v_need))
                if layer and v1 > v_top:
                    v1 = v_top
                if v1 >= vmax:
                    jb = cost[i, j, n_speeds - 1]
                    v1 = vmax
                else:
                    x = v1 / dv
                    k0 = int(x)
                    fr = x - k0
                    lo = cost[i, j, k0]
                    hi_ = cost[i, j, k0 + 1]
                    if lo == np.inf:
                        jb = hi_
                    elif hi_ == np.inf:
                        jb = lo
                    else:
                        jb = lo + fr * (hi_ - lo)
                if jb == np.inf:
                    continue
                cand = 2.0 * s / (v0 + v1) + jb
                if cand < cost[a, e_, k]:
                    if pose:
                        if step_pose_status(p, elevation_m, res, a, e_, i, j, mu) != OK:
                            break  # a wall: nothing of this step was written
                        pose = False
                    cost[a, e_, k] = cand
                    if cand < best[a, e_]:
                        best[a, e_] = cand
                        improved = True
            if improved:
                size = heap_push(hf, hi, size, best[a, e_], a * ncols + e_)
    return size


MOMENTUM_SPEED_NODES = 11
"""Speed nodes of the momentum guidance: 0, 0.5, ..., 5 m/s for the default vehicle."""


def momentum_heuristic(terrain: TerrainMap, vehicle: VehicleParams,
                       goal_xy: tuple[float, float], n_speeds: int = MOMENTUM_SPEED_NODES,
                       min_speed_m_s: float = 0.2,
                       should_stop: Callable[[], bool] | None = None,
                       region: np.ndarray | None = None) -> np.ndarray:
    """Guidance estimate (s) per (row, col, speed node) at full torque with momentum (not
    admissible); speed node k is k · v_max / (n_speeds − 1), v_max the larger speed cap.
    Steps that would slow the vehicle below ``min_speed_m_s`` (the search's stall margin)
    are infeasible from that speed. ``region`` (a cell mask, None for all) keeps the search
    inside a corridor."""
    passable, gi, gj = passable_and_goal(terrain, goal_xy, region)
    vmax = max(vehicle.max_speed_m_s, vehicle.max_reverse_speed_m_s)
    rows, cols = terrain.shape
    n_speeds = int(n_speeds)
    cost = full((rows, cols, n_speeds), np.inf, should_stop)
    best = np.full((rows, cols), np.inf)
    vmin = np.full((rows, cols), np.inf)
    cost[gi, gj, :] = best[gi, gj] = vmin[gi, gj] = 0.0
    done = np.zeros((rows, cols), dtype=np.bool_)
    hf, hi = start_heap(rows * cols, gi * cols + gj)
    p = kernel_params(vehicle, terrain)
    args = (terrain.elevation_m, passable, terrain.resolution_m, p, vmax, n_speeds,
            float(min_speed_m_s), cells_to_check(terrain, p), DI, DJ, cost, best, done, vmin,
            hf, hi)
    # A momentum step does about 11 times a plain step's work: fewer per batch.
    drain(lambda size: _momentum_batch(*args, size, POPS_PER_BATCH // 8), 1, should_stop)
    return cost
