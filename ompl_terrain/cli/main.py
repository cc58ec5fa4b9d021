"""The ``ompl-terrain`` command: plan, compare, list scenarios and planners, convert terrain.

Exit codes: 0 success, 1 no path found, 2 bad input (a one-line error naming the problem;
the traceback only with ``--verbose``).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import traceback
from collections.abc import Iterator, Sequence
from contextlib import contextmanager, nullcontext
from pathlib import Path
from typing import Any

from ompl_terrain import installed_version
from ompl_terrain.cli.console import Console
from ompl_terrain.errors import OmplTerrainError
from ompl_terrain.outputs import formats as outputs
from ompl_terrain.outputs.formats import OutputChoice

EXIT_OK = 0
EXIT_NO_PATH = 1
EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 3
EXIT_INTERRUPTED = 130


class _Interrupt:
    """While active, the first Ctrl-C (SIGINT) asks the planner to stop and return what it
    has (its best path so far, in Hybrid-A*'s anytime mode); a second one aborts at once."""

    def __init__(self) -> None:
        self.fired = False
        self._previous: Any = None

    def requested(self) -> bool:
        return self.fired

    def _handle(self, signum: int, frame: Any) -> None:
        if self.fired:
            raise KeyboardInterrupt
        self.fired = True
        print("\nompl-terrain: interrupted: stopping the planner, keeping its best path "
              "(Ctrl-C again aborts)", file=sys.stderr)

    def __enter__(self) -> _Interrupt:
        import signal

        self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        import signal

        signal.signal(signal.SIGINT, self._previous)


def _minutes(seconds: float) -> str:
    return f"{seconds / 60.0:.1f} min" if seconds >= 90.0 else f"{seconds:.0f} s"


def _out_path(arg: str | None, scenario_name: str, command: str) -> Path:
    """The output folder: ``--out``, else ``out/SCENARIO-COMMAND``."""
    return Path(arg) if arg else Path("out") / f"{scenario_name}-{command}"


PLAN_OUTPUTS = ("summary.json", *outputs.FORMAT_FILES, "profile.png", "path.png", "scenario.toml")
"""The files ``plan`` writes: each run replaces the whole set (a run without a path leaves
no path files of an earlier run behind)."""


def _summary_lines(result: Any) -> list[str]:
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


def _trajectory_lines(result: Any) -> list[str]:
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


def _write_plan_outputs(out: Path, scenario: Any, case: Any, result: Any,
                        scenario_text: str | None = None, figures: bool = True,
                        formats: OutputChoice | None = None) -> list[Path]:
    """Write the run's outputs into a fresh folder inside ``out``, then replace ``out``'s
    previous set with them (:func:`ompl_terrain.outputs.folder.commit`): the folder never mixes
    two runs, and a failure leaves the previous set whole and no new summary."""
    import shutil

    from ompl_terrain.outputs.folder import commit, staging_folder

    staging = staging_folder(out)
    try:
        try:
            names = [p.name for p in _write_plan_files(staging, scenario, case, result,
                                                       figures, formats)]
            if scenario_text is not None:  # the run's scenario, to repeat or edit it
                from ompl_terrain.outputs.files import atomic_write

                names.append(atomic_write(staging / "scenario.toml",
                                          lambda fh: fh.write(scenario_text)).name)
        except OSError as exc:  # (name the output folder, not the staging folder)
            raise OmplTerrainError(f"cannot write the outputs into {out}: "
                                   f"{exc.strerror or exc} (nothing was written)") from exc
        commit(staging, out, names, PLAN_OUTPUTS)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return [out / name for name in names]


def _write_plan_files(out: Path, scenario: Any, case: Any, result: Any,
                      figures: bool = True, formats: OutputChoice | None = None
                      ) -> list[Path]:
    from ompl_terrain.outputs.formats import write_plan_files

    terrain = scenario.terrain()
    written = write_plan_files(out, result, terrain, {"scenario": scenario.name, "variant":
                               case.variant, "result": result.to_dict(include_path=False)},
                               case.start, case.goal, formats or OutputChoice())
    if not figures:  # (matplotlib and the two PNGs are most of a small plan's process time)
        return written
    from ompl_terrain.outputs.figures import path_figure, profile_figure

    if result.x is not None:
        profile_figure(result, path=out / "profile.png")
        written.append(out / "profile.png")
    path_figure(terrain, [result], start=case.start, goal=case.goal[:2],
                expanded_xy=result.stats.get("_expanded_xy"),
                title=f"{scenario.name} [{case.variant}] — {result.planner}: {result.status}",
                path=out / "path.png", vehicle=case.vehicle)
    written.append(out / "path.png")
    return written


def _vehicle_overrides(items: list[str] | None, option: str = "--vehicle") -> dict[str, Any]:
    """``KEY=VALUE`` pairs of ``--vehicle`` (or ``option``), each VALUE read as a TOML value
    (``0.4``, ``false``, ``"paper"``; a bare word is a string)."""
    import tomllib

    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise OmplTerrainError(f"{option} expects KEY=VALUE, got {item!r}")
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        out[key.strip()] = value
    return out


def _apply_vehicle(scenario: Any, items: list[str] | None) -> None:
    """Merge ``--vehicle`` overrides into the scenario's ``[vehicle]`` table (checked when the
    cases are built: a bad key or value names itself)."""
    overrides = _vehicle_overrides(items)
    if overrides:
        scenario.raw["vehicle"] = {**scenario.raw.get("vehicle", {}), **overrides}
        scenario.cases()  # validate now, before any planning


def _plan_scenario(args: argparse.Namespace) -> tuple[Any, str | None]:
    """The scenario ``plan`` runs, and the text of its scenario file when it was built from
    ``--dtm`` and the pose options (None for a scenario file)."""
    from ompl_terrain.scenario.files import load_scenario, scenario_from_dict
    from ompl_terrain.scenario.from_rasters import parse_pose, scenario_tables, scenario_toml

    file_options = {"--dsm": args.dsm, "--start": args.start, "--goal": args.goal,
                    "--frame": args.frame, "--goal-tolerance": args.goal_tolerance,
                    "--resample-dsm": args.resample_dsm or None}
    if args.dtm is None:
        given = [name for name, value in file_options.items() if value is not None]
        if args.scenario is None:
            raise OmplTerrainError("plan needs a scenario (a file or a bundled name), or "
                                   "--dtm FILE --start X,Y[,YAW_DEG] --goal X,Y")
        if given:
            raise OmplTerrainError(f"{', '.join(given)} go with --dtm, not with a scenario "
                                   f"file ({args.scenario})")
        scenario = load_scenario(args.scenario)
        _apply_vehicle(scenario, args.vehicle)
        if args.planner_param:
            planner = args.planner or (scenario.case(args.variant).planners[0].name)
            tables = scenario.raw.setdefault("planners", {})
            tables[planner] = {**tables.get(planner, {}),
                               **_vehicle_overrides(args.planner_param, "--planner-param")}
        return scenario, None
    if args.scenario is not None:
        raise OmplTerrainError(f"give a scenario ({args.scenario}) or --dtm, not both")
    if args.start is None or args.goal is None:
        raise OmplTerrainError("--dtm needs --start X,Y[,YAW_DEG] and --goal X,Y")
    raw = scenario_tables(
        args.dtm, parse_pose(args.start, "--start", with_yaw=True),
        parse_pose(args.goal, "--goal", with_yaw=False), dsm=args.dsm,
        frame=args.frame or "crs", goal_tolerance_m=args.goal_tolerance,
        vehicle=_vehicle_overrides(args.vehicle), planner=args.planner or "hybrid_astar",
        planner_params=_vehicle_overrides(args.planner_param, "--planner-param"),
        time_limit_s=args.time_limit, resample_dsm=args.resample_dsm)
    scenario = scenario_from_dict(raw, _dtm_source(args))
    scenario.cases()  # every value checked now, before any loading or planning
    return scenario, scenario_toml(raw)


def _dtm_source(args: argparse.Namespace) -> Path:
    """The (never written) scenario file a ``plan --dtm`` run's scenario is named by."""
    return Path(args.dtm).with_suffix(".scenario.toml")


def _announce_cold_cache(con: Console) -> None:
    """Say once, on stderr, when this run starts by compiling the kernels."""
    from ompl_terrain.run.precompile import cold_cache_notice

    if not con.quiet and (notice := cold_cache_notice()) is not None:
        print(f"ompl-terrain: {notice}", file=sys.stderr)


def cmd_plan(args: argparse.Namespace, con: Console) -> int:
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
    from ompl_terrain.outputs.folder import output_folder
    from ompl_terrain.scenario.compare import plan_case

    formats = OutputChoice.parse(args.formats, args.start_time)  # (bad input before planning)
    scenario, scenario_text = _plan_scenario(args)
    case = scenario.case(args.variant)
    planner = args.planner or (case.planners[0].name if case.planners else "hybrid_astar")
    inputs = (args.dtm, args.dsm, args.scenario)
    # A bad --out fails before planning; a folder made for a run that fails goes again.
    with output_folder(_out_path(args.out, scenario.name, "plan"), inputs=inputs) as out:
        _announce_cold_cache(con)
        con.note(f"planning {scenario.name} with {planner} (Ctrl-C: stop, keep the best path)")
        limit = args.time_limit or next((p.time_limit_s for p in case.planners
                                         if p.name == planner), None)
        watch = getattr(args, "memory_watch", None)
        with _Interrupt() as interrupt, con.live(planner, limit) as update, \
                (nullcontext() if watch is None else watch.deferred()):
            result = plan_case(scenario, case, planner, seed=args.seed,
                               time_limit_s=args.time_limit,
                               should_stop=interrupt.requested if watch is None else
                               lambda: interrupt.requested() or watch.requested(),
                               smooth=not args.no_smooth, progress=con.plan_progress(update))
        written = _write_plan_outputs(out, scenario, case, result, scenario_text,
                                      figures=not args.no_figures, formats=formats)
    con.out(f"scenario       {scenario.name} [{case.variant}]")
    for line in _summary_lines(result):
        con.out(line)
    con.out(f"wrote          {', '.join(str(p) for p in written)}")
    for line in formats.skipped(scenario.terrain()) if result.x is not None else ():
        con.out(f"skipped        {line}")
    if interrupt.fired:
        return EXIT_INTERRUPTED
    return EXIT_OK if result.success else EXIT_NO_PATH


def cmd_compare(args: argparse.Namespace, con: Console) -> int:
    from ompl_terrain.scenario.files import load_scenario

    scenario = load_scenario(args.scenario)
    _apply_vehicle(scenario, args.vehicle)
    planners = None
    if args.planners is not None:
        planners = [p.strip() for p in args.planners.split(",") if p.strip()]
        if not planners:
            raise OmplTerrainError(f"--planners names no planner: {args.planners!r}")
    if args.runs is not None and args.runs < 1:
        raise OmplTerrainError(f"--runs must be >= 1, got {args.runs}")
    from ompl_terrain.outputs.folder import output_folder

    with output_folder(_out_path(args.out, scenario.name, "compare"),
                       inputs=(args.scenario,)) as out:
        _announce_cold_cache(con)
        return _compare_into(out, scenario, planners, args, con)


def _compare_into(out: Path, scenario: Any, planners: list[str] | None,
                  args: argparse.Namespace, con: Console) -> int:
    from ompl_terrain.outputs.figures import path_figure
    from ompl_terrain.outputs.files import write_json
    from ompl_terrain.scenario.compare import compare

    cases = scenario.cases(planners, args.time_limit)
    n_runs = args.runs or scenario.runs
    total = sum(len(c.planners) for c in cases) * n_runs
    budget_s = sum(p.time_limit_s for c in cases for p in c.planners) * n_runs
    con.out(f"compare {scenario.name}: {total} runs, at most {budget_s:.0f} s of planning "
            f"({_minutes(budget_s)}, the sum of the time limits) plus re-simulation")
    with con.live(f"0/{total} runs", total) as update:
        finished = [0]

        def run_done(done: int, total_runs: int, label: str) -> None:
            finished[0] = done
            update(completed=done, description=f"{done}/{total_runs} runs: {label}")
            con.run_done(done, total_runs, label)

        def planning(p: Any) -> None:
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


def cmd_scenarios(args: argparse.Namespace, con: Console) -> int:
    from ompl_terrain.scenario.files import bundled_scenarios

    bundled, examples = bundled_scenarios(), bundled_scenarios("examples")
    width = max(map(len, [*bundled, *examples]), default=0)
    for name, desc in bundled.items():
        print(f"{name:{width}s}  {desc}")
    if examples:
        print("\nreal-data examples (they read $OMPL_TERRAIN_DATA):")
        for name, desc in examples.items():
            print(f"{name:{width}s}  {desc}")
    return EXIT_OK


def cmd_planners(args: argparse.Namespace, con: Console) -> int:
    from ompl_terrain.planners.registry import available_planners

    for info in available_planners(include_unavailable=True):
        print(str(info))
    return EXIT_OK


def cmd_terrain(args: argparse.Namespace, con: Console) -> int:
    import json

    from ompl_terrain.outputs.folder import check_output_file
    from ompl_terrain.terrain.loaders import load_terrain
    from ompl_terrain.terrain.plot import plot_terrain, save_figure
    from ompl_terrain.terrain.raster import write_geotiff

    inputs = (args.source, args.dsm, args.surfaces)
    target = png = None
    if args.out:  # checked before any loading: never onto an input, nor over a file
        target = check_output_file(args.out, "--out", inputs, overwrite=args.overwrite)
        png = check_output_file(target.with_suffix(".png"), "--out's hillshade", inputs,
                                overwrite=True)
    options: dict[str, Any] = {"obstacle_tolerance_m": args.obstacle_tolerance,
                               "inflation_radius_m": args.inflation}
    if args.resolution is not None:
        options["resolution_m"] = args.resolution
    if args.resample_dsm:
        options["resample_dsm"] = True
    try:
        terrain = load_terrain(args.source, dsm=args.dsm, **options)
    except OmplTerrainError as exc:  # (the library's option, in the command's words)
        raise OmplTerrainError(str(exc).replace("Pass resample_dsm=True",
                                                "Pass --resample-dsm")) from exc
    stats = terrain.statistics()
    if Path(args.source).suffix.lower() in (".tif", ".tiff"):
        from ompl_terrain.terrain.raster import raster_info

        info = raster_info(args.source)
        stats["vertical"] = {"unit": info["vertical_unit"] or "m (assumed)",
                             "scale": info["scale"], "offset": info["offset"],
                             "dtype": info["dtype"]}
    if args.surfaces:
        from ompl_terrain.terrain.surfaces import load_surfaces, parse_mapping

        mapping = parse_mapping(args.surface_map) if args.surface_map else None
        layer, water = load_surfaces(args.surfaces, terrain, mapping=mapping,
                                     obstacle_tolerance_m=args.obstacle_tolerance)
        stats["surfaces"] = {"source": str(args.surfaces),
                             "shares": layer.shares(terrain.valid),
                             "open_water_cells": int((water & terrain.valid).sum()),
                             "classes": {c.name: {"rolling_resistance_coeff":
                                                  c.rolling_resistance_coeff,
                                                  "friction_coeff": c.friction_coeff,
                                                  "speed_cap_m_s": c.speed_cap_m_s
                                                  if math.isfinite(c.speed_cap_m_s) else None}
                                         for c in layer.classes}}
    con.out(json.dumps(stats, indent=2))
    if target is not None and png is not None:
        # Only where --out says: the GeoTIFF, and its hillshade PNG beside it.
        write_geotiff(terrain, target)
        con.out(f"wrote {target}")
        ax = plot_terrain(terrain)
        save_figure(ax.figure, png)
        con.out(f"wrote {png}")
    return EXIT_OK


def cmd_compile(args: argparse.Namespace, con: Console) -> int:
    import os

    from ompl_terrain.run.precompile import compile_all, default_jobs, step_count

    jobs = default_jobs() if args.jobs is None else args.jobs
    if jobs < 1:
        raise OmplTerrainError(f"--jobs must be >= 1, got {jobs}")
    t0, cpu0 = time.perf_counter(), os.times()
    con.note(f"compiling the kernels into numba's cache, {jobs} process"
             f"{'es' * (jobs != 1)} (once per install) ...")
    with con.live("compiling", step_count()) as update:
        finished = 0

        def report(name: str, cpu_s: float) -> None:
            nonlocal finished
            finished += 1
            update(completed=finished, description=f"compiled {name}")
            con.detail(f"compiled {name:40s} {cpu_s:6.1f} s CPU")

        steps = compile_all(report=report, jobs=jobs)
    cpu1 = os.times()
    cpu_s = sum(getattr(cpu1, f) - getattr(cpu0, f)
                for f in ("user", "system", "children_user", "children_system"))
    con.out(f"compiled the kernels of {len(steps)} steps in {time.perf_counter() - t0:.1f} s "
            f"({cpu_s:.1f} s CPU, {jobs} process{'es' * (jobs != 1)}); later runs load them "
            f"from the cache")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ompl-terrain",
        description="Near time-optimal planning for a 4WD vehicle over terrain, with OMPL.",
        epilog="Exit codes: 0 success, 1 no path found, 2 bad input, 3 internal error (please "
               "report it), 130 interrupted.")
    parser.add_argument("--version", action="version",
                        version=f"ompl-terrain {installed_version()}")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    common.add_argument("-v", "--verbose", action="store_true",
                        help="a line per run, tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("plan", parents=[common], help="plan one scenario with one planner",
                       description="Plan a scenario (a file or a bundled name), or straight "
                                   "from terrain files: --dtm FILE [--dsm FILE] --start "
                                   "X,Y[,YAW_DEG] --goal X,Y (map coordinates; --frame local "
                                   "for metres from the map's south-west corner), which also "
                                   "writes the equivalent scenario.toml beside the outputs.")
    p.add_argument("scenario", nargs="?",
                   help="scenario file, or the name of a bundled scenario (or use --dtm)")
    p.add_argument("--dtm", help="terrain file: a GeoTIFF DTM or a point file "
                                 "(.xyz/.txt/.csv/.las/.laz), instead of a scenario")
    p.add_argument("--dsm", help="GeoTIFF DSM for obstacles (with --dtm)")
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
    _add_guard_options(p)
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
    p.add_argument("--formats", metavar="NAME,...", help=outputs.FORMATS_HELP)
    p.add_argument("--start-time", metavar="ISO8601", help=outputs.START_TIME_HELP)
    p.set_defaults(func=cmd_plan)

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
    _add_guard_options(c)
    c.set_defaults(func=cmd_compare)

    s = sub.add_parser("scenarios", parents=[common], help="list the bundled scenarios")
    s.set_defaults(func=cmd_scenarios)
    pl = sub.add_parser("planners", parents=[common],
                        help="list registered planners (and unavailable ones, with why)")
    pl.set_defaults(func=cmd_planners)

    t = sub.add_parser("terrain", parents=[common],
                       help="convert points or rasters into a map; print its statistics")
    t.add_argument("source", help="GeoTIFF DTM, or a point file (.xyz/.txt/.csv/.las/.laz)")
    t.add_argument("--dsm", help="GeoTIFF DSM for obstacles")
    t.add_argument("--out", metavar="FILE.tif",
                   help="write the map as a GeoTIFF, and a hillshade PNG beside it (folders "
                        "are created; without --out nothing is written)")
    t.add_argument("--overwrite", action="store_true",
                   help="replace an existing --out file (never one of the inputs)")
    t.add_argument("--resample-dsm", action="store_true",
                   help="resample a --dsm on another grid onto the DTM's (bilinear)")
    t.add_argument("--resolution", type=float, help="grid resolution for points (m)")
    t.add_argument("--obstacle-tolerance", type=float, default=0.5,
                   help="DSM - DTM above this is an obstacle (m, default 0.5)")
    t.add_argument("--inflation", type=float, default=0.0,
                   help="grow obstacles by this radius (m, default 0)")
    t.add_argument("--surfaces", metavar="SOURCE",
                   help="classify the ground and print each class's share: 'heights' (DSM - "
                        "DTM between 0.1 m and the obstacle tolerance is low vegetation), a "
                        ".las/.laz file (ASPRS codes) or a land-cover .tif (with "
                        "--surface-map); a scenario's [surfaces] table plans on them")
    t.add_argument("--surface-map", metavar="CODE=CLASS,...",
                   help="codes of the --surfaces file to classes, e.g. 1=road,5=mud")
    t.set_defaults(func=cmd_terrain)

    k = sub.add_parser("compile", parents=[common],
                       help="compile every planning kernel into numba's cache (the install "
                            "commands run it: the first plan then starts warm)")
    k.add_argument("--jobs", type=int, default=None,
                   help="worker processes compiling at once (default: one per core, at most "
                        "2; 1: all in this process)")
    k.set_defaults(func=cmd_compile)

    from ompl_terrain.bench.cli import add_bench_commands

    add_bench_commands(sub, common)
    return parser


