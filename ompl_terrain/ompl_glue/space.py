"""The OMPL pieces of the terrain problem: spaces, propagator, validity checker, goal, objective.

Everything here is built by :class:`ompl_terrain.ompl_glue.problem.TerrainProblem`; users
rarely need it directly. All coordinates are **local metres** from the map's lower-left corner.

State: compound of ``ob.SE2StateSpace`` (x, y, ψ) and ``ob.RealVectorStateSpace(1)`` (signed
longitudinal speed v, m/s, negative when reversing). Control: ``oc.RealVectorControlSpace`` of
(steering δ in rad, torque command u in [-1, 1]).

Notes on the OMPL 2.0.1 wheel (nanobind) that shaped this module:

* callbacks must return Python ``bool``/``float``: a ``numpy.bool_`` from a validity checker
  makes ``solve`` raise ``std::bad_cast``;
* ``setCostToGoHeuristic`` rejects Python callables, so the cost-to-go heuristic is the
  overridden ``motionCostHeuristic`` plus the plain method :meth:`TravelTimeObjective.heuristic_s`;
* ``PathControl.cost()`` only works for geometric paths: use
  :meth:`TravelTimeObjective.path_time_s` (sum of the control durations).
"""

from __future__ import annotations

import math

import numpy as np
import ompl.base as ob
import ompl.control as oc
import ompl.util as ou

from ompl_terrain.terrain import queries
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle import footprint
from ompl_terrain.vehicle.kinematics import wrap_angle
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.propagate import motion_failed, propagate
from ompl_terrain.vehicle.status import INVALID_CELL, OBSTACLE, OFF_MAP, OK

#: Weight of the speed component in the compound state distance: 1 m/s counts like 0.2 m.
SPEED_DISTANCE_WEIGHT = 0.2

# OMPL is quiet by default (warnings and errors only); switch with
# ompl_terrain.ompl_glue.runtime.set_ompl_log_level.
ou.setLogLevel(ou.LOG_WARN)


def state_values(state) -> tuple[float, float, float, float]:
    """``(x, y, ψ, v)`` of a compound terrain state, as Python floats (copied out at once)."""
    se2 = state[0]
    return float(se2.getX()), float(se2.getY()), float(se2.getYaw()), float(state[1][0])


def set_state(state, x: float, y: float, yaw: float, v: float) -> None:
    """Write ``(x, y, ψ, v)`` into a compound terrain state."""
    se2 = state[0]
    se2.setX(float(x))
    se2.setY(float(y))
    se2.setYaw(float(yaw))
    state[1][0] = float(v)


def default_projection_cell_m(terrain: TerrainMap) -> float:
    """Projection cell width (m): 1/80 of the map's larger extent, at least 2 cells and 2 m.

    2.5 m on a 200 m map, where KPIECE1 and EST did best in our trials (10 m cells, OMPL's
    default of extent / 20, made KPIECE1 miss a 30 s budget on an open field).
    """
    return max(2.0, 2.0 * terrain.resolution_m, max(terrain.width_m, terrain.height_m) / 80.0)


def build_state_space(terrain: TerrainMap, vehicle: VehicleParams,
                      projection_cell_m: float | None = None) -> ob.CompoundStateSpace:
    """SE(2) over the map's extent × signed speed in ``[-v_reverse_max, v_max]``.

    The default projection is (x, y), so KPIECE1, EST (and PDST) run: a
    ``SubspaceProjectionEvaluator(space, 0, ·)`` over a ``SubspaceProjectionEvaluator(se2, 0,
    ·)`` over a ``RealVectorIdentityProjectionEvaluator`` of SE(2)'s R² part, because only
    the innermost projection keeps cell sizes the wheel lets us set. Cells are square,
    ``projection_cell_m`` wide (default :func:`default_projection_cell_m`).
    """
    se2 = ob.SE2StateSpace()
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, 0.0)
    bounds.setHigh(0, terrain.width_m)
    bounds.setLow(1, 0.0)
    bounds.setHigh(1, terrain.height_m)
    se2.setBounds(bounds)
    speed = ob.RealVectorStateSpace(1)
    vb = ob.RealVectorBounds(1)
    vb.setLow(0, -vehicle.max_reverse_speed_m_s)
    vb.setHigh(0, vehicle.max_speed_m_s)
    speed.setBounds(vb)
    space = ob.CompoundStateSpace()
    space.addSubspace(se2, 1.0)
    space.addSubspace(speed, SPEED_DISTANCE_WEIGHT)
    cell = default_projection_cell_m(terrain) if projection_cell_m is None \
        else float(projection_cell_m)
    xy = ob.RealVectorIdentityProjectionEvaluator(se2.getSubspace(0), [cell, cell])
    se2_xy = ob.SubspaceProjectionEvaluator(se2, 0, xy)
    se2_xy.setup()  # copies the cell sizes up; the outer projection copies them from here
    space.registerDefaultProjection(ob.SubspaceProjectionEvaluator(space, 0, se2_xy))
    return space


