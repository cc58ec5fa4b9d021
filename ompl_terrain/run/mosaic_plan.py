"""Plan across a mosaic larger than memory: a coarse route, then the fine search in windows.

Memory is bounded by the windows the route needs, not by the region:

1. **Coarse:** the mosaic's decimated view (:func:`~ompl_terrain.terrain.overview.
   decimated_view`, per-tile statistics cached on disk) and the fastest route on it
   (:func:`~ompl_terrain.planners.coarse_route.coarse_route`).
2. **Fine:** when the route's padded bounding box fits the byte budget and
   ``max_window_cells``, Hybrid-A* plans once over that window, read through the mosaic
   (on a map small enough that the box is the whole map, the route is the whole-map
   planner's). Otherwise the route is planned in legs (:mod:`ompl_terrain.planners.legs`),
   each over its own window, read when the leg starts and dropped when it ends: a leg
   starts at rest where the last one stopped, aims beyond its commit point, keeps its path
   up to the commit point and brakes to rest there along the arc it was driving (the
   Hybrid-A* starts from rest). The joins cost a stop each: a second or two of travel.
3. **Re-simulation:** every leg's committed controls and its stop are re-simulated from its
   start over its window (:func:`~ompl_terrain.run.resimulate.resimulate`, the check every
   reported path passes); the legs' rows, shifted to one frame, are the reported path.
   That is each leg's one re-simulation: its search's path, look-ahead included, comes from
   ``plan(..., replay=False)``, since only its commit is driven.

A leg's window that cannot fit the budget, even after shortening the leg, raises
:class:`MemoryBudgetError` naming the cells needed and the budget, before anything is read.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from ompl_terrain.errors import ProblemError
from ompl_terrain.ompl_glue.problem import TerrainProblem
from ompl_terrain.planners import legs
from ompl_terrain.planners.coarse_route import CoarseRoute, coarse_route
from ompl_terrain.run.leg_trajectory import LegTrajectory, join_trajectories
from ompl_terrain.run.plan import plan
from ompl_terrain.run.resimulate import Resimulation, resimulate
from ompl_terrain.run.result import PlanResult
from ompl_terrain.terrain.budget import BYTES_PER_CELL, CellBudgetError
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.terrain.mosaic import Mosaic, open_mosaic
from ompl_terrain.terrain.overview import DEFAULT_CELL_M, DecimatedView, decimated_view
from ompl_terrain.terrain.raster import load_geotiff
from ompl_terrain.terrain.tile_grids import TileGrids
from ompl_terrain.trajectory import build_trajectory
from ompl_terrain.vehicle.drive_time import time_to_drive
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.propagate import propagate_control, simulate_controls
from ompl_terrain.vehicle.status import OK

MosaicProgressFn = Callable[[str, float, str], None]
"""``progress(phase, share done in [0, 1], text)``, phase ``"view"``, ``"coarse"`` or
``"fine"``."""

MAX_COMMIT_TRIES = 40
"""Planner states around a leg's commit point tried for a stop a next leg can start from."""

VIEW_BYTES_PER_CELL = 40
"""Bytes per coarse cell of the decimated view and the coarse search (B)."""


class MemoryBudgetError(CellBudgetError):
    """A window the plan needs does not fit the memory budget (raised before reading it)."""


