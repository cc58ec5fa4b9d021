"""``ompl-terrain compare``: every planner and variant of a scenario, side by side, with
``compare.txt``, ``compare.json`` and the paths' figures."""

from __future__ import annotations

import argparse
from contextlib import nullcontext
from pathlib import Path
from typing import TYPE_CHECKING

from ompl_terrain.cli.exit_codes import EXIT_NO_PATH, EXIT_OK
from ompl_terrain.cli.guards import add_guard_options
from ompl_terrain.cli.options import announce_cold_cache, apply_vehicle, minutes, out_path
from ompl_terrain.errors import OmplTerrainError

if TYPE_CHECKING:
    from ompl_terrain.cli.console import Console
    from ompl_terrain.run.progress import PlanProgress
    from ompl_terrain.scenario.files import Scenario


def add_parser(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    c = sub.add_parser("compare", parents=[common],
                       help="every planner and variant of a scenario, side by side")
    c.add_argument("scenario")
    c.add_argument("--planners", help="comma-separated registry names")
    c.add_argument("--runs", type=int, help="seeded runs per planner")
    c.add_argument("--time-limit", type=float, help="seconds per run")
    c.add_argument("--out", help="output folder (default: out/SCENARIO-compare)")
    c.add_argument("--vehicle", action="append", metavar="KEY=VALUE",
                   help="override a [vehicle] key (repeatable; see plan --help)")
    c.add_argument("--no-smooth", action="store_true",
                   help="skip the trajectories (smoothing, speed profile, closed-loop check)")
    add_guard_options(c)
    c.set_defaults(func=run)


def run(args: argparse.Namespace, con: Console) -> int:
    from ompl_terrain.outputs.folder import output_folder
    from ompl_terrain.scenario.files import load_scenario

    scenario = load_scenario(args.scenario)
    apply_vehicle(scenario, args.vehicle)
    planners = None
    if args.planners is not None:
        planners = [p.strip() for p in args.planners.split(",") if p.strip()]
        if not planners:
            raise OmplTerrainError(f"--planners names no planner: {args.planners!r}")
    if args.runs is not None and args.runs < 1:
        raise OmplTerrainError(f"--runs must be >= 1, got {args.runs}")
    with output_folder(out_path(args.out, scenario.name, "compare"),
                       inputs=(args.scenario,)) as out:
        announce_cold_cache(con)
        return _compare_into(out, scenario, planners, args, con)


def _compare_into(out: Path, scenario: Scenario, planners: list[str] | None,
                  args: argparse.Namespace, con: Console) -> int:
    from ompl_terrain.outputs.figures import path_figure
    from ompl_terrain.outputs.files import write_json
    from ompl_terrain.scenario.compare import compare

    cases = scenario.cases(planners, args.time_limit)
    n_runs = args.runs or scenario.runs
    total = sum(len(c.planners) for c in cases) * n_runs
    budget_s = sum(p.time_limit_s for c in cases for p in c.planners) * n_runs
    con.out(f"compare {scenario.name}: {total} runs, at most {budget_s:.0f} s of planning "
            f"({minutes(budget_s)}, the sum of the time limits) plus re-simulation")
    with con.live(f"0/{total} runs", total) as update:
        finished = [0]

        def run_done(done: int, total_runs: int, label: str) -> None:
            finished[0] = done
            update(completed=done, description=f"{done}/{total_runs} runs: {label}")
            con.run_done(done, total_runs, label)

        def planning(p: PlanProgress) -> None:
            update(completed=finished[0] + min(p.elapsed_s / p.time_limit_s, 1.0),
                   description=f"{finished[0] + 1}/{total} runs: {p.line()}")

        watch = getattr(args, "memory_watch", None)
        with nullcontext() if watch is None else watch.deferred():
            comparison = compare(scenario, planners=planners, runs=args.runs,
                                 time_limit_s=args.time_limit, progress=run_done,
                                 smooth=not args.no_smooth, plan_progress=planning,
                                 should_stop=None if watch is None else watch.requested)
    table = comparison.table()
    con.out(f"scenario {scenario.name}: {len(comparison.runs)} runs")
    con.out(table)
    write_json({"scenario": scenario.name, "rows": comparison.rows(),
                "runs": [{"variant": r.variant, "planner": r.planner, "run": r.run,
                          **r.result.to_dict(include_path=False)} for r in comparison.runs]},
               out / "compare.json")
    (out / "compare.txt").write_text(table + "\n")
    best = comparison.best_results()
    written = [out / "compare.json", out / "compare.txt"]
    for case in comparison.cases:
        results = [r for (variant, _), r in best.items() if variant == case.variant]
        name = f"paths-{case.variant}.png" if len(comparison.cases) > 1 else "paths.png"
        path_figure(scenario.terrain(), results, start=case.start, goal=case.goal[:2],
                    colour_by_speed=False, title=f"{scenario.name} [{case.variant}]",
                    path=out / name)
        written.append(out / name)
    if len(comparison.cases) > 1:  # and one figure with every variant's planners
        first = comparison.cases[0]
        path_figure(scenario.terrain(), list(best.values()), start=first.start,
                    goal=first.goal[:2], colour_by_speed=False, title=scenario.name,
                    labels=[f"{v}: {p} ({r.status})" for (v, p), r in best.items()],
                    path=out / "paths.png")
        written.append(out / "paths.png")
    con.out(f"wrote {', '.join(str(p) for p in written)}")
    return EXIT_OK if any(r.result.success for r in comparison.runs) else EXIT_NO_PATH