def build_control_space(space: ob.StateSpace, vehicle: VehicleParams) -> oc.RealVectorControlSpace:
    """(δ in [-δ_max, δ_max] rad, u in [-1, 1])."""
    cspace = oc.RealVectorControlSpace(space, 2)
    cb = ob.RealVectorBounds(2)
    cb.setLow(0, -vehicle.max_steering_rad)
    cb.setHigh(0, vehicle.max_steering_rad)
    cb.setLow(1, -1.0)
    cb.setHigh(1, 1.0)
    cspace.setBounds(cb)
    return cspace


# Failures the validity checker sees at the pose the propagator leaves.
_FAILS_AT_POSE = (OBSTACLE, OFF_MAP, INVALID_CELL)


class TerrainPropagator:
    """OMPL ``StatePropagatorFn``: the vehicle's time-domain motion over the terrain.

    Calls :func:`ompl_terrain.vehicle.propagate.propagate` (the compiled kernel shared with the
    search and re-simulation) with ``dt_max = duration`` so one OMPL propagation step is one
    kernel step, exactly what :func:`~ompl_terrain.vehicle.propagate.simulate_controls` redoes
    when re-simulating a path. On an obstacle, invalid cell or the map edge met by the
    reference point the result is left at the offending pose, so OMPL's per-step validity
    check rejects it. A stall under a drive command, a limit of the vehicle envelope (runaway,
    side force, tip-over, step), or a body that sweeps a blocked cell on its way (which the
    pose at the end may not show), writes NaN into the state, which the validity checker
    rejects too: re-simulation counts each as a failure.
    """

    def __init__(self, terrain: TerrainMap, params: np.ndarray) -> None:
        self._elev, self._obst, self._valid, self._res = terrain.grids()
        self._p = params
        self._body = footprint.has_footprint(params)
        self.calls = 0

    def warm_up(self, x: float, y: float, yaw: float) -> None:
        """Compile the kernels this propagator calls (numba compiles on the first call, seconds
        in a cold process) with one short step from ``(x, y, yaw)`` at rest; OMPL then does
        not count the compilation into a planner's solve time. Not counted in ``calls``."""
        st, _, _, _, _ = propagate(self._elev, self._obst, self._valid, self._res,
                                            self._p, float(x), float(y), float(yaw), 0.0, 0.0,
                                            1.0, 0.01)
        motion_failed(st, 1.0, 0.0)

    def __call__(self, start, control, duration, result) -> None:
        self.calls += 1
        s0 = start[0]
        x, y, yaw, v = s0.getX(), s0.getY(), s0.getYaw(), start[1][0]
        steer, u = float(control[0]), float(control[1])
        duration = float(duration)
        if not duration > 0.0:
            set_state(result, x, y, yaw, v)
            return
        st, x1, y1, yaw1, v1 = propagate(
            self._elev, self._obst, self._valid, self._res, self._p,
            float(x), float(y), float(yaw), float(v), steer, u, duration)
        if motion_failed(st, u, float(v)) and (self._body or st not in _FAILS_AT_POSE):
            # A stall, or an envelope failure (runaway, side force, tip-over, step), leaves a
            # pose that looks fine to the validity checker: mark the state invalid.
            x1 = math.nan
        r0 = result[0]
        r0.setX(x1)
        r0.setY(y1)
        r0.setYaw(yaw1)
        result[1][0] = v1