@dataclass(frozen=True)
class MosaicSettings:
    """How an out-of-core plan cuts its work (lengths in m)."""

    memory_limit_bytes: int
    """The byte budget of the windows and the coarse grid
    (:func:`~ompl_terrain.terrain.memory_limit.memory_limit_bytes`)."""
    max_window_cells: int = 25_000_000
    """Largest window planned in one piece (a 5 x 5 km map at 1 m: the whole-map planner's
    largest measured map); a longer route goes in legs even when its box would fit."""
    pad_m: float = 100.0
    """Margin of a window around its stretch of the route."""
    leg_m: float = 1200.0
    """Route length each leg commits. Measured on the 10 km mosaic corner to corner (fine
    phase CPU, travel time): 700 m 9.1 s, 3891 s; 1000 m 12.3 s, 3880 s; 1200 m 11.6 s,
    3864 s; 1500 m 12.9-16.5 s, 3857-3860 s; 2500 m 17.8 s, 3852 s: shorter legs read fewer
    cells and stop more often."""
    min_leg_m: float = 150.0
    """Shortest leg tried before a window that does not fit is an error."""
    lookahead_m: float = 300.0
    """Route length a leg plans beyond its commit point."""
    leg_goal_tolerance_m: float = 5.0
    """Radius of a leg's intermediate goal."""
    cell_m: float = DEFAULT_CELL_M
    """Cell of the decimated view (m)."""
    force_legs: bool = False
    """Plan in legs even when one window would do (tests, benchmarks)."""
    tile_grids: bool = True
    """Take each window's gradient bounds from the per-tile cache where ``prepare`` (or an
    earlier call of :func:`~ompl_terrain.terrain.tile_grids.TileGrids.compute`) stored
    them: the same arrays (:mod:`ompl_terrain.terrain.tile_grids`), without the filters."""


@dataclass
class LegRecord:
    """One leg of a plan in legs."""

    window: legs.Bounds
    cells: int
    status: str
    reason: str
    travel_time_s: float
    """Re-simulated time of the committed part and its stop (s)."""
    cpu_s: float
    """Process CPU of the leg: reading its window, planning, re-simulating (s)."""
    tiles: int


@dataclass
class MosaicPlan:
    """An out-of-core plan: the result, and what it took."""

    result: PlanResult
    """The plan's result; its path (``x``, ``y`` ...) in local metres of ``frame``."""
    frame: TerrainMap
    """The map whose local metres the result's path is in: the one window of a single
    window plan, else a map of the decimated view (coarse; for the outputs' figures)."""
    route: CoarseRoute | None
    single_window: bool
    window: legs.Bounds | None = None
    """The single window (m, CRS)."""
    legs: list[LegRecord] = field(default_factory=list)
    view_cpu_s: float = 0.0
    coarse_cpu_s: float = 0.0
    fine_cpu_s: float = 0.0
    tiles_read: int = 0
    """Distinct tiles the windows touched."""
    peak_window_cells: int = 0
    memory_limit_bytes: int = 0
    grid_tiles_assembled: int = 0
    """Cached tile cores copied into the windows' gradient bounds (0: none cached)."""


def view_map(view: DecimatedView, name: str = "mosaic") -> TerrainMap:
    """The decimated view as a (coarse) map: a frame for a plan in legs and its figures."""
    valid = np.isfinite(view.elevation_m)
    z = np.where(valid, view.elevation_m, np.nanmean(view.elevation_m) if valid.any() else 0.0)
    return TerrainMap(elevation_m=z.astype(np.float64), obstacle=np.nan_to_num(
        view.obstacle_share) > 0.5, valid=valid, resolution_m=view.cell_m,
        origin_x_m=view.origin_x_m, origin_y_m=view.origin_y_m, crs=view.crs, name=name)


def _check_budget(cells: int, settings: MosaicSettings, view_cells: int, what: str,
                  source: object) -> None:
    need = cells * BYTES_PER_CELL + view_cells * VIEW_BYTES_PER_CELL
    if need > settings.memory_limit_bytes:
        raise MemoryBudgetError(
            f"{source}: {what} needs {cells:,} cells of the fine map (about "
            f"{need / 2**20:,.0f} MB with the coarse grid), beyond the memory limit of "
            f"{settings.memory_limit_bytes / 2**20:,.0f} MB; use a coarser resolution "
            f"(resample the mosaic) or a bigger budget (--memory-limit MB)")


