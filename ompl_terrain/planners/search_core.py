"""The compiled Hybrid-A* search loop over (x, y, ψ, v), with travel time as cost.

Every node is a record of one numpy array (:data:`NODE_DTYPE`). The open set is a 4-ary heap
of packed ``(f, node)`` keys (:mod:`.open_set`); the closed set is a paged dense table
(:mod:`.state_table`) from the discrete key ``(cell row, cell col, heading bin, direction[,
velocity bin])`` to the best node for it, or "closed". Python owns the arrays
(:class:`ompl_terrain.planners.search.HybridAStarSearch`) and calls :func:`search_batch`
repeatedly with a budget of expansions, checking OMPL's termination condition in between and
growing the arrays when the kernel asks for room.

A child reaching a key already held by an open node with a higher ``g`` replaces it (the old
node is marked superseded and skipped when popped); a child reaching a closed key is dropped.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ompl_terrain.planners import open_set
from ompl_terrain.planners.state_table import (
    CLOSED,
    EMPTY,
    L_PAGE_KEYS,
    claim_slot,
    find_slot,
    key_parts,
)
from ompl_terrain.terrain.prefetch import prefetch
from ompl_terrain.terrain.queries import elevation_at
from ompl_terrain.vehicle import envelope as env
from ompl_terrain.vehicle import footprint as fp
from ompl_terrain.vehicle.brake_targets import simulate_brake_targets
from ompl_terrain.vehicle.braking import simulate_brake_stepped, simulate_stop_stepped
from ompl_terrain.vehicle.kinematics import advance_arc, curvature_per_m
from ompl_terrain.vehicle.layout import P_REAR_TO_CG, P_VMAX, P_VREV_MAX, P_WHEELBASE
from ompl_terrain.vehicle.motion_model import per_substep_forces
from ompl_terrain.vehicle.primitive import simulate_arc_stepped
from ompl_terrain.vehicle.status import (
    CANNOT_STOP,
    INVALID_CELL,
    LATERAL,
    OBSTACLE,
    OFF_MAP,
    OK,
    RUNAWAY,
    STALL,
    STEP,
    SURFACE_CAP,
    TIP_OVER,
)

# --- configuration vector ----------------------------------------------------------------
C_ARC_M = 0
C_SUBSTEP_M = 1
C_MODE = 2
C_HEADING_BINS = 3
C_VBIN_M_S = 4  # 0 = velocity not part of the key
C_GOAL_X = 5
C_GOAL_Y = 6
C_GOAL_Z = 7
C_GOAL_TOL_M = 8
C_GOAL_YAW = 9
C_GOAL_YAW_TOL = 10  # < 0: any heading
C_WEIGHT = 11
C_VMAX = 12
C_DIR_CHANGE_PENALTY_S = 13
C_REVERSE_MULTIPLIER = 14
C_ALLOW_REVERSE = 15
C_USE_GRID_H = 16
C_MIN_SPEED_M_S = 17
N_CONFIG = 18

# --- counters ----------------------------------------------------------------------------
K_NODES = 0
K_HEAP = 1
K_EXPANDED = 2
K_GENERATED = 3
K_PRUNE_STALL = 4
K_PRUNE_OBSTACLE = 5
K_PRUNE_OFFMAP = 6
K_PRUNE_INVALID = 7
K_PRUNE_CANNOT_STOP = 8
K_PRUNE_CLOSED = 9
K_PRUNE_WORSE = 10
K_PAGES = 11
K_HEAP_PEAK = 12
K_GOAL_NODE = 13
K_REPLACED = 14
K_PRUNE_UNREACHABLE = 15
K_LAST_EXPANDED = 16  # the node expanded last (analytic expansion shoots from it)
K_PRUNE_RUNAWAY = 17  # the envelope's limits (ompl_terrain.vehicle.envelope)
K_PRUNE_LATERAL = 18
K_PRUNE_TIP_OVER = 19
K_PRUNE_STEP = 20
K_PRE_BRAKES = 21  # children entered after braking to their arc's side-force cap
K_PRUNE_SURFACE_CAP = 22  # entered a slower surface class too fast (surface_ahead)
N_COUNTERS = 23

# --- batch outcome -----------------------------------------------------------------------
BATCH_CONTINUE = 0
BATCH_GOAL = 1
BATCH_EXHAUSTED = 2
BATCH_NEED_ROOM = 3

FLAG_CLOSED = 1
FLAG_SUPERSEDED = 2

NODE_DTYPE = np.dtype([
    ("x", np.float64), ("y", np.float64), ("yaw", np.float64), ("v", np.float64),
    ("g", np.float64), ("parent", np.int32), ("dir", np.int8), ("steer", np.int8),
    ("flag", np.uint8), ("pad", np.uint8)])
"""One search node, 48 bytes: pose (local m, rad), speed (m/s, >= 0, along ``dir``), cost so
far ``g`` (s), parent node (-1 at the start), direction (+1/-1), steering index, flags.