class TerrainValidityChecker:
    """OMPL ``StateValidityCheckerFn``: inside the map, valid cell, no obstacle, slope limit,
    and with a footprint in ``params`` the body at the state's heading clear of all three
    (:func:`ompl_terrain.vehicle.footprint.pose_status`).

    ``max_slope_rad`` (None = no limit) bounds the steepest terrain slope at the pose. Returns
    a Python ``bool`` (a ``numpy.bool_`` would make the 2.0.1 wheel raise ``std::bad_cast``).
    """

    def __init__(self, terrain: TerrainMap, max_slope_rad: float | None = None,
                 params: np.ndarray | None = None) -> None:
        self._elev, self._obst, self._valid, self._res = terrain.grids()
        self.max_slope_rad = max_slope_rad
        self._p = params
        self._body = params is not None and footprint.has_footprint(params)
        self.calls = 0

    def check(self, x: float, y: float, yaw: float | None = None) -> bool:
        """Validity of a position, and of the body there at heading ``yaw`` (rad) when given
        (speed is not checked)."""
        if not (math.isfinite(x) and math.isfinite(y)):
            return False
        if not queries.is_free(self._obst, self._valid, self._res, x, y):
            return False
        if yaw is not None and self._body and footprint.pose_status(
                self._obst, self._valid, self._res, self._p, x, y, yaw) != OK:
            return False
        if self.max_slope_rad is not None and \
                queries.max_slope_rad(self._elev, self._res, x, y) > self.max_slope_rad:
            return False
        return True

    def warm_up(self, x: float, y: float) -> None:
        """Compile the kernels :meth:`check` calls (see :meth:`TerrainPropagator.warm_up`)."""
        queries.is_free(self._obst, self._valid, self._res, float(x), float(y))
        queries.max_slope_rad(self._elev, self._res, float(x), float(y))
        if self._body:
            footprint.pose_status(self._obst, self._valid, self._res, self._p, float(x),
                                  float(y), 0.0)

    def __call__(self, state) -> bool:
        self.calls += 1
        s0 = state[0]
        return bool(self.check(float(s0.getX()), float(s0.getY()), float(s0.getYaw())) and
                    math.isfinite(state[1][0]))


class TerrainGoal(ob.GoalSampleableRegion):
    """Disc of radius ``tolerance_m`` around ``(x, y)``, optionally with a heading tolerance.

    ``distanceGoal`` is the 2-D distance to the centre when the heading is acceptable;
    otherwise ``max(distance, tolerance) + r_min · (heading error − heading tolerance) + 1e-9``
    (``r_min`` the vehicle's minimum turning radius), so ``distanceGoal <= tolerance`` exactly
    when the state is in the goal region, and approximate solutions still rank sensibly. The
    final speed is free. Sampling (for goal-biased RRT/EST) draws positions uniformly in the
    disc, headings in the allowed interval and speeds in ``[0, v_max]``.
    """

    def __init__(self, si, x: float, y: float, yaw: float | None, tolerance_m: float,
                 heading_tolerance_rad: float | None, turning_radius_m: float,
                 v_max: float) -> None:
        super().__init__(si)
        self.x = float(x)
        self.y = float(y)
        self.yaw = None if yaw is None else float(yaw)
        self.tolerance_m = float(tolerance_m)
        self.heading_tolerance_rad = heading_tolerance_rad
        self._r_min = float(turning_radius_m)
        self._v_max = float(v_max)
        self.setThreshold(self.tolerance_m)
        self._rng = ou.RNG()

    def reset_rng(self) -> None:
        """A fresh OMPL RNG, drawn from the (just re-seeded) global seed generator."""
        self._rng = ou.RNG()

    def heading_error(self, yaw: float) -> float:
        """|ψ − ψ_goal| wrapped to [0, π]; 0 when the goal has no heading."""
        if self.yaw is None:
            return 0.0
        return abs(math.remainder(yaw - self.yaw, 2.0 * math.pi))

    def distance_xy_yaw(self, x: float, y: float, yaw: float) -> float:
        """The goal distance (see the class doc) of a pose."""
        d = math.hypot(x - self.x, y - self.y)
        if not math.isfinite(d):
            return math.inf
        if self.heading_tolerance_rad is None or self.yaw is None:
            return d
        excess = self.heading_error(yaw) - self.heading_tolerance_rad
        if excess <= 0.0:
            return d
        return max(d, self.tolerance_m) + self._r_min * excess + 1e-9

    def contains(self, x: float, y: float, yaw: float) -> bool:
        """Whether the pose lies in the goal region."""
        return self.distance_xy_yaw(x, y, yaw) <= self.tolerance_m

    def distanceGoal(self, state) -> float:
        s0 = state[0]
        return float(self.distance_xy_yaw(float(s0.getX()), float(s0.getY()),
                                          float(s0.getYaw())))

    def sampleGoal(self, state) -> None:
        r = self.tolerance_m * math.sqrt(self._rng.uniform01())
        a = self._rng.uniformReal(-math.pi, math.pi)
        if self.yaw is None or self.heading_tolerance_rad is None:
            yaw = self._rng.uniformReal(-math.pi, math.pi)
        else:
            h = min(self.heading_tolerance_rad, math.pi)
            yaw = float(wrap_angle(self.yaw + self._rng.uniformReal(-h, h)))
        set_state(state, self.x + r * math.cos(a), self.y + r * math.sin(a), yaw,
                  self._rng.uniformReal(0.0, self._v_max))

    def maxSampleCount(self) -> int:
        return 1 << 30