def _add_guard_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--strict", action="store_true",
                   help="treat terrain warnings (a DSM that adds no obstacle or covers too "
                        "little of the DTM, implausible elevations) as errors")
    p.add_argument("--memory-limit", type=float, metavar="MB",
                   help="stop a run whose resident memory grows more than this beyond the "
                        "process's size at the start (an error, exit 2, not a crash)")


@contextmanager
def _guards(args: argparse.Namespace) -> Iterator[None]:
    """``--strict`` (terrain warnings raise) and ``--memory-limit`` (a watchdog on the
    resident memory) for the block; terrain warnings printed as one line each."""
    import warnings

    from ompl_terrain.errors import MemoryLimitError, TerrainWarning
    from ompl_terrain.resources import rss_limit

    limit = getattr(args, "memory_limit", None)
    if limit is not None and not 0 < limit < math.inf:
        raise OmplTerrainError(f"--memory-limit must be > 0 MB (and finite), got {limit:g}")
    formatting = warnings.formatwarning  # (catch_warnings does not restore it)
    with warnings.catch_warnings(), rss_limit(limit) as watch:
        args.memory_watch = watch  # (planning blocks defer its error: RssWatch.deferred)
        warnings.formatwarning = _format_warning
        if getattr(args, "strict", False):
            warnings.simplefilter("error", TerrainWarning)
        try:
            yield
        except TerrainWarning as exc:
            raise OmplTerrainError(f"{exc} (an error under --strict)") from exc
        except MemoryError as exc:  # an allocation the system refused outright
            raise OmplTerrainError(f"out of memory ({' '.join(str(exc).split())[:200]})") \
                from exc
        except BaseException as exc:  # however a caller wrapped the watchdog's error
            if watch is not None and watch.exceeded:
                raise MemoryLimitError(watch.message()) from exc
            raise
        finally:
            warnings.formatwarning = formatting