One record, not one array per field: a popped node is a random place in millions of nodes,
and its fields then share one or two cache lines instead of nine. All float64: the
integrated mode's path must replay bit for bit in the propagator, and a float32 heading or
speed (tried) flips near-stall primitives between the search and the replay."""


# --- binary heap on (f, node) ------------------------------------------------------------
@njit(cache=True)
def heap_push(hf: np.ndarray, hn: np.ndarray, size: int, f: float, node: int) -> int:
    """Push and return the new size (capacity must allow it)."""
    i = size
    while i > 0:
        parent = (i - 1) >> 1
        if hf[parent] <= f:
            break
        hf[i] = hf[parent]
        hn[i] = hn[parent]
        i = parent
    hf[i] = f
    hn[i] = node
    return size + 1


@njit(cache=True)
def heap_pop(hf: np.ndarray, hn: np.ndarray, size: int) -> tuple[float, int, int]:
    """Pop the smallest f; returns ``(f, node, new_size)``."""
    top_f = hf[0]
    top_n = hn[0]
    size -= 1
    if size > 0:
        f = hf[size]
        n = hn[size]
        i = 0
        while True:
            c = 2 * i + 1
            if c >= size:
                break
            if c + 1 < size and hf[c + 1] < hf[c]:
                c += 1
            if hf[c] >= f:
                break
            hf[i] = hf[c]
            hn[i] = hn[c]
            i = c
        hf[i] = f
        hn[i] = n
    return top_f, top_n, size


@njit(cache=True, inline="always")
def heuristic_s(
    elevation_m: np.ndarray, res: float, cfg: np.ndarray, grid_h: np.ndarray, x: float, y: float,
    v: float
) -> float:
    """Lower bound on travel time (s): eq. 16 to the goal region's edge, max the grid bound.

    ``grid_h[row, col, k]``: one value per cell (k = 0 only), or one per speed node
    k · v_max / (n − 1) (the momentum guidance), interpolated linearly at the speed ``v``.
    """
    dx = cfg[C_GOAL_X] - x
    dy = cfg[C_GOAL_Y] - y
    dz = cfg[C_GOAL_Z] - elevation_at(elevation_m, res, x, y)
    d = math.sqrt(dx * dx + dy * dy + dz * dz) - cfg[C_GOAL_TOL_M]
    h = d / cfg[C_VMAX] if d > 0.0 else 0.0
    if cfg[C_USE_GRID_H] > 0.0:
        i = int(y / res)
        j = int(x / res)
        n_v = grid_h.shape[2]
        if n_v == 1:
            hg = grid_h[i, j, 0]
        else:
            s = abs(v) / cfg[C_VMAX] * (n_v - 1)
            k = min(int(s), n_v - 2)
            f = min(s - k, 1.0)
            hg = grid_h[i, j, k] + f * (grid_h[i, j, k + 1] - grid_h[i, j, k])
        if hg > h:
            h = hg
    return h


@njit(cache=True, inline="always")
def is_goal(cfg: np.ndarray, x: float, y: float, yaw: float) -> bool:
    """Whether a pose lies in the goal region (position and optional heading tolerance)."""
    dx = cfg[C_GOAL_X] - x
    dy = cfg[C_GOAL_Y] - y
    if dx * dx + dy * dy > cfg[C_GOAL_TOL_M] * cfg[C_GOAL_TOL_M]:
        return False
    if cfg[C_GOAL_YAW_TOL] < 0.0:
        return True
    d = yaw - cfg[C_GOAL_YAW]
    d = d - 2.0 * math.pi * math.floor((d + math.pi) / (2.0 * math.pi))
    return abs(d) <= cfg[C_GOAL_YAW_TOL]


@njit(cache=True, inline="always")
def _count_prune(counters: np.ndarray, status: int) -> None:
    if status == STALL:
        counters[K_PRUNE_STALL] += 1
    elif status == OBSTACLE:
        counters[K_PRUNE_OBSTACLE] += 1
    elif status == OFF_MAP:
        counters[K_PRUNE_OFFMAP] += 1
    elif status == INVALID_CELL:
        counters[K_PRUNE_INVALID] += 1
    elif status == CANNOT_STOP:
        counters[K_PRUNE_CANNOT_STOP] += 1
    elif status == RUNAWAY:
        counters[K_PRUNE_RUNAWAY] += 1
    elif status == LATERAL:
        counters[K_PRUNE_LATERAL] += 1
    elif status == TIP_OVER:
        counters[K_PRUNE_TIP_OVER] += 1
    elif status == STEP:
        counters[K_PRUNE_STEP] += 1
    elif status == SURFACE_CAP:
        counters[K_PRUNE_SURFACE_CAP] += 1


# --- per-search table of primitive constants ---------------------------------------------
T_KAPPA = 0  # curvature (1/m), the same in both direction rows
T_STEP_C = 1  # cos and sin of one substep's turn kappa * sigma
T_STEP_S = 2
T_HALF_C = 3  # ... and of half of it
T_HALF_S = 4
T_END_X = 5  # the primitive's end pose in the body frame (paper eq. 6)
T_END_Y = 6
T_END_YAW = 7
T_STOP_STEP_C = 8  # cos and sin of a braking substep's turn kappa * substep, and its half
T_STOP_STEP_S = 9
T_STOP_HALF_C = 10
T_STOP_HALF_S = 11
T_VCAP = 12  # the arc's speed cap (m/s): the direction's, and the side-force cap
N_TABLE = 13


@njit(cache=True)
def primitive_table(p: np.ndarray, steering_rad: np.ndarray, arc_m: float, substep_m: float
                    ) -> np.ndarray:
    """``table[T_*, direction (0 forward, 1 reverse), steering]``: the constants of every
    primitive, so that an expansion costs two trig calls."""
    n_steer = steering_rad.shape[0]
    n_sub = max(1, int(math.ceil(arc_m / substep_m - 1e-9)))
    table = np.empty((N_TABLE, 2, n_steer))
    for si in range(n_steer):
        kappa = curvature_per_m(p[P_WHEELBASE], p[P_REAR_TO_CG], steering_rad[si])
        for di in range(2):
            sig = arc_m / n_sub * (1.0 if di == 0 else -1.0)
            table[T_KAPPA, di, si] = kappa
            table[T_STEP_C, di, si] = math.cos(kappa * sig)
            table[T_STEP_S, di, si] = math.sin(kappa * sig)
            table[T_HALF_C, di, si] = math.cos(0.5 * kappa * sig)
            table[T_HALF_S, di, si] = math.sin(0.5 * kappa * sig)
            table[T_END_X, di, si], table[T_END_Y, di, si], table[T_END_YAW, di, si] = \
                advance_arc(0.0, 0.0, 0.0, sig * n_sub, kappa)
            # A stop brakes in substeps of exactly substep_m (see simulate_stop).
            stop = substep_m * (1.0 if di == 0 else -1.0)
            table[T_STOP_STEP_C, di, si] = math.cos(kappa * stop)
            table[T_STOP_STEP_S, di, si] = math.sin(kappa * stop)
            table[T_STOP_HALF_C, di, si] = math.cos(0.5 * kappa * stop)
            table[T_STOP_HALF_S, di, si] = math.sin(0.5 * kappa * stop)
            table[T_VCAP, di, si] = env.arc_speed_cap(p, 1 if di == 0 else -1, kappa)
    return table


@njit(cache=True, inline="always")
def _caps_below(prims: np.ndarray, dis: int, v0: float) -> tuple[float, float]:
    """The two largest distinct arc speed caps (m/s) below ``v0`` of direction ``dis``'s
    primitives (``T_VCAP``), largest first; -1 where there is none."""
    hi = lo = -1.0
    for si in range(prims.shape[2]):
        cap = prims[T_VCAP, dis, si]
        if cap < v0:  # (a child brakes when its start speed exceeds its arc's cap)
            if cap > hi:
                lo, hi = hi, cap
            elif lo < cap < hi:
                lo = cap
    return hi, lo


@njit(cache=True, inline="always")
def _end_slot(prims: np.ndarray, di: int, si: int, x: float, y: float, yaw: float, cos_yaw: float,
              sin_yaw: float, d: int, res: float, nrows: int, ncols: int, hbins: int,
              tile_dir: np.ndarray, layout: np.ndarray) -> int:
    """The state-table slot of primitive ``(di, si)``'s closed-form end (paper eq. 6) from
    the pose ``(x, y, yaw)`` (m, rad), for a key without velocity; -1 when the end is off the
    map or its page was never touched (so the key is empty)."""
    ex = prims[T_END_X, di, si]
    ey = prims[T_END_Y, di, si]
    xq = x + cos_yaw * ex - sin_yaw * ey
    yq = y + sin_yaw * ex + cos_yaw * ey
    if not (0.0 <= xq < ncols * res and 0.0 <= yq < nrows * res):
        return -1
    iq, jq, localq = key_parts(xq, yq, yaw + prims[T_END_YAW, di, si], 0.0, d, res, hbins, 0.0)
    return find_slot(tile_dir, layout, iq, jq, localq)


@njit(cache=True, inline="always")
def _prefetch_slots(pool: np.ndarray, prims: np.ndarray, di: int, x: float, y: float,
                    yaw: float, cos_yaw: float, sin_yaw: float, d: int, v: float, res: float,
                    nrows: int, ncols: int, hbins: int, tile_dir: np.ndarray, layout: np.ndarray
                    ) -> None:
    """Ask for the state-table slots of direction ``di``'s children from the pose ``(x, y,
    yaw)`` at speed ``v`` (m/s; children that brake first start elsewhere and are left out),
    so that their misses overlap with each other and with the work before they are read.

    Hints only (:mod:`.prefetch`): the children are still checked against the table as it is
    when each is reached, after its siblings' insertions."""
    for si in range(prims.shape[2]):
        if v <= prims[T_VCAP, di, si]:
            prefetch(pool, _end_slot(prims, di, si, x, y, yaw, cos_yaw, sin_yaw, d, res, nrows,
                                     ncols, hbins, tile_dir, layout))