def _problem(terrain: TerrainMap, vehicle: VehicleParams, start: tuple[float, float, float],
             goal: tuple[float, float], goal_tolerance_m: float) -> TerrainProblem:
    """The problem over a window from map coordinates (m, CRS); a bad start or goal says
    where it is in map coordinates too (the problem speaks the window's local metres)."""
    ox, oy = terrain.origin_x_m, terrain.origin_y_m
    try:
        return TerrainProblem(terrain, vehicle, (start[0] - ox, start[1] - oy, start[2]),
                              (goal[0] - ox, goal[1] - oy), goal_tolerance_m=goal_tolerance_m)
    except ProblemError as exc:
        raise ProblemError(f"{exc} (local metres of the window from ({ox:.2f}, {oy:.2f}): "
                           f"in map coordinates the start is ({start[0]:.2f}, "
                           f"{start[1]:.2f}), the goal ({goal[0]:.2f}, {goal[1]:.2f}))") \
            from exc


def _free_goal(terrain: TerrainMap, x: float, y: float) -> tuple[float, float]:
    """``(x, y)`` (local m), or the centre of the nearest valid, obstacle-free cell."""
    i, j = terrain.cell_of_local(x, y)
    rows, cols = terrain.shape
    i, j = min(max(i, 0), rows - 1), min(max(j, 0), cols - 1)
    free = terrain.valid & ~terrain.obstacle
    if free[i, j]:
        return x, y
    _d, (ii, jj) = ndimage.distance_transform_edt(~free, return_indices=True)
    return terrain.cell_centre_local(int(ii[i, j]), int(jj[i, j]))