def _format_warning(message: Warning | str, category: type[Warning], filename: str,
                    lineno: int, line: str | None = None) -> str:
    """A warning as one line, ``ompl-terrain: warning: ...`` (not Python's ``file:line:``
    form with a line of the package's source)."""
    return f"ompl-terrain: warning: {' '.join(str(message).split())}\n"


def _option_bounds(args: argparse.Namespace) -> str | None:
    """What is wrong with ``--time-limit`` or ``--seed``, naming the option; None if fine."""
    from ompl_terrain.scenario.files import MAX_SEED, MAX_TIME_LIMIT_S

    limit = getattr(args, "time_limit", None)
    if limit is not None and not 0.0 < limit <= MAX_TIME_LIMIT_S:
        return f"--time-limit must be > 0 s and at most {MAX_TIME_LIMIT_S:g} s, got {limit:g}"
    seed = getattr(args, "seed", None)
    if seed is not None and not 0 <= seed <= MAX_SEED:
        return f"--seed must be an integer in [0, {MAX_SEED}], got {seed}"
    return None


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    con = Console(getattr(args, "quiet", False), getattr(args, "verbose", False))
    problem = _option_bounds(args)
    if problem:
        print(f"ompl-terrain: error: {problem}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        with _guards(args):
            return int(args.func(args, con))
    except (OmplTerrainError, OSError) as exc:  # OSError: e.g. --out names a file
        if con.verbose:
            traceback.print_exc()
        print(f"ompl-terrain: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("ompl-terrain: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # a bug, not bad input: say so, and keep exit 1 for "no path"
        if con.verbose:
            traceback.print_exc()
        print(f"ompl-terrain: internal error: {type(exc).__name__}: {exc} (please report it, "
              f"with the command; --verbose shows the traceback)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