class TravelTimeObjective(ob.OptimizationObjective):
    """Travel time (s). Control cost is exact (``steps × step``); the heuristic is eq. 16.

    * ``controlCost(c, steps)`` = ``steps · propagation_step_s`` — the exact time of a control;
    * ``motionCost(s1, s2)`` = an estimate from the states alone (3-D distance over the mean
      speed, speeds floored at 5 % of v_max), for planners that only see states;
    * ``motionCostHeuristic(s1, s2)`` = 3-D distance / v_max (admissible, paper eq. 16);
    * ``stateCost`` = 0.

    The 2.0.1 wheel neither computes costs of control paths nor accepts a Python cost-to-go
    function, so use :meth:`path_time_s` and :meth:`heuristic_s` from Python.
    """

    def __init__(self, si, terrain: TerrainMap, vehicle: VehicleParams, step_s: float,
                 goal_xy: tuple[float, float]) -> None:
        super().__init__(si)
        self._elev, _, _, self._res = terrain.grids()
        self._v_max = float(vehicle.max_speed_m_s)
        self._v_floor = 0.05 * self._v_max
        self._step_s = float(step_s)
        self._gx, self._gy = float(goal_xy[0]), float(goal_xy[1])
        self._gz = float(queries.elevation_at(self._elev, self._res, self._gx, self._gy))

    def _dist3(self, x1: float, y1: float, x2: float, y2: float) -> float:
        z1 = queries.elevation_at(self._elev, self._res, x1, y1)
        z2 = queries.elevation_at(self._elev, self._res, x2, y2)
        return math.sqrt((x2 - x1) ** 2 + (y2 - y1) ** 2 + (z2 - z1) ** 2)

    def heuristic_s(self, x: float, y: float) -> float:
        """Eq. 16: 3-D straight-line distance to the goal centre over v_max (s)."""
        x, y = float(x), float(y)
        z = float(queries.elevation_at(self._elev, self._res, x, y))
        d = math.sqrt((self._gx - x) ** 2 + (self._gy - y) ** 2 + (self._gz - z) ** 2)
        return d / self._v_max

    def path_time_s(self, path: oc.PathControl) -> float:
        """Travel time of a control path: the sum of its control durations (s)."""
        return float(sum(float(d) for d in path.getControlDurations()))

    def stateCost(self, state):
        return ob.Cost(0.0)

    def motionCost(self, s1, s2):
        x1, y1, _, v1 = state_values(s1)
        x2, y2, _, v2 = state_values(s2)
        mean_speed = max(0.5 * (abs(v1) + abs(v2)), self._v_floor)
        return ob.Cost(self._dist3(x1, y1, x2, y2) / mean_speed)

    def controlCost(self, control, steps):
        return ob.Cost(float(steps) * self._step_s)

    def motionCostHeuristic(self, s1, s2):
        x1, y1, _, _ = state_values(s1)
        x2, y2, _, _ = state_values(s2)
        return ob.Cost(self._dist3(x1, y1, x2, y2) / self._v_max)
