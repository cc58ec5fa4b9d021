"""Run planners on a scenario's cases and summarise them side by side."""

from __future__ import annotations

import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from ompl_terrain.errors import ScenarioError
from ompl_terrain.run.drivable import Rate, drivable_of, rate_with_interval
from ompl_terrain.run.plan import plan
from ompl_terrain.run.progress import ProgressFn
from ompl_terrain.run.result import PlanResult
from ompl_terrain.scenario.margin_option import margin_settings, margin_text

if TYPE_CHECKING:  # (annotations only: scenario.py imports this module for its methods)
    from ompl_terrain.scenario.files import Case, Scenario

RunProgressFn = Callable[[int, int, str], None]
"""``progress(done, total, label)``: called by :func:`compare` after each run."""


@dataclass
class CaseRun:
    """One planner run on one case of a scenario."""

    variant: str
    planner: str
    run: int
    result: PlanResult
    planning_margin: dict[str, float] | None = None
    """The margin the planner planned with (:func:`.margin_option.margin_settings`)."""


@dataclass
class Comparison:
    """All runs of a comparison, with the per-(variant, planner) summary table."""

    scenario: Scenario
    cases: list[Case]
    runs: list[CaseRun] = field(default_factory=list)

    def rows(self) -> list[dict[str, Any]]:
        """One row per (variant, planner): the success rate (drivable runs,
        :mod:`ompl_terrain.run.drivable`) and the found rate, each with its 95 % Wilson
        interval, and medians over the found runs (the trajectory's time over the drivable
        ones; on a map with surface classes, also the median distance on each class met)."""
        out = []
        keys = []
        for r in self.runs:
            if (r.variant, r.planner) not in keys:
                keys.append((r.variant, r.planner))
        for variant, planner in keys:
            rs = [r.result for r in self.runs if r.variant == variant and r.planner == planner]
            ok = [r for r in rs if r.success]
            verdicts = [drivable_of(r) for r in rs]
            drivable = [v for v in verdicts if v.success]
            success = rate_with_interval(len(drivable), len(rs))
            margins = {repr(r.planning_margin) for r in self.runs
                       if r.variant == variant and r.planner == planner}
            row = {
                "variant": variant,
                "planner": planner,
                "runs": len(rs),
                "planning_margin": next(r.planning_margin for r in self.runs
                                        if r.variant == variant and r.planner == planner)
                if len(margins) == 1 else "mixed",
                "success_rate": success.rate,
                "success": success.as_dict(),
                "found_rate": len(ok) / len(rs),
                "found": rate_with_interval(len(ok), len(rs)).as_dict(),
                "not_checked": sum(v.drivable is None for v in verdicts),
                "median_travel_time_s": _median([r.resim_travel_time_s for r in ok]),
                "median_trajectory_time_s": _median([v.trajectory_travel_time_s
                                                     for v in drivable]),
                "median_compute_time_s": _median([r.compute_time_s for r in rs]),
                "median_path_length_m": _median([r.path_length_2d_m for r in ok]),
                "median_max_pitch_up_deg": _median([r.max_pitch_up_deg for r in ok]),
                "median_max_pitch_down_deg": _median([r.max_pitch_down_deg for r in ok]),
                "median_max_roll_deg": _median([r.max_roll_deg for r in ok]),
                "median_expanded_nodes": _median([r.expanded_nodes for r in ok
                                                  if r.expanded_nodes is not None]),
                "failures": sorted({r.reason for r in rs if not r.success}),
                "not_drivable": sorted({v.reason for v in verdicts
                                        if v.found and v.drivable is False}),
            }
            layers = [r.surfaces for r in ok if r.surfaces]
            if layers:  # a map with surface classes: the distance driven on each
                names = sorted({name for layer in layers for name in layer})
                row["median_distance_by_surface_m"] = {
                    name: _median([layer.get(name, {}).get("distance_m", 0.0)
                                   for layer in layers]) for name in names}
            out.append(row)
        return out

    def table(self) -> str:
        """The summary as a fixed-width text table: ``success`` is the rate of drivable runs
        (share, 95 % Wilson interval in per cent, counts), ``found`` the runs whose path
        re-simulated into the goal; ``traj s`` the trajectory's median time (drivable runs)
        beside the path's (``travel s``, found runs); ``margin`` the planning margin."""
        head = (f"{'variant':14s} {'planner':13s} {'success':>17s} {'found':>17s} "
                f"{'travel s':>9s} {'traj s':>7s} {'margin':>10s} "
                f"{'compute s':>10s} {'length m':>9s} {'pitch+°':>7s} {'pitch-°':>7s} "
                f"{'roll°':>6s} {'nodes':>9s}")
        lines = [head, "-" * len(head)]
        for row in self.rows():
            margin = row["planning_margin"]
            lines.append(
                f"{row['variant'][:14]:14s} {row['planner'][:13]:13s} "
                f"{_rate(row['success']):>17s} {_rate(row['found']):>17s} "
                f"{_fmt(row['median_travel_time_s'], 9, 1)} "
                f"{_fmt(row['median_trajectory_time_s'], 7, 1)} "
                f"{(margin if isinstance(margin, str) else margin_text(margin)):>10s} "
                f"{_fmt(row['median_compute_time_s'], 10, 2)} "
                f"{_fmt(row['median_path_length_m'], 9, 1)} "
                f"{_fmt(row['median_max_pitch_up_deg'], 7, 1)} "
                f"{_fmt(row['median_max_pitch_down_deg'], 7, 1)} "
                f"{_fmt(row['median_max_roll_deg'], 6, 1)} "
                f"{_fmt(row['median_expanded_nodes'], 9, 0)}")
        return "\n".join(lines)

    def best_results(self) -> dict[tuple[str, str], PlanResult]:
        """Per (variant, planner), the fastest successful run (else the first run)."""
        best: dict[tuple[str, str], PlanResult] = {}
        for r in self.runs:
            key = (r.variant, r.planner)
            cur = best.get(key)
            if cur is None or (r.result.success and (not cur.success or (
                    r.result.resim_travel_time_s or 0) < (cur.resim_travel_time_s or 0))):
                best[key] = r.result
        return best


