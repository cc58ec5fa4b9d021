"""``ompl-terrain plan``: plan one scenario (a file or a bundled name) with one planner, or
straight from terrain files (``--dtm``), and write the plan's files."""

from __future__ import annotations

import argparse
import math
from contextlib import nullcontext
from pathlib import Path
from typing import TYPE_CHECKING

from ompl_terrain.cli.exit_codes import EXIT_INTERRUPTED, EXIT_NO_PATH, EXIT_OK
from ompl_terrain.cli.guards import add_guard_options
from ompl_terrain.cli.options import announce_cold_cache, apply_vehicle, key_values, out_path
from ompl_terrain.errors import OmplTerrainError
from ompl_terrain.outputs.formats import FORMATS_HELP, START_TIME_HELP, OutputChoice

if TYPE_CHECKING:
    from ompl_terrain.cli.console import Console
    from ompl_terrain.run.result import PlanResult
    from ompl_terrain.scenario.files import Scenario


def add_parser(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("plan", parents=[common], help="plan one scenario with one planner",
                       description="Plan a scenario (a file or a bundled name), or straight "
                                   "from terrain files: --dtm FILE [--dsm FILE] --start "
                                   "X,Y[,YAW_DEG] --goal X,Y (map coordinates; --frame local "
                                   "for metres from the map's south-west corner), which also "
                                   "writes the equivalent scenario.toml beside the outputs.")
    p.add_argument("scenario", nargs="?",
                   help="scenario file, or the name of a bundled scenario (or use --dtm)")
    p.add_argument("--dtm", help="terrain file: a GeoTIFF DTM or a point file "
                                 "(.xyz/.txt/.csv/.las/.laz), or a mosaic of GeoTIFF tiles "
                                 "(a .vrt, a directory, a quoted glob, a .gpkg tile index), "
                                 "instead of a scenario")
    p.add_argument("--dsm", help="GeoTIFF DSM (or mosaic) for obstacles (with --dtm)")
    p.add_argument("--crop", metavar="XMIN,YMIN,XMAX,YMAX",
                   help="read only this window of a raster --dtm (m, the map's CRS): what a "
                        "mosaic larger than the memory budget needs")
    p.add_argument("--out-of-core", action="store_true",
                   help="plan a --dtm mosaic out of core (a coarse route, then Hybrid-A* over "
                        "windows read on demand, within --memory-limit) even when it would "
                        "fit in memory; a mosaic beyond the budget is planned so anyway")
    p.add_argument("--start", metavar="X,Y[,YAW_DEG]", help="start pose (with --dtm)")
    p.add_argument("--goal", metavar="X,Y", help="goal centre (with --dtm)")
    p.add_argument("--resample-dsm", action="store_true",
                   help="resample a --dsm on another grid onto the DTM's (bilinear)")
    p.add_argument("--goal-tolerance", type=float, metavar="M",
                   help="goal radius (m, with --dtm; default 2)")
    p.add_argument("--frame", choices=("crs", "local"),
                   help="coordinates of --start/--goal (with --dtm; default crs: the map's)")
    p.add_argument("--planner-param", action="append", metavar="KEY=VALUE",
                   help="a planner parameter, e.g. heuristic=terrain (repeatable)")
    add_guard_options(p)
    p.add_argument("--planner", help="registry name (default: the scenario's first planner)")
    p.add_argument("--variant", help="scenario variant (default: the first)")
    p.add_argument("--time-limit", type=float, help="seconds (default: the scenario's)")
    p.add_argument("--seed", type=int, help="random seed (default: the scenario's)")
    p.add_argument("--out", help="output folder (default: out/SCENARIO-plan)")
    p.add_argument("--vehicle", action="append", metavar="KEY=VALUE",
                   help="override a [vehicle] key, e.g. friction_coeff=0.4, "
                        "tip_over_limit=false, profile=paper (repeatable)")
    p.add_argument("--no-figures", action="store_true",
                   help="write no PNGs (path.png, profile.png): the fastest small plans")
    p.add_argument("--no-smooth", action="store_true",
                   help="skip the trajectory (smoothing, speed profile, closed-loop check)")
    p.add_argument("--formats", metavar="NAME,...", help=FORMATS_HELP)
    p.add_argument("--start-time", metavar="ISO8601", help=START_TIME_HELP)
    p.set_defaults(func=run)


def run(args: argparse.Namespace, con: Console) -> int:
    """``plan``; in ``--dtm`` mode, errors name the options, not the scenario's keys."""
    from ompl_terrain.errors import ScenarioError
    from ompl_terrain.scenario.from_rasters import option_message

    if args.dtm is None:
        return _plan(args, con)
    try:
        return _plan(args, con)
    except ScenarioError as exc:
        raise OmplTerrainError(option_message(str(exc), _dtm_source(args))) from exc


def _plan(args: argparse.Namespace, con: Console) -> int:
    from ompl_terrain.cli.interrupt import Interrupt
    from ompl_terrain.cli.plan_files import write_plan_outputs
    from ompl_terrain.outputs.folder import output_folder
    from ompl_terrain.scenario.compare import plan_case

    if args.dtm is not None and args.scenario is None:
        from ompl_terrain.cli.mosaic_plan import out_of_core, run_out_of_core

        if out_of_core(args):
            return run_out_of_core(args, con, summary_lines)
    formats = OutputChoice.parse(args.formats, args.start_time)  # (bad input before planning)
    scenario, scenario_text = _plan_scenario(args)
    case = scenario.case(args.variant)
    planner = args.planner or (case.planners[0].name if case.planners else "hybrid_astar")
    inputs = (args.dtm, args.dsm, args.scenario)
    # A bad --out fails before planning; a folder made for a run that fails goes again.
    with output_folder(out_path(args.out, scenario.name, "plan"), inputs=inputs) as out:
        announce_cold_cache(con)
        con.note(f"planning {scenario.name} with {planner} (Ctrl-C: stop, keep the best path)")
        limit = args.time_limit or next((p.time_limit_s for p in case.planners
                                         if p.name == planner), None)
        watch = getattr(args, "memory_watch", None)
        with Interrupt() as interrupt, con.live(planner, limit) as update, \
                (nullcontext() if watch is None else watch.deferred()):
            result = plan_case(scenario, case, planner, seed=args.seed,
                               time_limit_s=args.time_limit,
                               should_stop=interrupt.requested if watch is None else
                               lambda: interrupt.requested() or watch.requested(),
                               smooth=not args.no_smooth, progress=con.plan_progress(update))
        written = write_plan_outputs(out, scenario, case, result, scenario_text,
                                     figures=not args.no_figures, formats=formats)
    con.out(f"scenario       {scenario.name} [{case.variant}]")
    for line in summary_lines(result):
        con.out(line)
    con.out(f"wrote          {', '.join(str(p) for p in written)}")
    for line in formats.skipped(scenario.terrain()) if result.x is not None else ():
        con.out(f"skipped        {line}")
    if interrupt.fired:
        return EXIT_INTERRUPTED
    return EXIT_OK if result.success else EXIT_NO_PATH


def _plan_scenario(args: argparse.Namespace) -> tuple[Scenario, str | None]:
    """The scenario ``plan`` runs, and the text of its scenario file when it was built from
    ``--dtm`` and the pose options (None for a scenario file)."""
    from ompl_terrain.scenario.files import load_scenario, scenario_from_dict
    from ompl_terrain.scenario.from_rasters import (
        parse_crop,
        parse_pose,
        scenario_tables,
        scenario_toml,
    )

    file_options = {"--dsm": args.dsm, "--start": args.start, "--goal": args.goal,
                    "--frame": args.frame, "--goal-tolerance": args.goal_tolerance,
                    "--resample-dsm": args.resample_dsm or None, "--crop": args.crop}
    if args.dtm is None:
        given = [name for name, value in file_options.items() if value is not None]
        if args.scenario is None:
            raise OmplTerrainError("plan needs a scenario (a file or a bundled name), or "
                                   "--dtm FILE --start X,Y[,YAW_DEG] --goal X,Y")
        if given:
            raise OmplTerrainError(f"{', '.join(given)} go with --dtm, not with a scenario "
                                   f"file ({args.scenario})")
        scenario = load_scenario(args.scenario)
        apply_vehicle(scenario, args.vehicle)
        if args.planner_param:
            planner = args.planner or (scenario.case(args.variant).planners[0].name)
            tables = scenario.raw.setdefault("planners", {})
            tables[planner] = {**tables.get(planner, {}),
                               **key_values(args.planner_param, "--planner-param")}
        return scenario, None
    if args.scenario is not None:
        raise OmplTerrainError(f"give a scenario ({args.scenario}) or --dtm, not both")
    if args.start is None or args.goal is None:
        raise OmplTerrainError("--dtm needs --start X,Y[,YAW_DEG] and --goal X,Y")
    raw = scenario_tables(
        args.dtm, parse_pose(args.start, "--start", with_yaw=True),
        parse_pose(args.goal, "--goal", with_yaw=False), dsm=args.dsm,
        frame=args.frame or "crs", goal_tolerance_m=args.goal_tolerance,
        vehicle=key_values(args.vehicle), planner=args.planner or "hybrid_astar",
        planner_params=key_values(args.planner_param, "--planner-param"),
        time_limit_s=args.time_limit, resample_dsm=args.resample_dsm,
        crop=None if args.crop is None else parse_crop(args.crop))
    scenario = scenario_from_dict(raw, _dtm_source(args))
    scenario.cases()  # every value checked now, before any loading or planning
    return scenario, scenario_toml(raw)


def _dtm_source(args: argparse.Namespace) -> Path:
    """The (never written) scenario file a ``plan --dtm`` run's scenario is named by."""
    return Path(args.dtm).with_suffix(".scenario.toml")


def summary_lines(result: PlanResult) -> list[str]:
    """The run's summary as the ``plan`` command prints it, one measure a line."""
    def f(v: float | None, unit: str, digits: int = 2) -> str:
        return "-" if v is None else f"{v:.{digits}f} {unit}"

    return [
        f"planner        {result.planner} (seed {result.seed})",
        f"status         {result.status}: {result.reason}",
        f"travel time    {f(result.resim_travel_time_s, 's')} (re-simulated; planner "
        f"{f(result.travel_time_s, 's')})",
        f"path length    {f(result.path_length_2d_m, 'm', 1)} 2D, "
        f"{f(result.path_length_3d_m, 'm', 1)} 3D",
        f"pitch          {f(result.max_pitch_up_deg, 'deg', 1)} up, "
        f"{f(result.max_pitch_down_deg, 'deg', 1)} down; roll {f(result.max_roll_deg, 'deg', 1)}",
        f"envelope       lateral {f(result.max_lateral_accel_m_s2, 'm/s2', 2)}, traction margin "
        f"{f(result.min_traction_margin, '', 2)}, wheel load "
        f"{f(result.min_wheel_load_fraction, '', 2)}",
        "clearance      " + (
            "no obstacle within 20 m of the body" if result.min_clearance_m == math.inf else
            f"{f(result.min_clearance_m, 'm', 2)} between the body and the nearest obstacle"),
        *([] if not result.surfaces else [
            "surfaces       " + ", ".join(
                f"{name.replace('_', ' ')} {c['distance_m']:.0f} m / {c['time_s']:.1f} s"
                for name, c in sorted(result.surfaces.items(),
                                      key=lambda item: -item[1]["distance_m"]))]),
        f"compute time   {f(result.compute_time_s, 's', 3)} (limit {result.time_limit_s:g} s)",
        f"nodes          {result.expanded_nodes if result.expanded_nodes is not None else '-'} "
        f"expanded, {result.graph_vertices if result.graph_vertices is not None else '-'} "
        f"graph vertices",
        f"re-sim         max deviation {f(result.max_deviation_m, 'm', 3)}",
        *_trajectory_lines(result),
    ]


def _trajectory_lines(result: PlanResult) -> list[str]:
    traj = result.trajectory
    if traj is None:
        return []
    tr = traj.tracking
    check = "not run" if tr is None else (
        f"passed: reached the goal at {tr.arrival_time_s:.1f} s, cross-track max "
        f"{tr.max_cross_track_m:.2f} m, RMS {tr.rms_cross_track_m:.2f} m" if traj.passed
        else f"FAILED: {traj.reason or tr.reason}")
    return [f"trajectory     {traj.travel_time_s:.1f} s on the smoothed path "
            f"({traj.stats.get('pieces', 0)} pieces, "
            f"{traj.stats.get('smoothing_fallbacks', 0)} kept unsmoothed)",
            f"tracking       {check}"]
