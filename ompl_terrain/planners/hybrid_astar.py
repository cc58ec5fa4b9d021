"""``HybridAStar``: the source paper's planner as an OMPL planner (Python ``ob.Planner``).

It searches with the compiled core (:mod:`ompl_terrain.planners.search`), honours OMPL's
termination condition between batches of expansions, and hands back an ``oc.PathControl``
whose controls ``(δ, u = ±1)`` and durations the terrain propagator replays, so ``plan()``
re-simulates it like any other planner's path.

Parameters are the fields of :class:`~ompl_terrain.planners.search.SearchConfig`, declared
there with units and ranges (the 2.0.1 wheel cannot return a Python planner's ``ParamSet``,
so they are set with :meth:`HybridAStar.set_params` or as keyword arguments).
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np
import ompl.base as ob
import ompl.control as oc

from ompl_terrain.errors import ProblemError
from ompl_terrain.ompl_glue.space import set_state
from ompl_terrain.planners import search_core as core
from ompl_terrain.planners.corridor import corridors
from ompl_terrain.planners.grid_search import HeuristicInterrupted
from ompl_terrain.planners.heuristics import (
    ADMISSIBLE_HEURISTICS,
    UNREACHABLE_GUIDANCE_S,
    cached_heuristic_grid,
)
from ompl_terrain.planners.momentum_grid import MOMENTUM_SPEED_NODES
from ompl_terrain.planners.replay_margin import margin_config, margin_vehicle
from ompl_terrain.planners.search import HybridAStarSearch, SearchConfig, Segment, retime
from ompl_terrain.planners.warmup import warm_up

if TYPE_CHECKING:
    from ompl_terrain.ompl_glue.problem import TerrainProblem
    from ompl_terrain.terrain.map import TerrainMap
    from ompl_terrain.vehicle.params import VehicleParams

MAX_EXPANDED_POINTS = 200_000
"""Expanded-node positions kept for plots (a regular subsample beyond this)."""

FIRST_SEARCH_WEIGHT = 3.0
"""The planner's default ``weight`` in the anytime mode: its first search's, inflated for a
fast first path that the improvements then bring down to weight 1. With ``anytime = false``
the one search is the answer, and the default is 1 (``SearchConfig``'s own default, the
plain search the kernel benchmarks and the paper-profile record run). The choice is measured
in ``docs/benchmarks/first-path.md``."""


PAPER_RETRY_BUDGET = 20.0
"""Once a search needed the integrated fallback, the next anytime step tries the paper model
again for at most this many times the expansions that search spent (paper attempt and
fallback together), then falls back in turn. The weight-1 path's need of the fallback is not
the weighted one's: on two pits weight 3 needs it and weight 1 does not (1,600 expansions
after 528; its paper path 0.04 % faster than the integrated one). Elsewhere the paper
attempt mostly fails late: the 43 N·m hill's after 1.57 M expansions (8.5 s of CPU), the
``slovenia_hill`` corner to corner's after about 570,000; ISPRS samp53's succeeds after
113,000 with a path slower than the integrated one. 0 inherits the fallback outright."""


def default_config() -> SearchConfig:
    """The planner's default parameters: ``SearchConfig``'s, the first search's weight
    ``FIRST_SEARCH_WEIGHT``."""
    return SearchConfig(weight=FIRST_SEARCH_WEIGHT)


def declared_params() -> dict[str, tuple[Any, str]]:
    """Every Hybrid-A* parameter: name -> (the planner's default, description with unit)."""
    defaults = default_config()
    docs = _field_docs()
    return {f.name: (getattr(defaults, f.name), docs.get(f.name, ""))
            for f in dataclasses.fields(SearchConfig)}


def _field_docs() -> dict[str, str]:
    # Attribute docstrings live in the source; read them once for help texts.
    import ast
    import inspect

    tree = ast.parse(inspect.getsource(SearchConfig))
    body = tree.body[0].body  # type: ignore[attr-defined]
    docs: dict[str, str] = {}
    for node, nxt in zip(body, body[1:], strict=False):
        if isinstance(node, ast.AnnAssign) and isinstance(nxt, ast.Expr) \
                and isinstance(nxt.value, ast.Constant) and isinstance(node.target, ast.Name):
            docs[node.target.id] = " ".join(str(nxt.value.value).split())
    return docs


class HybridAStar(ob.Planner):
    """Hybrid-A* over (x, y, ψ, v) with simulated travel time as cost (source paper, 2.2-2.3).

    ``HybridAStar(problem.space_information, problem, heuristic="terrain", ...)``. The problem
    gives the terrain, vehicle and goal region; ``solve(ptc)`` returns EXACT_SOLUTION with a
    path, TIMEOUT, or INFEASIBLE when the open set is exhausted (no path exists at this
    discretisation).
    """

    replay_step_s = math.inf
    """Each control is one whole primitive (or stop): re-simulation replays it in one
    propagation, in the same substeps the search integrated it with."""

    def __init__(self, si: oc.SpaceInformation, problem: TerrainProblem, **params: Any) -> None:
        super().__init__(si, "HybridAStar")
        self._si = si
        self._problem = problem
        self.config = default_config()
        self._weight_given = False  # (until a user sets it, the weight follows ``anytime``)
        self.set_params(**params)
        self._stats: dict[str, Any] = {}
        self._search: HybridAStarSearch | None = None
        self.solutions: list[dict[str, Any]] = []
        """The anytime mode's paths so far, as they are found during ``solve``: each
        ``{"elapsed_s", "cpu_s", "travel_time_s", "heuristic", "weight",
        "suboptimality_bound"}`` (wall and process CPU seconds since ``solve`` began; the
        bound proven so far, or None), travel times decreasing."""
        self.steps: list[dict[str, Any]] = []
        """Every search of the anytime mode, the first included, whether or not it improved:
        ``{"heuristic", "weight", "status", "cpu_s", "travel_time_s" (its path's, or None),
        "best_travel_time_s", "suboptimality_bound", "dynamics", "expanded_nodes"}`` (the
        bound proven after it; the dynamics of its last search; the nodes its searches
        expanded, a paper attempt's included)."""
        self._cpu0 = 0.0
        self._expanded_done = 0  # nodes expanded by this solve's finished searches
        self._running: HybridAStarSearch | None = None  # the search under way, if any

    def set_params(self, **params: Any) -> None:
        """Change parameters by name (validated; unknown names list the allowed ones)."""
        allowed = {f.name for f in dataclasses.fields(SearchConfig)}
        unknown = sorted(set(params) - allowed)
        if unknown:
            raise ProblemError(f"unknown hybrid_astar parameter(s) {unknown}; allowed: "
                               f"{', '.join(sorted(allowed))}")
        config = dataclasses.replace(self.config, **params)
        self._weight_given = self._weight_given or "weight" in params
        if not self._weight_given:  # the default: inflated only when improvements follow
            config = dataclasses.replace(
                config, weight=FIRST_SEARCH_WEIGHT if config.anytime else 1.0)
        self.config = config

    def setup(self) -> None:
        """OMPL's setup (outside the time limit): compile the search's kernels here, so that a
        cold process's first ``solve`` is not spent in numba's compiler, and compute the map's
        clearance grid (once per map; 0.5 s for 4 million cells)."""
        super().setup()
        warm_up(self.config, self._problem.vehicle)
        self._problem.terrain.clearance_m()

    def solve(self, ptc: ob.PlannerTerminationCondition) -> ob.PlannerStatus:
        problem = self._problem
        sx, sy, syaw, sv = problem.start
        if sv != 0.0:
            raise ProblemError("hybrid_astar starts from rest: the problem's start speed must "
                               f"be 0, got {sv} m/s")
        t0 = time.perf_counter()
        self._cpu0 = time.process_time()
        self._search = None
        self.solutions = []
        self.steps = []
        self._expanded_done = 0
        self._stats = {"heuristic": self.config.heuristic,
                       "weight": self.config.weight,
                       "suboptimality_bound": self.config.weight
                       if self.config.heuristic in ADMISSIBLE_HEURISTICS else None}
        config = self.config
        segments, status, grid_s, corridor_s, widened = None, "exhausted", 0.0, 0.0, 0
        regions = corridors(problem.terrain, problem.vehicle, (sx, sy), problem.goal[:2],
                            config.corridor_half_width_m, config.corridor_cell_m,
                            config.corridor_min_map_cells, config.corridor_margin)
        while True:
            t = time.perf_counter()
            half_width_m, region = next(regions)
            corridor_s += time.perf_counter() - t
            t = time.perf_counter()
            try:
                grid, hit = cached_heuristic_grid(
                    config.heuristic, problem.terrain, problem.vehicle, problem.goal[:2],
                    problem.goal_tolerance_m, config.guidance_scale,
                    should_stop=lambda: bool(ptc()), region=region)
            except HeuristicInterrupted as exc:
                self._stats.update({"heuristic_time_s": grid_s + time.perf_counter() - t,
                                    "corridor_time_s": corridor_s,
                                    "search_outcome": "timeout", "reason": str(exc)})
                return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)
            grid_s += time.perf_counter() - t
            self._stats.update({
                "heuristic_time_s": grid_s, "corridor_time_s": corridor_s,
                "heuristic_cache_hit": hit,
                "corridor_half_width_m": half_width_m, "corridor_widened": widened,
                "corridor_cell_share": 1.0 if region is None else float(region.mean())})
            if region is not None and not _reaches(grid, problem.terrain, sx, sy):
                widened += 1  # the corridor's grid does not connect the start to the goal
                continue
            segments, status = self._first_path(config, grid, ptc, region=region)
            if status == "exhausted" and region is not None and not ptc():
                widened += 1  # no path inside this corridor: a wider one
                continue
            break
        if segments is not None and config.anytime:
            segments = self._improve(segments, t0, ptc, grid)
        if segments is not None:
            self.getProblemDefinition().addSolutionPath(
                self._path_control(segments), False, 0.0, self.getName())
            return ob.PlannerStatus(ob.PlannerStatus.EXACT_SOLUTION)
        if status == "exhausted":
            return ob.PlannerStatus(ob.PlannerStatus.INFEASIBLE)
        if status == "retime failed":
            # No path the vehicle can drive: report it as not solved, with the reason in stats.
            return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT if ptc()
                                    else ob.PlannerStatus.INFEASIBLE)
        return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)

    def _first_path(self, config: SearchConfig, grid: np.ndarray | None,
                    ptc: ob.PlannerTerminationCondition, memory_limit_mb: float = math.inf,
                    paper_budget: float = math.inf, retry: bool = True,
                    region: np.ndarray | None = None) -> tuple[list[Segment] | None, str]:
        """One search (the first, or an anytime step), and its fallback to the integrated
        model when the paper model's path does not replay over the real terrain (near a
        stall), or when its search outgrows ``paper_budget`` expansions; with ``retry``
        (the first path: no incumbent yet), one more search with a margin when the replay
        still refuses. ``region``: the corridor ``grid`` confines the searches to, or None."""
        segments, status = self._search_once(config, grid, ptc, memory_limit_mb,
                                             paper_budget if config.dynamics == "paper"
                                             else math.inf, region=region)
        if segments is None and status in ("retime failed", "budget") \
                and config.dynamics == "paper" and config.fallback_integrated and not ptc():
            self._stats["fallback"] = "integrated"
            first = dict(self._stats)
            segments, status = self._search_once(
                dataclasses.replace(config, dynamics="integrated"), grid, ptc, memory_limit_mb,
                region=region)
            self._stats["paper_attempt"] = {k: v for k, v in first.items()
                                            if not k.startswith("_")}
        if segments is None and status == "retime failed" and retry and config.replay_retry \
                and not ptc():
            # Its own replay refused the path (beyond what re-timing repairs): once more,
            # with a margin (replay_margin), rather than "no path" on a map that has one.
            refused = {k: v for k, v in self._stats.items() if not k.startswith("_")}
            segments, status = self._search_once(
                margin_config(config), grid, ptc, memory_limit_mb,
                vehicle=margin_vehicle(self._problem.vehicle), region=region)
            self._stats["refused_attempt"] = refused
            self._stats["replay_retry"] = "margin"
        return segments, status

    def _record_step(self, heuristic: str, weight: float, status: str,
                     travel_time_s: float | None, best_s: float, bound: float | None,
                     dynamics: str, expanded_nodes: int) -> None:
        """One anytime step in ``self.steps``: what it searched, how it ended, what it found
        (s), the best travel time (s) and the proven bound after it, the dynamics of its last
        search and the nodes its searches expanded (the paper attempt's included)."""
        self.steps.append({"heuristic": heuristic, "weight": weight, "status": status,
                           "cpu_s": time.process_time() - self._cpu0,
                           "travel_time_s": travel_time_s, "best_travel_time_s": best_s,
                           "suboptimality_bound": bound, "dynamics": dynamics,
                           "expanded_nodes": expanded_nodes})

    def _improve(self, segments: list[Segment], t_start: float,
                 ptc: ob.PlannerTerminationCondition, first_grid: np.ndarray | None
                 ) -> list[Segment]:
        """Anytime mode: re-search with ``anytime_heuristic`` at each of ``anytime_weights``
        while time remains, each search capped at ``anytime_memory_mb``; keep the fastest path
        (ARA*-style restarts from the first path's inflated weight down: the heuristic grids
        are reused from the map's cache, the trees are not), over the whole map whatever
        corridor the first path came from; then, after the default weighted first search with
        another heuristic, that heuristic at weight 1 over the first search's ``first_grid`` (the
        previous scheme's first search: on the 143 N·m hill only it finds the 35.7 s path, the
        momentum search 40.1 s), unless a bound of 1 is proven by then. Each solution's
        ``elapsed_s`` counts from ``t_start``, the start of ``solve``."""
        problem = self._problem
        config = self.config
        best = segments
        best_time = sum(g.duration_s for g in segments)
        # The first search's weight is a proven bound when its heuristic is admissible.
        bound = config.weight if config.heuristic in ADMISSIBLE_HEURISTICS else None
        solutions = self.solutions
        solutions.append({"elapsed_s": time.perf_counter() - t_start,
                          "cpu_s": time.process_time() - self._cpu0,
                          "travel_time_s": best_time, "heuristic": config.heuristic,
                          "weight": config.weight, "suboptimality_bound": bound})
        self._record_step(config.heuristic, config.weight, "exact", best_time, best_time, bound,
                          self._stats.get("dynamics", config.dynamics), self._expanded_done)
        first_stats = dict(self._stats)
        rows, cols = problem.terrain.shape
        speed_nodes = MOMENTUM_SPEED_NODES if config.anytime_heuristic == "momentum" else 1
        grid_mb = rows * cols * speed_nodes * 8 / 1e6
        try:
            if grid_mb > config.anytime_memory_mb:
                # (the momentum grid of a 5 km map is 2.2 GB: more than the improvement is
                # allowed, so the first path stands)
                raise HeuristicInterrupted(
                    f"the {config.anytime_heuristic} grid would take {grid_mb:.0f} MB, more "
                    f"than anytime_memory_mb = {config.anytime_memory_mb:g}")
            grid, hit = cached_heuristic_grid(
                config.anytime_heuristic, problem.terrain, problem.vehicle, problem.goal[:2],
                problem.goal_tolerance_m, config.guidance_scale,
                # Over the whole map, not the first path's corridor: the corridor's coarse
                # band can miss the best route (the 50 N·m climb of slovenia_hill: its
                # switchbacks; 516 s in the band against 346 s over the map).
                should_stop=lambda: bool(ptc()), region=None)
            first_stats["anytime_heuristic_cache_hit"] = hit
        except HeuristicInterrupted as exc:
            grid = None  # no time or memory left to improve: the first path stands
            first_stats["anytime_stopped"] = str(exc)
        completed = []  # weights whose search ran to its end (not cut by the PTC or memory)
        capped = []  # weights whose search reached the memory cap
        # The paper model first at each step, as the first search: a weighted first path's
        # need of the integrated fallback says little about the paths near the optimum (two
        # pits at weight 3 needed it, at weights 2 and 1 not), so after a first search that
        # needed it the paper model is tried within PAPER_RETRY_BUDGET. Once an improvement
        # needed it, the later ones, closer still to the same optimum, start integrated.
        dynamics = config.dynamics
        # (A first path that re-timing repaired, its brakes inserted, needed the fallback
        # as much: the paper model misjudged it too.)
        misjudged = first_stats.get("dynamics") != config.dynamics \
            or first_stats.get("retime_inserted_brakes", 0) > 0
        paper_budget = PAPER_RETRY_BUDGET * self._expanded_done if misjudged else math.inf
        stages = [(config.anytime_heuristic, weight) for weight in config.anytime_weights]
        if config.weight > 1.0 and not self._weight_given \
                and config.heuristic != config.anytime_heuristic:
            # (A weight the user set was that scheme's first search too: it ran first.)
            stages.append((config.heuristic, 1.0))
        for heuristic, weight in stages:
            if (heuristic, weight) == (config.heuristic, config.weight) or (
                    heuristic != config.anytime_heuristic and bound == 1.0):
                # The first search again (its answer is already the incumbent), or a search
                # that cannot improve on a proven bound of 1.
                completed.append(weight)
                continue
            if ptc():
                break
            if grid is None and heuristic == config.anytime_heuristic:
                # (Its grid refused or interrupted; the first heuristic's weight-1 stage runs
                # on the first search's grid: on the 5 km tiled map, whose momentum grid would
                # take 2.2 GB, the first path was the answer, 3,467 s of travel against
                # that stage's 1,858 s.)
                continue
            # (Improvements are not repaired: a paper path braked where it misjudged the
            # speed is slower than the integrated search's, 35.97 s against 35.67 s on the
            # 143 N·m hill; the first path's repair is for its speed.)
            stage = dataclasses.replace(config, heuristic=heuristic, weight=weight,
                                        anytime=False, dynamics=dynamics,
                                        retime_repair="never")
            before = self._expanded_done
            found, status = self._first_path(stage, grid if heuristic ==
                                             config.anytime_heuristic else first_grid, ptc,
                                             memory_limit_mb=config.anytime_memory_mb,
                                             paper_budget=paper_budget, retry=False)
            if self._stats.get("dynamics") == "integrated":
                dynamics = "integrated"
            if status == "memory":
                capped.append(weight)
            elif status not in ("timeout", "budget"):
                completed.append(weight)
            if status == "exact" and heuristic in ADMISSIBLE_HEURISTICS:
                # A completed admissible search at weight w: its path, and so the incumbent
                # that is no slower, is within w of the optimum.
                bound = weight if bound is None else min(bound, weight)
            t = None if found is None else sum(g.duration_s for g in found)
            if t is not None and t < best_time:
                best, best_time = found, t
                solutions.append({"elapsed_s": time.perf_counter() - t_start,
                                  "cpu_s": time.process_time() - self._cpu0,
                                  "travel_time_s": t, "heuristic": heuristic,
                                  "weight": weight, "suboptimality_bound": bound})
            self._record_step(heuristic, weight, status, t, best_time, bound,
                              self._stats.get("dynamics", dynamics),
                              self._expanded_done - before)
        self._stats = {**first_stats, "solutions": list(solutions),
                       "anytime_steps": list(self.steps),
                       "anytime_final_weight": solutions[-1]["weight"],
                       "anytime_final_heuristic": solutions[-1]["heuristic"],
                       "anytime_complete": len(completed) == len(stages),
                       "anytime_memory_capped": capped,
                       "anytime_expanded_nodes": self._expanded_done,
                       "improving": False, "suboptimality_bound": bound}
        return best

    def _search_once(self, config: SearchConfig, grid: np.ndarray | None,
                     ptc: ob.PlannerTerminationCondition, memory_limit_mb: float,
                     max_expanded: float = math.inf, vehicle: VehicleParams | None = None,
                     region: np.ndarray | None = None) -> tuple[list[Segment] | None, str]:
        """One search and its re-timing: ``(segments, status)``, segments None on failure;
        status ``"budget"`` when the search expanded ``max_expanded`` nodes unfinished. The
        search plans with ``vehicle`` (None: the problem's); re-timing always replays with
        the problem's. ``region``: the corridor ``grid`` confines the search to, or None."""
        problem = self._problem
        sx, sy, syaw, _ = problem.start
        gx, gy, gyaw = problem.goal
        search = HybridAStarSearch(
            problem.terrain, vehicle or problem.vehicle, (sx, sy, syaw), (gx, gy),
            goal_tolerance_m=problem.goal_tolerance_m, goal_yaw_rad=gyaw,
            goal_yaw_tolerance_rad=problem.goal_heading_tolerance_rad, config=config,
            heuristic_grid=grid, region=region)
        self._search = self._running = search
        expanded = search.counters  # (the budget is checked between batches)
        outcome = search.run(
            should_stop=lambda: bool(ptc()) or expanded[core.K_EXPANDED] >= max_expanded,
            memory_limit_bytes=memory_limit_mb * 1e6)
        self._running = None
        self._expanded_done += int(search.counters[core.K_EXPANDED])
        if outcome.status == "timeout" and not ptc():
            self._stats.update(search.statistics())
            self._stats.update({"dynamics": config.dynamics, "search_outcome": "budget",
                                "reason": f"the {config.dynamics}-model search passed its "
                                          f"budget of {max_expanded:.0f} expansions"})
            return None, "budget"
        self._stats.update(search.statistics())
        self._stats.update({"dynamics": config.dynamics, "search_outcome": outcome.status,
                            "search_cost_s": outcome.cost_s})
        if outcome.status != "exact":
            return None, outcome.status
        if not config.retime:
            return outcome.segments, "exact"
        retimed, why = retime(problem.terrain, problem.vehicle, (sx, sy, syaw), outcome,
                              self.replay_step_s,
                              repair=config.retime_repair == "always"
                              or (config.retime_repair == "weighted" and config.weight > 1.0))
        if why is None and retimed and any(g.inserted for g in retimed):
            ex, ey, eyaw, _ = retimed[-1].end_state
            if not problem.is_goal(ex, ey, eyaw):
                # The brakes re-timing added to honour an arc's speed cap moved the rest of
                # the path: it no longer ends in the goal region.
                why = (f"the brakes added for arc speed caps move the path's end "
                       f"{problem.goal_distance_m(ex, ey):.2f} m from the goal centre")
        self._stats["retime_failure"] = why
        if why is not None:
            self._stats["reason"] = (f"the {config.dynamics}-model path fails when replayed "
                                     f"over the terrain ({why})")
            return None, "retime failed"
        self._stats["retimed_travel_time_s"] = sum(g.duration_s for g in retimed)
        # How far the replayed path strays from the search's own primitives.
        self._stats["retime_max_deviation_m"] = max(
            (math.hypot(a.end_state[0] - b.end_state[0], a.end_state[1] - b.end_state[1])
             for a, b in zip(outcome.segments, [g for g in retimed if not g.inserted],
                             strict=True)), default=0.0)
        self._stats["retime_inserted_brakes"] = sum(g.inserted for g in retimed)
        return retimed, "exact"

    def _path_control(self, segments: list[Segment]) -> oc.PathControl:
        si = self._si
        path = oc.PathControl(si)
        state = si.allocState()
        sx, sy, syaw, _ = self._problem.start
        set_state(state, sx, sy, syaw, 0.0)
        path.append(state)
        control = si.allocControl()
        for seg in segments:
            set_state(state, *seg.end_state)
            control[0] = seg.steering_rad
            control[1] = seg.torque_command
            path.append(state, control, seg.duration_s)
        return path

    def clear(self) -> None:
        super().clear()
        self._search = None
        self._stats = {}

    def live_progress(self) -> tuple[int, float | None, int]:
        """While ``solve`` runs (polled from its termination condition): ``(nodes expanded
        so far, travel time of the best path so far or None, paths found)``."""
        search = self._running
        running = int(search.counters[core.K_EXPANDED]) if search is not None else 0
        best = min((s["travel_time_s"] for s in self.solutions), default=None)
        return self._expanded_done + running, best, len(self.solutions)

    def search_statistics(self) -> dict[str, Any]:
        """Statistics of the last solve (expanded nodes, pruning, timings, memory).

        ``_expanded_xy`` (private: left out of JSON) holds the positions of up to
        ``MAX_EXPANDED_POINTS`` expanded nodes, for plots.
        """
        out = dict(self._stats)
        if self._search is not None:
            out["_expanded_xy"] = self._search.expanded_xy(MAX_EXPANDED_POINTS)
        return out


def _reaches(grid: np.ndarray, terrain: TerrainMap, x: float, y: float) -> bool:
    """Whether a corridor's grid connects the cell of ``(x, y)`` to the goal."""
    i, j = terrain.cell_of_local(x, y)
    value = grid[i, j] if grid.ndim == 2 else grid[i, j, 0]
    return bool(value < UNREACHABLE_GUIDANCE_S)


def allocate(si: oc.SpaceInformation, problem: TerrainProblem | None = None,
             **params: Any) -> HybridAStar:
    """Registry allocator: Hybrid-A* needs the terrain problem, not only ``si``."""
    if problem is None:
        raise ProblemError("hybrid_astar needs the TerrainProblem: use plan(problem, "
                           "'hybrid_astar') or HybridAStar(problem.space_information, problem)")
    return HybridAStar(si, problem, **params)