def _median(values: Sequence[float | int | None]) -> float | None:
    vals = [float(v) for v in values if v is not None]
    return statistics.median(vals) if vals else None


def _rate(rate: dict[str, Any]) -> str:
    """A row's rate dict (:meth:`Rate.as_dict`) as ``75% [30-95] 3/4``."""
    return Rate(rate["k"], rate["n"], rate["rate"], rate["ci95_low"], rate["ci95_high"]).text()


def _fmt(value: float | None, width: int, digits: int) -> str:
    return f"{'-':>{width}s}" if value is None else f"{value:{width}.{digits}f}"


def plan_case(scenario: Scenario, case: Case, planner: str, *, seed: int | None = None,
              time_limit_s: float | None = None,
              should_stop: Callable[[], bool] | None = None, smooth: bool = True,
              progress: ProgressFn | None = None) -> PlanResult:
    """Plan one case of a scenario with one of its planners (or any registered planner:
    its ``[planners.NAME]`` table and the scenario's time limit still apply);
    ``should_stop``, ``smooth`` and ``progress`` as in :func:`ompl_terrain.run.plan.plan`."""
    spec = next((p for p in case.planners if p.name == planner), None)
    if spec is None:
        spec = scenario.case(case.variant, planners=[planner]).planners[0]
    limit = spec.time_limit_s if time_limit_s is None else time_limit_s  # (0 is an error)
    problem = scenario.problem(case, planning_margin=spec.planning_margin)
    scenario.check_planner_params(case, problem)
    return plan(problem, planner, time_limit_s=limit,
                seed=scenario.seed if seed is None else seed, planner_params=spec.params,
                should_stop=should_stop, smooth=smooth, progress=progress)


def compare(scenario: Scenario, *, planners: list[str] | None = None, runs: int | None = None,
            time_limit_s: float | None = None, variants: list[str] | None = None,
            progress: RunProgressFn | None = None, smooth: bool = True,
            plan_progress: ProgressFn | None = None,
            should_stop: Callable[[], bool] | None = None) -> Comparison:
    """Every planner on every case (variant) of ``scenario``, ``runs`` seeded runs each.

    Run ``k`` uses seed ``scenario.seed + k``. ``progress(done, total, label)`` is called
    after each run; ``plan_progress`` (a :func:`ompl_terrain.run.plan.plan` ``progress``
    callback) while each run plans. ``smooth`` as in :func:`ompl_terrain.run.plan.plan`
    (every path found also gets a checked trajectory). ``should_stop`` (as ``plan``'s)
    stops the run in progress and returns the runs so far.
    """
    if planners is not None and len(planners) == 0:
        raise ScenarioError("compare: planners=[] names no planner (None runs the scenario's)")
    if runs is not None and (isinstance(runs, bool) or not isinstance(runs, int) or runs < 1):
        raise ScenarioError(f"compare: runs must be an integer >= 1, got {runs!r}")
    cases = scenario.cases(planners, time_limit_s)
    if variants is not None:
        known = [c.variant for c in cases]
        unknown = [v for v in variants if v not in known]
        if unknown or not variants:
            raise ScenarioError(f"compare: unknown variant(s) {unknown or variants}; the "
                                f"scenario has {known}")
        cases = [c for c in cases if c.variant in variants]
    n_runs = runs or scenario.runs
    comparison = Comparison(scenario, cases)
    total = sum(len(c.planners) for c in cases) * n_runs
    done = 0
    for case in cases:
        problems = {None: scenario.problem(case)}
        scenario.check_planner_params(case, problems[None])
        for spec in case.planners:
            if spec.planning_margin not in problems:  # (a margin is a tighter vehicle)
                problems[spec.planning_margin] = scenario.problem(
                    case, planning_margin=spec.planning_margin)
            problem = problems[spec.planning_margin]
            for k in range(n_runs):
                result = plan(problem, spec.name, time_limit_s=spec.time_limit_s,
                              seed=scenario.seed + k, planner_params=spec.params,
                              smooth=smooth, progress=plan_progress, should_stop=should_stop)
                comparison.runs.append(CaseRun(case.variant, spec.name, k, result,
                                               margin_settings(spec.planning_margin)))
                done += 1
                if progress is not None:
                    progress(done, total, f"{case.variant}/{spec.name} #{k}: {result.status}")
                if should_stop is not None and should_stop():
                    return comparison
    return comparison