@njit(cache=True, inline="always")
def _prefetch_open(nodes: np.ndarray, pool: np.ndarray, prims: np.ndarray, di: int, x: float,
                   y: float, yaw: float, cos_yaw: float, sin_yaw: float, d: int, v: float,
                   res: float, nrows: int, ncols: int, hbins: int, tile_dir: np.ndarray,
                   layout: np.ndarray) -> None:
    """Ask for the open nodes that hold the slots :func:`_prefetch_slots` asked for (their
    ``g`` decides whether a child is driven): one wait for the slots, not one per child."""
    for si in range(prims.shape[2]):
        if v <= prims[T_VCAP, di, si]:
            slot = _end_slot(prims, di, si, x, y, yaw, cos_yaw, sin_yaw, d, res, nrows, ncols,
                             hbins, tile_dir, layout)
            if slot >= 0 and pool[slot] >= 0:
                prefetch(nodes, pool[slot])


H_ARC = 0  # hull_table's first index: a primitive's substep, or a braking substep
H_BRAKE = 1


@njit(cache=True)
def hull_table(p: np.ndarray, steering_rad: np.ndarray, arc_m: float, substep_m: float
               ) -> np.ndarray:
    """``hulls[H_ARC | H_BRAKE, direction, steering]``: the body's sweep hull
    (:func:`ompl_terrain.vehicle.footprint.sweep_hull`) over one substep of every primitive
    and of every braking along a primitive's arc, so that the kernel allocates none."""
    n_steer = steering_rad.shape[0]
    n_sub = max(1, int(math.ceil(arc_m / substep_m - 1e-9)))
    hulls = np.zeros((2, 2, n_steer, fp.HULL_ROWS, 2))
    for si in range(n_steer):
        kappa = curvature_per_m(p[P_WHEELBASE], p[P_REAR_TO_CG], steering_rad[si])
        for di in range(2):
            d = 1.0 if di == 0 else -1.0
            arc_hull = fp.sweep_hull(p, kappa, arc_m / n_sub * d)
            brake_hull = fp.sweep_hull(p, kappa, substep_m * d)
            # Element by element: a sliced assignment would compile numba's shape-mismatch
            # error formatting (seconds of the cold compile) for shapes that always match.
            for r in range(fp.HULL_ROWS):
                for c in range(2):
                    hulls[H_ARC, di, si, r, c] = arc_hull[r, c]
                    hulls[H_BRAKE, di, si, r, c] = brake_hull[r, c]
    return hulls


