"""Success is a drivable trajectory (issue 37): verdicts, Wilson intervals, the margin option."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
from test_scenario import GOOD, write

from ompl_terrain.errors import ScenarioError
from ompl_terrain.run.drivable import drivable_of, rate_with_interval
from ompl_terrain.scenario.compare import CaseRun, Comparison
from ompl_terrain.scenario.files import load_scenario


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The Wilson score interval by its formula (the oracle of scipy's)."""
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return centre - half, centre + half


@pytest.mark.parametrize(("k", "n"), [(0, 1), (1, 1), (34, 36), (3, 4), (0, 10), (7, 20)])
def test_rates_carry_the_wilson_interval(k: int, n: int) -> None:
    rate = rate_with_interval(k, n)
    low, high = wilson(k, n)
    assert rate.rate == k / n
    assert rate.low == pytest.approx(low, abs=1e-9)
    assert rate.high == pytest.approx(high, abs=1e-9)
    assert rate.text().endswith(f"{k}/{n}")
    assert rate_with_interval(0, 0).text() == "-"


MARGIN = GOOD.replace('planners = ["hybrid_astar", "rrt"]', 'planners = ["hybrid_astar"]') + \
    "[planners.hybrid_astar]\nplanning_margin = { clearance_m = 0.2, step_share = 0.8 }\n" \
    '[[variants]]\nname = "with"\n[[variants]]\nname = "without"\n' \
    "planners = { hybrid_astar = { planning_margin = false } }\n"


def test_compare_counts_drivable_runs_and_names_the_margin(tmp_path: Path) -> None:
    assert 'planners = ["hybrid_astar"]' in MARGIN
    scenario = load_scenario(write(tmp_path / "m.toml", MARGIN))
    comparison = scenario.compare(runs=2)
    rows = {r["variant"]: r for r in comparison.rows()}
    assert rows["with"]["planning_margin"] == {"clearance_m": 0.2, "step_share": 0.8}
    assert rows["without"]["planning_margin"] is None
    for run in comparison.runs:  # the planner planned with the margin its table names
        planned = run.result.stats["problem"]["planning_margin"]
        assert planned == (None if run.variant == "without"
                           else {"clearance_m": 0.2, "step_share": 0.8})
    table = comparison.table().splitlines()
    assert "0.2 m/0.8" in table[2] and table[3].split()[-7] == "off"
    # The success rate counts runs whose trajectory drove into the goal, recounted here
    # from the trajectories' own tracking reports; the found rate counts found paths.
    for variant, row in rows.items():
        results = [r.result for r in comparison.runs if r.variant == variant]
        tracked = sum(r.success and r.trajectory.tracking.reached_goal
                      and r.trajectory.feasible for r in results)
        assert row["success"]["k"] == tracked and row["success"]["n"] == len(results)
        assert row["found"]["k"] == sum(r.success for r in results)

    # A found path whose closed loop fails is found but not a success, with its reason.
    run = comparison.runs[0]
    traj = run.result.trajectory
    lost = dataclasses.replace(traj, tracking=dataclasses.replace(
        traj.tracking, reached_goal=False, reason="lost the path (test)"))
    failed = dataclasses.replace(run.result, trajectory=lost)
    verdict = drivable_of(failed)
    assert verdict.found and verdict.drivable is False and not verdict.success
    assert verdict.reason == "lost the path (test)"
    assert failed.to_dict(include_path=False)["drivable"]["drivable"] is False
    mixed = Comparison(scenario, comparison.cases, [run, CaseRun(
        run.variant, run.planner, 1, failed, run.planning_margin)])
    row = mixed.rows()[0]
    assert (row["success"]["k"], row["found"]["k"], row["runs"]) == (1, 2, 2)
    assert row["not_drivable"] == ["lost the path (test)"]
    assert row["success"]["ci95_low"] == pytest.approx(wilson(1, 2)[0])


@pytest.mark.parametrize(("value", "words"), [
    ('"yes"', ["planners.hybrid_astar.planning_margin", "'yes'", "boolean"]),
    ("{ clearance = 0.1 }", ["planning_margin", "clearance", "allowed: clearance_m"]),
    ("{ step_share = 1.5 }", ["planning_margin", "step_share", "(0, 1]"]),
    ("{ clearance_m = -1.0 }", ["planning_margin", "clearance_m", ">= 0"]),
])
def test_a_bad_margin_is_one_line_naming_the_key(tmp_path: Path, value: str,
                                                 words: list[str]) -> None:
    text = GOOD + f"[planners.hybrid_astar]\nplanning_margin = {value}\n"
    with pytest.raises(ScenarioError) as err:
        load_scenario(write(tmp_path / "b.toml", text)).cases()
    message = str(err.value)
    assert "\n" not in message and "b.toml" in message
    for word in words:
        assert word in message, message