class _Legs:
    """The leg-by-leg fine phase (state shared by its steps)."""

    def __init__(self, mosaic: Mosaic, dsm: Mosaic | None, route: CoarseRoute,
                 vehicle: VehicleParams, settings: MosaicSettings, view_cells: int,
                 plan_options: dict[str, Any], goal_tolerance_m: float,
                 load_options: Mapping[str, float],
                 progress: MosaicProgressFn | None, grids: TileGrids | None,
                 smooth: bool = False) -> None:
        self.mosaic, self.dsm, self.route, self.vehicle = mosaic, dsm, route, vehicle
        self.grids, self.smooth = grids, smooth
        self.trajectories: list[LegTrajectory] = []
        self.trajectory_error = ""
        self.settings, self.view_cells = settings, view_cells
        self.plan_options, self.goal_tolerance_m = plan_options, goal_tolerance_m
        self.load_options, self.progress = load_options, progress
        self.s_m = route.arc_lengths()
        self.records: list[LegRecord] = []
        self.rows: list[np.ndarray] = []       # dense rows per leg, world x/y, plan time
        self.controls: list[np.ndarray] = []
        self.durations: list[np.ndarray] = []
        self.states: list[np.ndarray] = []     # boundary states per leg, world x/y
        self.margins: list[np.ndarray] = []
        self.clearance: list[np.ndarray] = []
        self.extremes: list[dict[str, Any]] = []
        self.tiles: set[str] = set()
        self.peak_cells = 0
        self.expanded = 0

    def leg(self, start: tuple[float, float, float], from_m: float) -> legs.LegPlan:
        """The next leg's plan, shortened until its window fits the budget."""
        s, mosaic = self.settings, self.mosaic
        commit_m = s.leg_m
        while True:
            lp = legs.leg_plan(self.route.xy, self.s_m, start[:2], from_m, commit_m,
                               s.lookahead_m, s.pad_m, mosaic.bounds, mosaic.resolution_m)
            cells = legs.window_cells(lp.window, mosaic.resolution_m)
            need = cells * BYTES_PER_CELL + self.view_cells * VIEW_BYTES_PER_CELL
            if need <= s.memory_limit_bytes or commit_m <= s.min_leg_m:
                _check_budget(cells, s, self.view_cells,
                              f"a leg of {commit_m:.0f} m of the route", mosaic.source)
                return lp
            commit_m = max(commit_m / 2.0, s.min_leg_m)

    def run(self, start: tuple[float, float, float], goal_xy: tuple[float, float]
            ) -> tuple[str, str]:
        """Plan every leg; ``(status, reason)`` of the whole."""
        state, from_m, total = start, 0.0, float(self.s_m[-1])
        for k in range(10_000):
            cpu0 = time.process_time()
            lp = self.leg(state, from_m)
            status, reason, state, from_m = self._one(k, lp, state, goal_xy)
            if status != "exact" or lp.last:
                return status, reason
            if self.progress is not None:
                self.progress("fine", min(from_m / total, 1.0),
                              f"leg {k + 1} done ({time.process_time() - cpu0:.1f} s CPU), "
                              f"{from_m / 1000:.1f} of {total / 1000:.1f} km")
        return "none", "too many legs"  # pragma: no cover

    def _one(self, k: int, lp: legs.LegPlan, state: tuple[float, float, float],
             goal_xy: tuple[float, float]
             ) -> tuple[str, str, tuple[float, float, float], float]:
        cpu0 = time.process_time()
        m = self.mosaic
        terrain = load_geotiff(m, self.dsm, window=lp.window,
                               max_cells=max(legs.window_cells(lp.window, m.resolution_m), 4),
                               **self.load_options)
        if self.grids is not None:
            terrain = dataclasses.replace(terrain, gradient_source=self.grids.source)
        cells = terrain.shape[0] * terrain.shape[1]
        self.peak_cells = max(self.peak_cells, cells)
        touched = m.tiles_in(lp.window)
        self.tiles.update(str(t.path) for t in touched)
        ox, oy = terrain.origin_x_m, terrain.origin_y_m
        # (a leg's own goal is a point of the coarse route: moved off an obstacle)
        gx, gy = goal_xy if lp.last else \
            _free_goal(terrain, lp.goal_xy[0] - ox, lp.goal_xy[1] - oy)
        if not lp.last:
            gx, gy = gx + ox, gy + oy
        tol = self.goal_tolerance_m if lp.last else self.settings.leg_goal_tolerance_m

        def record(status: str, reason: str, travel_s: float = 0.0) -> None:
            self.records.append(LegRecord(lp.window, cells, status, reason, travel_s,
                                          time.process_time() - cpu0, len(touched)))

        try:
            problem = _problem(terrain, self.vehicle, state, (gx, gy), tol)
        except ProblemError as exc:
            if k == 0:  # (the user's start: bad input, not a leg that finds no path)
                raise
            record("none", str(exc))
            return "none", f"leg {k + 1}: {exc}", state, lp.from_m
        # (not re-simulated there: the commit and its stop are, below, and only they are
        # reported; the look-ahead beyond the commit is never driven)
        result = plan(problem, "hybrid_astar", smooth=False, replay=False, **self.plan_options)
        self.expanded += int(result.expanded_nodes or 0)
        if result.status != "unreplayed":
            record(result.status, result.reason)
            return result.status, f"leg {k + 1}: {result.reason}", state, lp.from_m
        controls, durations = result.controls, result.durations
        if not lp.last:
            controls, durations = self._commit(problem, lp, controls, durations,
                                               result.states, ox, oy)
            if controls is None:
                record("none", "no stop")
                return "none", f"leg {k + 1}: the path cannot brake to rest near its " \
                               "commit point", state, lp.from_m
        res = resimulate(problem, controls, durations, replay_step_s=math.inf)
        reached = res.reaches_goal if lp.last else res.ok
        if not reached:
            why = res.reason or "re-simulation misses the goal"
            record("invalid", why)
            return "invalid", f"leg {k + 1}: {why}", state, lp.from_m
        self._keep(res, controls, durations, ox, oy)
        if self.smooth:
            self._trajectory(problem, terrain, res, lp.last, state, ox, oy)
        end = res.boundary_states[-1]
        nxt = (float(end[0]) + ox, float(end[1]) + oy, float(end[2]))
        record("exact", "", res.travel_time_s)
        at = legs.project(self.route.xy, self.s_m, np.array([nxt[:2]]), lp.commit_m,
                          self.settings.leg_m)[0]
        return "exact", "", nxt, max(float(at), lp.from_m + self.settings.min_leg_m / 2)

    def _trajectory(self, problem: TerrainProblem, terrain: TerrainMap, res: Resimulation,
                    last: bool, state: tuple[float, float, float], ox: float,
                    oy: float) -> None:
        """The leg's trajectory over its window (:mod:`ompl_terrain.run.leg_trajectory`),
        from rest to its end: the goal for the last leg, else its stop at the commit
        point (a goal of the leg's own tolerance around it)."""
        if not last:
            end = res.boundary_states[-1]
            try:
                problem = _problem(terrain, self.vehicle, state,
                                   (float(end[0]) + ox, float(end[1]) + oy),
                                   self.settings.leg_goal_tolerance_m)
            except ProblemError as exc:  # (then the plan's trajectory is not assessed)
                self.trajectory_error = f"leg {len(self.records) + 1}: {exc}"
                return
        d = res.dense
        self.trajectories.append(LegTrajectory(
            build_trajectory(problem, d[:, 1], d[:, 2], d[:, 4], d[:, 5], d[:, 6]), ox, oy))

    def _commit(self, problem: TerrainProblem, lp: legs.LegPlan, controls: np.ndarray,
                durations: np.ndarray, states: np.ndarray, ox: float, oy: float
                ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """The controls up to a planner state near the first one past the commit point,
        and a stop (full brakes along the last arc to rest) that ends where the next leg
        can start: on a free cell no steeper than the start may be. The states around the
        first past the commit point are tried in turn, nearest first."""
        world = states[:, :2] + np.array([ox, oy])
        along = legs.project(self.route.xy, self.s_m, world, lp.commit_m,
                             self.settings.leg_m + self.settings.lookahead_m)
        past = np.flatnonzero(along >= lp.commit_m)
        first = int(past[0]) if past.size else len(controls)
        order = sorted(range(1, len(controls) + 1), key=lambda n: (abs(n - first), -n))
        for n in order[:MAX_COMMIT_TRIES]:
            stop = self._stop_after(problem, controls[:n], durations[:n])
            if stop is not None:
                return (np.vstack([controls[:n], stop[0]]) if stop[0].size else controls[:n],
                        np.concatenate([durations[:n], stop[1]]))
        return None, None

    def _stop_after(self, problem: TerrainProblem, controls: np.ndarray,
                    durations: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """``(control, duration)`` arrays (0 or 1 rows) bringing the vehicle to rest after
        ``controls``, ending on a pose a leg can start from; None when there is none."""
        sim = resimulate_prefix(problem, controls, durations)
        if sim is None:
            return None
        x, y, yaw, v = sim
        stop = (np.empty((0, 2)), np.empty(0))
        if v != 0.0:
            elev, obst, valid, res = problem.terrain.grids()
            direction = 1.0 if v > 0.0 else -1.0
            steer = float(controls[-1, 0])
            st, stop_s = time_to_drive(elev, obst, valid, res, problem.params, x, y, yaw, v,
                                       steer, -direction, 0.0, math.inf,
                                       abs(v) / max(self.vehicle.braking_decel_m_s2, 0.1),
                                       # (to rest; passed, not omitted: an omitted default
                                       # takes numba's slow dispatch, ~10 ms a call)
                                       0.0)
            if st != OK or not stop_s > 0.0:
                return None
            st, x, y, yaw, _v = propagate_control(elev, obst, valid, res, problem.params, x,
                                                  y, yaw, v, steer, -direction, stop_s,
                                                  math.inf)
            if st != OK:
                return None
            stop = (np.array([[steer, -direction]]), np.array([stop_s]))
        t = problem.terrain
        limit_rad = math.radians(problem.start_slope_limit_deg)
        if not (t.inside(x, y) and t.is_free(x, y) and t.max_slope_rad(x, y) <= limit_rad):
            return None
        return stop

    def _keep(self, res: Resimulation, controls: np.ndarray, durations: np.ndarray,
              ox: float, oy: float) -> None:
        t0 = float(self.rows[-1][-1, 0]) if self.rows else 0.0
        dense = res.dense.copy()
        dense[:, 0] += t0
        dense[:, 1] += ox
        dense[:, 2] += oy
        states = res.boundary_states.copy()
        states[:, 0] += ox
        states[:, 1] += oy
        skip = 1 if self.rows else 0  # (a leg's first row is the last leg's end)
        self.rows.append(dense[skip:])
        self.states.append(states[skip:])
        self.controls.append(controls)
        self.durations.append(durations)
        self.margins.append(res.margins[skip:])
        self.clearance.append(res.body_clearance_m[skip:])
        self.extremes.append(res.envelope)


def resimulate_prefix(problem: TerrainProblem, controls: np.ndarray, durations: np.ndarray
                      ) -> tuple[float, float, float, float] | None:
    """The re-simulated state ``(x, y, ψ, v)`` after ``controls`` from the problem's start,
    None when the motion fails."""
    elev, obst, valid, res = problem.terrain.grids()
    st, _failed, boundary, _dense = simulate_controls(
        elev, obst, valid, res, problem.params, np.array(problem.start, dtype=np.float64),
        np.ascontiguousarray(controls, dtype=np.float64).reshape(-1, 2),
        np.ascontiguousarray(durations, dtype=np.float64), math.inf, 0.0)
    if st != OK:
        return None
    end = np.asarray(boundary)[-1]
    return float(end[0]), float(end[1]), float(end[2]), float(end[3])


def _merged_extremes(parts: list[dict[str, Any]]) -> dict[str, Any]:
    """The path's extremes from its legs': the largest of each ``max_``, the least of each
    ``min_`` (pitch down is signed: its least)."""
    out: dict[str, Any] = {}
    for key in {k for p in parts for k in p}:
        values = [p[key] for p in parts if isinstance(p.get(key), (int, float))]
        if not values:
            out[key] = None
        elif key.startswith("min_") or key == "max_pitch_down_deg":
            out[key] = float(min(values))
        elif key.startswith("max_"):
            out[key] = float(max(values))
    return out


def plan_mosaic(dtm: str | Mosaic, start: tuple[float, float, float],
                goal: tuple[float, float], vehicle: VehicleParams, settings: MosaicSettings,
                *, dsm: str | Mosaic | None = None, goal_tolerance_m: float = 2.0,
                time_limit_s: float = 60.0, seed: int | None = None,
                planner_params: Mapping[str, Any] | None = None, smooth: bool = False,
                load_options: Mapping[str, float] | None = None,
                cache_dir: str | None = None,
                progress: MosaicProgressFn | None = None) -> MosaicPlan:
    """Plan from ``start = (x, y, ψ)`` to ``goal = (x, y)`` (m, the mosaic's CRS; ψ in
    rad) across the mosaic ``dtm`` (and ``dsm``) with Hybrid-A* (see the module doc).

    ``time_limit_s``, ``seed`` and ``planner_params`` go to each fine search; ``smooth``
    builds the trajectory: a single window's as ``plan`` does, a plan in legs' leg by leg,
    joined at the rests (:mod:`ompl_terrain.run.leg_trajectory`).
    ``load_options`` go to :func:`~ompl_terrain.terrain.raster.load_geotiff` (obstacle
    tolerance, inflation). ``cache_dir``: the decimated view's cache (and, in its ``grids``
    folder, the per-tile gradient bounds).
    """
    mosaic = dtm if isinstance(dtm, Mosaic) else open_mosaic(dtm, "DTM")
    dsm_mosaic = dsm if isinstance(dsm, Mosaic) or dsm is None else open_mosaic(dsm, "DSM")
    load = dict(load_options or {})
    cpu = time.process_time()

    def view_progress(done: int, total: int) -> None:
        if progress is not None:
            progress("view", done / total, f"tile statistics {done}/{total}")

    view = decimated_view(mosaic, dsm=dsm_mosaic, cell_m=settings.cell_m,
                          obstacle_tolerance_m=load.get("obstacle_tolerance_m", 0.5),
                          cache_dir=cache_dir, progress=view_progress)
    view_cpu = time.process_time() - cpu
    view_cells = view.shape[0] * view.shape[1]
    cpu = time.process_time()
    if progress is not None:
        progress("coarse", 0.0, f"coarse route on {view.shape[0]} x {view.shape[1]} cells")
    route = coarse_route(view, vehicle, start[:2], goal)
    coarse_cpu = time.process_time() - cpu
    frame = view_map(view, mosaic.source.stem or "mosaic")
    plan_options: dict[str, Any] = {"time_limit_s": time_limit_s, "seed": seed,
                                    "planner_params": planner_params}
    if route is None:
        return MosaicPlan(_no_path("the coarse grid connects the start to the goal by no "
                                   "passable cells", time_limit_s), frame, None, False,
                          view_cpu_s=view_cpu, coarse_cpu_s=coarse_cpu,
                          memory_limit_bytes=settings.memory_limit_bytes)
    if progress is not None:
        progress("coarse", 1.0, f"coarse route {route.length_m / 1000:.1f} km, "
                                f"{route.time_s:.0f} s steady-state")
    cpu = time.process_time()
    grids = TileGrids(mosaic, grids_folder(cache_dir)) if settings.tile_grids else None
    box = legs.padded_box(route.xy, settings.pad_m, mosaic.bounds, mosaic.resolution_m)
    cells = legs.window_cells(box, mosaic.resolution_m)
    fits = cells * BYTES_PER_CELL + view_cells * VIEW_BYTES_PER_CELL \
        <= settings.memory_limit_bytes
    if fits and cells <= settings.max_window_cells and not settings.force_legs:
        terrain = load_geotiff(mosaic, dsm_mosaic, window=box, max_cells=cells, **load)
        if grids is not None:
            terrain = dataclasses.replace(terrain, gradient_source=grids.source)
        problem = _problem(terrain, vehicle, start, goal, goal_tolerance_m)
        if progress is not None:
            progress("fine", 0.0, f"one window of {terrain.shape[0]} x {terrain.shape[1]} "
                                  "cells")
        result = plan(problem, "hybrid_astar", smooth=smooth, **plan_options)
        return MosaicPlan(result, terrain, route, True, box, view_cpu_s=view_cpu,
                          coarse_cpu_s=coarse_cpu, fine_cpu_s=time.process_time() - cpu,
                          tiles_read=len(mosaic.tiles_in(box)),
                          peak_window_cells=terrain.shape[0] * terrain.shape[1],
                          memory_limit_bytes=settings.memory_limit_bytes,
                          grid_tiles_assembled=_assembled(grids))
    # Each leg's first path is its answer: anytime improvements, leg after leg, would spend
    # the time limit on every one (a caller may still ask for them). So a paper path that
    # re-timing can repair with a brake is repaired, not searched again integrated: on the
    # 10 km mosaic's second plan, 14 searches for 12 legs instead of 22, 8.8 s of CPU
    # instead of 11.6 s, and 3,869.8 s of travel against 3,871.7 s.
    plan_options["planner_params"] = {"anytime": False, "retime_repair": "always",
                                      **(planner_params or {})}
    runner = _Legs(mosaic, dsm_mosaic, route, vehicle, settings, view_cells, plan_options,
                   goal_tolerance_m, load, progress, grids, smooth)
    status, reason = runner.run(start, goal)
    result = _legs_result(runner, frame, status, reason, time_limit_s, goal, goal_tolerance_m)
    return MosaicPlan(result, frame, route, False, None, runner.records, view_cpu,
                      coarse_cpu, time.process_time() - cpu, len(runner.tiles),
                      runner.peak_cells, settings.memory_limit_bytes, _assembled(grids))


def _assembled(grids: TileGrids | None) -> int:
    return 0 if grids is None else grids.tiles_assembled


def grids_folder(cache_dir: str | os.PathLike[str] | None) -> Path | None:
    """Where the per-tile grids of a plan with the view's cache in ``cache_dir`` are (None:
    :class:`~ompl_terrain.terrain.tile_grids.TileGrids`' default)."""
    return None if cache_dir is None else Path(cache_dir) / "grids"


def _no_path(reason: str, time_limit_s: float) -> PlanResult:
    return PlanResult(planner="hybrid_astar", seed=None, status="none", reason=reason,
                      planner_status="", compute_time_s=0.0, time_limit_s=time_limit_s)


def _legs_result(runner: _Legs, frame: TerrainMap, status: str, reason: str,
                 time_limit_s: float, goal: tuple[float, float],
                 goal_tolerance_m: float) -> PlanResult:
    """The legs' re-simulated rows as one result, in ``frame``'s local metres."""
    result = _no_path(reason, time_limit_s)
    result.compute_time_s = sum(r.cpu_s for r in runner.records)
    result.expanded_nodes = runner.expanded
    result.stats = {"legs": len(runner.records), "planner": "hybrid_astar in legs"}
    if not runner.rows:
        result.status = status if status != "exact" else "none"
        return result
    dense = np.vstack(runner.rows)
    dense[:, 1] -= frame.origin_x_m
    dense[:, 2] -= frame.origin_y_m
    states = np.vstack(runner.states)
    states[:, 0] -= frame.origin_x_m
    states[:, 1] -= frame.origin_y_m
    (result.t, result.x, result.y, result.z, result.yaw, result.v, result.steer,
     result.torque) = (dense[:, i].copy() for i in range(8))
    result.controls = np.vstack(runner.controls)
    result.durations = np.concatenate(runner.durations)
    result.states = states
    result.travel_time_s = result.resim_travel_time_s = float(dense[-1, 0])
    dxy = np.hypot(np.diff(dense[:, 1]), np.diff(dense[:, 2]))
    result.path_length_2d_m = float(dxy.sum())
    result.path_length_3d_m = float(np.hypot(dxy, np.diff(dense[:, 3])).sum())
    result.margins = np.vstack(runner.margins)
    result.body_clearance_m = np.concatenate(runner.clearance)
    result.min_clearance_m = float(result.body_clearance_m.min()) \
        if result.body_clearance_m.size else None
    for key, value in _merged_extremes(runner.extremes).items():
        if hasattr(result, key):
            setattr(result, key, value)
    gx, gy = goal[0] - frame.origin_x_m, goal[1] - frame.origin_y_m
    result.goal_distance_m = float(math.hypot(dense[-1, 1] - gx, dense[-1, 2] - gy))
    result.valid = status == "exact"
    result.status = status
    result.reason = "exact solution in legs, each re-simulated over its window into the " \
                    "goal region" if status == "exact" else reason
    if status == "exact" and result.goal_distance_m > goal_tolerance_m + 1e-6:
        result.status, result.valid = "invalid", False
        result.reason = f"the last leg ends {result.goal_distance_m:.2f} m from the goal"
    result.stats["leg_status"] = [r.status for r in runner.records]
    if runner.smooth and runner.trajectories and len(runner.trajectories) == len(runner.rows):
        # (in the frame's local metres: each leg's window origin from the frame's)
        result.trajectory = join_trajectories([LegTrajectory(
            p.trajectory, p.dx - frame.origin_x_m, p.dy - frame.origin_y_m)
            for p in runner.trajectories])
    elif runner.smooth and runner.rows:
        result.stats["trajectory"] = "not assessed: " + (
            runner.trajectory_error or "a leg's trajectory was not built")
    return result