@njit(cache=True, _nrt=False, error_model="numpy")
def search_batch(
    elevation_m: np.ndarray,
    obstacle: np.ndarray,
    valid: np.ndarray,
    clearance: np.ndarray,
    grad_bound: np.ndarray,
    substep_bound: np.ndarray,
    res: float,
    p: np.ndarray,
    cfg: np.ndarray,
    prims: np.ndarray,
    hulls: np.ndarray,
    grid_h: np.ndarray,
    nodes: np.ndarray,
    heap: np.ndarray,
    tile_dir: np.ndarray,
    pool: np.ndarray,
    layout: np.ndarray,
    counters: np.ndarray,
    scratch_f32: np.ndarray,
    scratch_u32: np.ndarray,
    max_expansions: int,
) -> int:
    """Expand up to ``max_expansions`` nodes; returns a ``BATCH_*`` outcome.

    ``BATCH_NEED_ROOM`` is returned *before* popping when the node arrays, the heap or the
    state table's page pool could not take one more expansion's children; the caller grows them
    and calls again. On ``BATCH_GOAL`` the goal node is ``counters[K_GOAL_NODE]``.

    ``grad_bound[i, j]`` bounds the terrain gradient within reach of a primitive from cell
    ``(i, j)`` (:func:`ompl_terrain.planners.envelope_grid.gradient_bound_grid`): the paper
    mode skips the envelope's wheels where it proves they cannot matter, and
    ``substep_bound`` (:func:`ompl_terrain.planners.envelope_grid.substep_bound_grid`) the
    wheels of each substep that its bound proves within the tilt and step limits. ``prims`` is
    :func:`primitive_table`, ``hulls`` :func:`hull_table`. ``clearance`` is the map's
    clearance grid (:meth:`TerrainMap.clearance_m`) for the shortcuts that skip cell and body
    checks that cannot fail, or an empty array to check everything; ``scratch_u32`` a
    ``uint32`` view of the one-element ``float32`` array ``scratch_f32`` (for
    :func:`.open_set.pack`). Compiled without numba's reference counting
    (``_nrt=False``): the kernel allocates nothing, and the incref/decref pairs numba leaves
    around inlined helpers that take arrays were 30 % of its time.
    """
    nrows, ncols = elevation_m.shape
    n_steer = prims.shape[2]
    n_dirs = 2 if cfg[C_ALLOW_REVERSE] > 0.0 else 1
    max_children = n_steer * n_dirs
    arc = cfg[C_ARC_M]
    substep = cfg[C_SUBSTEP_M]
    mode = int(cfg[C_MODE])
    hbins = int(cfg[C_HEADING_BINS])
    vbin = cfg[C_VBIN_M_S]
    weight = cfg[C_WEIGHT]
    min_speed = cfg[C_MIN_SPEED_M_S]
    n_sub = max(1, int(math.ceil(arc / substep - 1e-9)))
    # Without a velocity bin the key depends on the pose alone: a child landing on a closed
    # key, or on an open node it cannot beat, is dropped before its collision check and
    # dynamics are computed. Its pose comes from the primitive's closed-form end (paper eq. 6)
    # rather than the stepped one, which agree to rounding: a child within rounding of a cell
    # or heading-bin edge may be judged by its neighbouring key (adding the open-node check
    # changed no expansion on the bundled quarry: 4,070,791 before and after).
    key_before_dynamics = vbin <= 0.0
    # A primitive stays within its arc of its start, and the body within its hull's radius
    # of the reference point, so from a cell whose clearance exceeds this no substep can meet
    # a blocked cell and the per-substep checks are skipped (the results are the same,
    # checked or not).
    body_reach = 0.0
    for si in range(n_steer):
        for di in range(2):
            body_reach = max(body_reach, hulls[H_ARC, di, si, 0, 1])
    free_reach = arc + body_reach + math.sqrt(2.0) * res
    use_clearance = clearance.shape[0] > 0
    for _ in range(max_expansions):
        if counters[K_HEAP] == 0:
            return BATCH_EXHAUSTED
        if (counters[K_NODES] + max_children > nodes.shape[0]
                or counters[K_HEAP] + max_children > heap.shape[0]
                or (counters[K_PAGES] + max_children) * layout[L_PAGE_KEYS] > pool.shape[0]):
            return BATCH_NEED_ROOM
        top, counters[K_HEAP] = open_set.pop(heap, counters[K_HEAP])
        node = open_set.node_of(top)
        if counters[K_HEAP] > 0:
            # The next pop's node, unless a child beats it: its record is read an expansion
            # from now (a hint: no value changes).
            prefetch(nodes, open_set.node_of(heap[0]))
        if nodes[node].flag != 0:
            continue
        nodes[node].flag = FLAG_CLOSED
        x0 = nodes[node].x
        y0 = nodes[node].y
        yaw0 = nodes[node].yaw
        v0 = nodes[node].v
        d0 = int(nodes[node].dir)
        i0, j0, local0 = key_parts(x0, y0, yaw0, v0, d0, res, hbins, vbin)
        pool[find_slot(tile_dir, layout, i0, j0, local0)] = CLOSED
        if is_goal(cfg, x0, y0, yaw0):
            counters[K_GOAL_NODE] = node
            return BATCH_GOAL
        counters[K_EXPANDED] += 1
        counters[K_LAST_EXPANDED] = node
        g0 = nodes[node].g
        is_start = nodes[node].parent < 0
        # A direction change from motion first brakes to rest along the current arc; the
        # stop is the same for every child of the other direction, so compute it once.
        cos0 = math.cos(yaw0)
        sin0 = math.sin(yaw0)
        if key_before_dynamics:
            # The state-table slots of the children in the node's direction, read after the
            # brakings below (hints only, see _prefetch_slots).
            _prefetch_slots(pool, prims, 0 if d0 > 0 else 1, x0, y0, yaw0, cos0, sin0, d0, v0,
                            res, nrows, ncols, hbins, tile_dir, layout)
        stop_status = OK
        xs, ys, yaws, t_stop = x0, y0, yaw0, 0.0
        # Children on arcs whose side-force cap is below the speed first brake to it along
        # the current arc (two caps at most: the steering set is symmetric).
        brake_v0 = -1.0
        brake_v1 = -1.0
        bst = bst0 = bst1 = OK
        xb0 = yb0 = yawb0 = tb0 = xb1 = yb1 = yawb1 = tb1 = 0.0
        dis0 = 0 if d0 > 0 else 1
        s_par = nodes[node].steer
        if v0 > 0.0 and per_substep_forces(p):
            # The brakings to those caps are prefixes of the stop: one pass gives them all,
            # bit for bit as separate calls (vehicle.brake_targets).
            cap_hi, cap_lo = _caps_below(prims, dis0, v0)
            stop_target = 0.0 if n_dirs == 2 else -1.0
            if cap_hi < 0.0:
                tg0, tg1, tg2 = stop_target, -1.0, -1.0
            elif cap_lo < 0.0:
                tg0, tg1, tg2 = cap_hi, stop_target, -1.0
            else:
                tg0, tg1, tg2 = cap_hi, cap_lo, stop_target
            if tg0 >= 0.0:
                r0, r1, r2 = simulate_brake_targets(
                    elevation_m, obstacle, valid, res, p, x0, y0, yaw0, cos0, sin0, v0,
                    np.int64(d0), prims[T_KAPPA, dis0, s_par], substep * d0,
                    prims[T_STOP_STEP_C, dis0, s_par], prims[T_STOP_STEP_S, dis0, s_par],
                    prims[T_STOP_HALF_C, dis0, s_par], prims[T_STOP_HALF_S, dis0, s_par],
                    hulls[H_BRAKE, dis0, s_par], clearance, tg0, tg1, tg2)
                stop = r0
                if cap_hi >= 0.0:
                    brake_v0 = cap_hi
                    bst0, xb0, yb0, yawb0, tb0 = r0
                    stop = r1
                if cap_lo >= 0.0:
                    brake_v1 = cap_lo
                    bst1, xb1, yb1, yawb1, tb1 = r1
                    stop = r2
                if n_dirs == 2:
                    stop_status, xs, ys, yaws, t_stop = stop
        elif n_dirs == 2 and v0 > 0.0:
            dis = 0 if d0 > 0 else 1
            s0 = nodes[node].steer
            stop_status, xs, ys, yaws, t_stop = simulate_stop_stepped(
                elevation_m, obstacle, valid, res, p, x0, y0, yaw0, cos0, sin0, v0, np.int64(d0),
                prims[T_KAPPA, dis, s0], substep * d0, prims[T_STOP_HALF_C, dis, s0],
                prims[T_STOP_HALF_S, dis, s0], prims[T_STOP_STEP_C, dis, s0],
                prims[T_STOP_STEP_S, dis, s0], hulls[H_BRAKE, dis, s0], clearance)
        # The heading where the other direction's children start: after the stop, or here.
        cos_s, sin_s = cos0, sin0
        if n_dirs == 2 and v0 > 0.0 and stop_status == OK:
            cos_s = math.cos(yaws)
            sin_s = math.sin(yaws)
        if key_before_dynamics:
            _prefetch_open(nodes, pool, prims, dis0, x0, y0, yaw0, cos0, sin0, d0, v0, res,
                           nrows, ncols, hbins, tile_dir, layout)
            if n_dirs == 2 and stop_status == OK:
                _prefetch_slots(pool, prims, 1 - dis0, xs, ys, yaws, cos_s, sin_s, -d0, 0.0,
                                res, nrows, ncols, hbins, tile_dir, layout)
        for di in range(n_dirs):
            d = 1 if di == 0 else -1
            reversing_dir = d != d0 and not is_start
            if d != d0 and v0 > 0.0:
                if stop_status != OK:
                    for _s in range(n_steer):
                        counters[K_GENERATED] += 1
                        _count_prune(counters, stop_status)
                    continue
                xa, ya, yawa, va, ta = xs, ys, yaws, 0.0, t_stop
                cos_a = cos_s
                sin_a = sin_s
            else:
                xa, ya, yawa, va, ta = x0, y0, yaw0, v0, 0.0
                cos_a = cos0
                sin_a = sin0
            sigma = arc / n_sub * d
            check_cells = not use_clearance or \
                clearance[int(ya / res), int(xa / res)] <= free_reach
            bound_a = grad_bound[int(ya / res), int(xa / res)]
            # A lower bound on any child's edge time this way: the same formula as dt below,
            # with the primitive at the speed cap all along (its slope length >= arc).
            lb = ta + arc / (p[P_VMAX] if d > 0 else p[P_VREV_MAX])
            if d < 0:
                lb *= cfg[C_REVERSE_MULTIPLIER]
            if reversing_dir:
                lb += cfg[C_DIR_CHANGE_PENALTY_S]
            if key_before_dynamics and di != dis0:
                _prefetch_open(nodes, pool, prims, di, xa, ya, yawa, cos_a, sin_a, d, va, res,
                               nrows, ncols, hbins, tile_dir, layout)
            for si in range(n_steer):
                counters[K_GENERATED] += 1
                xc, yc, yawc, vc, tc = xa, ya, yawa, va, 0.0
                cos_c, sin_c = cos_a, sin_a
                cap = prims[T_VCAP, di, si]
                if va > cap:
                    if cap == brake_v0:
                        bst, xc, yc, yawc, tc = bst0, xb0, yb0, yawb0, tb0
                    elif cap == brake_v1:
                        bst, xc, yc, yawc, tc = bst1, xb1, yb1, yawb1, tb1
                    else:
                        bst, xc, yc, yawc, tc = simulate_brake_stepped(
                            elevation_m, obstacle, valid, res, p, xa, ya, yawa, cos_a, sin_a,
                            va, d, prims[T_KAPPA, dis0, s_par], substep * d,
                            prims[T_STOP_STEP_C, dis0, s_par], prims[T_STOP_STEP_S, dis0, s_par],
                            prims[T_STOP_HALF_C, dis0, s_par], prims[T_STOP_HALF_S, dis0, s_par],
                            cap, hulls[H_BRAKE, dis0, s_par], clearance)
                        if brake_v0 < 0.0:
                            brake_v0 = cap
                            bst0, xb0, yb0, yawb0, tb0 = bst, xc, yc, yawc, tc
                        else:
                            brake_v1 = cap
                            bst1, xb1, yb1, yawb1, tb1 = bst, xc, yc, yawc, tc
                    if bst != OK:
                        _count_prune(counters, bst)
                        continue
                    counters[K_PRE_BRAKES] += 1
                    vc = cap
                    cos_c = math.cos(yawc)
                    sin_c = math.sin(yawc)
                    # The arc starts where the braking ended: its shortcuts are judged there.
                    ic, jc = int(yc / res), int(xc / res)
                    check_cells_c = not use_clearance or clearance[ic, jc] <= free_reach
                    bound_c = grad_bound[ic, jc]
                else:
                    check_cells_c = check_cells
                    bound_c = bound_a
                if key_before_dynamics:
                    slot = _end_slot(prims, di, si, xc, yc, yawc, cos_c, sin_c, d, res, nrows,
                                     ncols, hbins, tile_dir, layout)
                    if slot >= 0:
                        other = pool[slot]
                        if other == CLOSED:
                            counters[K_PRUNE_CLOSED] += 1
                            continue
                        # The open node there is at least as fast as this child could
                        # be (no primitive beats arc / v_cap): drop it undriven.
                        if other != EMPTY and nodes[other].g <= g0 + lb:
                            counters[K_PRUNE_WORSE] += 1
                            continue
                st, x1, y1, yaw1, v1, t1, _capped = simulate_arc_stepped(
                    elevation_m, obstacle, valid, res, p, xc, yc, yawc, cos_c, sin_c, vc, d,
                    prims[T_KAPPA, di, si], n_sub, sigma, prims[T_STEP_C, di, si],
                    prims[T_STEP_S, di, si], prims[T_HALF_C, di, si], prims[T_HALF_S, di, si],
                    mode, check_cells_c, hulls[H_ARC, di, si], clearance, substep_bound,
                    bound_c)  # (float32 as the grid holds it; numba's float() keeps float32)
                if st != OK:
                    _count_prune(counters, st)
                    continue
                if v1 < min_speed:
                    # Crawling over a crest: too close to a stall for the plan to be trusted.
                    counters[K_PRUNE_STALL] += 1
                    continue
                dt = ta + tc + t1
                if d < 0:
                    dt *= cfg[C_REVERSE_MULTIPLIER]
                if reversing_dir:
                    dt += cfg[C_DIR_CHANGE_PENALTY_S]
                g1 = g0 + dt
                h = heuristic_s(elevation_m, res, cfg, grid_h, x1, y1, v1)
                if h == math.inf:
                    # The admissible grid proves the goal unreachable from here.
                    counters[K_PRUNE_UNREACHABLE] += 1
                    continue
                i1, j1, local1 = key_parts(x1, y1, yaw1, v1, d, res, hbins, vbin)
                slot, counters[K_PAGES] = claim_slot(tile_dir, layout, counters[K_PAGES], i1,
                                                     j1, local1)
                other = pool[slot]
                if other == CLOSED:
                    counters[K_PRUNE_CLOSED] += 1
                    continue
                if other != EMPTY:
                    if nodes[other].g <= g1:
                        counters[K_PRUNE_WORSE] += 1
                        continue
                    nodes[other].flag = FLAG_SUPERSEDED
                    counters[K_REPLACED] += 1
                child = counters[K_NODES]
                counters[K_NODES] += 1
                nodes[child].x = x1
                nodes[child].y = y1
                nodes[child].yaw = yaw1
                nodes[child].v = v1
                nodes[child].g = g1
                nodes[child].parent = node
                nodes[child].dir = d
                nodes[child].steer = si
                nodes[child].flag = 0
                pool[slot] = child
                counters[K_HEAP] = open_set.push(
                    heap, counters[K_HEAP],
                    open_set.pack(g1 + weight * h, child, scratch_f32, scratch_u32))
                if counters[K_HEAP] > counters[K_HEAP_PEAK]:
                    counters[K_HEAP_PEAK] = counters[K_HEAP]
    return BATCH_CONTINUE
