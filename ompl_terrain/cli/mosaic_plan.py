"""``ompl-terrain plan --dtm MOSAIC`` out of core: when the mosaic is larger than the memory
budget (or with ``--out-of-core``), plan with :mod:`ompl_terrain.run.mosaic_plan` (a coarse
route, then Hybrid-A* over windows read on demand) and write the plan's files in map
coordinates."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from ompl_terrain.cli.exit_codes import EXIT_NO_PATH, EXIT_OK
from ompl_terrain.cli.options import announce_cold_cache, key_values, out_path
from ompl_terrain.errors import OmplTerrainError

if TYPE_CHECKING:
    from ompl_terrain.cli.console import Console
    from ompl_terrain.run.mosaic_plan import MosaicPlan
    from ompl_terrain.run.result import PlanResult

DEFAULT_TIME_LIMIT_S = 60.0
"""Time limit of each fine search (s) when ``--time-limit`` is not given."""


def out_of_core(args: argparse.Namespace) -> bool:
    """Whether ``plan --dtm`` plans out of core: ``--out-of-core``, or a mosaic (without
    ``--crop``) whose whole map would exceed the cell budget or the memory budget."""
    if getattr(args, "out_of_core", False):
        return True
    from ompl_terrain.terrain.budget import BYTES_PER_CELL, default_cell_budget
    from ompl_terrain.terrain.memory_limit import memory_limit_bytes
    from ompl_terrain.terrain.mosaic import is_mosaic_source, open_mosaic

    if args.crop is not None or not is_mosaic_source(args.dtm):
        return False
    try:
        mosaic = open_mosaic(args.dtm, "DTM")
    except OmplTerrainError:  # (the usual path reports it, in the options' words)
        return False
    budget = min(default_cell_budget(), memory_limit_bytes(args.memory_limit) // BYTES_PER_CELL)
    return mosaic.width * mosaic.height > budget


def run_out_of_core(args: argparse.Namespace, con: Console,
                    summary_lines: Callable[[PlanResult], list[str]]) -> int:
    """Plan ``--dtm`` out of core and write ``summary.json`` and the ``--formats`` files
    (the path in the mosaic's CRS); ``summary_lines`` prints the result as ``plan`` does."""
    from ompl_terrain.outputs.folder import output_folder
    from ompl_terrain.outputs.formats import OutputChoice, write_formats
    from ompl_terrain.run.mosaic_plan import MosaicSettings, plan_mosaic
    from ompl_terrain.scenario.from_rasters import parse_pose
    from ompl_terrain.terrain.memory_limit import memory_limit_bytes
    from ompl_terrain.terrain.mosaic import open_mosaic, source_name
    from ompl_terrain.vehicle.params import VehicleParams

    formats = OutputChoice.parse(args.formats, args.start_time)
    if args.start is None or args.goal is None:
        raise OmplTerrainError("--dtm needs --start X,Y[,YAW_DEG] and --goal X,Y")
    planner = args.planner or "hybrid_astar"
    if planner != "hybrid_astar":
        raise OmplTerrainError(f"--planner {planner}: a mosaic planned out of core is planned "
                               "with hybrid_astar; read a window (--crop) for other planners")
    if args.crop is not None or args.resample_dsm:
        raise OmplTerrainError("--crop and --resample-dsm do not apply to a plan out of core "
                               "(it reads its own windows; the DSM must be on the DTM's grid)")
    start = parse_pose(args.start, "--start", with_yaw=True)
    goal = parse_pose(args.goal, "--goal", with_yaw=False)
    mosaic = open_mosaic(args.dtm, "DTM")
    if (args.frame or "crs") == "local":  # (metres from the mosaic's south-west corner)
        xmin, ymin = mosaic.bounds[:2]
        start = (start[0] + xmin, start[1] + ymin, *start[2:])
        goal = (goal[0] + xmin, goal[1] + ymin)
    try:
        vehicle = VehicleParams().replace(**key_values(args.vehicle))
    except OmplTerrainError as exc:
        raise OmplTerrainError(f"--vehicle: {exc}") from exc
    yaw = math.radians(start[2]) if len(start) > 2 else 0.0
    settings = MosaicSettings(memory_limit_bytes(args.memory_limit))
    name = source_name(args.dtm)
    with output_folder(out_path(args.out, name, "plan"), inputs=(args.dtm, args.dsm)) as out:
        announce_cold_cache(con)
        con.note(f"planning {name} out of core ({mosaic.describe()}; memory budget "
                 f"{settings.memory_limit_bytes / 2**20:,.0f} MB)")
        with con.live("out of core", 1.0) as update:
            mp = plan_mosaic(mosaic, (start[0], start[1], yaw), (goal[0], goal[1]), vehicle,
                             settings, dsm=args.dsm,
                             goal_tolerance_m=args.goal_tolerance or 2.0,
                             time_limit_s=args.time_limit or DEFAULT_TIME_LIMIT_S,
                             seed=args.seed,
                             planner_params=key_values(args.planner_param, "--planner-param"),
                             smooth=not args.no_smooth,
                             progress=lambda phase, share, text: update(
                                 completed=share, description=f"{phase}: {text}"))
        frame, result = mp.frame, mp.result
        local_start = (start[0] - frame.origin_x_m, start[1] - frame.origin_y_m, yaw)
        local_goal = (goal[0] - frame.origin_x_m, goal[1] - frame.origin_y_m)
        summary = {"scenario": name, "variant": "default",
                   "result": result.to_dict(include_path=False),
                   "out_of_core": describe(mp)}
        written = write_formats(out, result, frame, summary, local_start, local_goal, formats)
    con.out(f"mosaic         {mosaic.describe()}")
    con.out(f"out of core    {describe(mp)['text']}")
    for line in summary_lines(result):
        con.out(line)
    con.out(f"wrote          {', '.join(str(p) for p in written)}")
    return EXIT_OK if result.success else EXIT_NO_PATH


def describe(mp: MosaicPlan) -> dict[str, object]:
    """What an out-of-core plan took, for the summary (and a one-line ``text``)."""
    how = "one window" if mp.single_window else f"{len(mp.legs)} legs"
    return {"single_window": mp.single_window, "legs": len(mp.legs),
            "route_km": None if mp.route is None else mp.route.length_m / 1000.0,
            "tiles_read": mp.tiles_read, "peak_window_cells": mp.peak_window_cells,
            "memory_limit_mb": mp.memory_limit_bytes / 2**20,
            "cpu_s": {"view": mp.view_cpu_s, "coarse": mp.coarse_cpu_s, "fine": mp.fine_cpu_s},
            "grid_tiles_assembled": mp.grid_tiles_assembled,
            "trajectory": _trajectory_note(mp),
            "text": f"{how}, {mp.tiles_read} tiles read, largest window "
                    f"{mp.peak_window_cells:,} cells; CPU {mp.view_cpu_s:.1f} s tile statistics, "
                    f"{mp.coarse_cpu_s:.1f} s coarse route, {mp.fine_cpu_s:.1f} s fine search"}


def _trajectory_note(mp: MosaicPlan) -> str:
    """How the plan's drivable verdict was reached (the ``result.drivable`` block)."""
    traj = mp.result.trajectory
    if traj is not None:
        how = "one window, as plan" if mp.single_window else \
            f"leg by leg over the legs' windows ({traj.stats.get('legs_passed')} of " \
            f"{traj.stats.get('legs')} legs passed), joined at the rests"
        return f"assessed: {how}"
    return str(mp.result.stats.get("trajectory", "not assessed: no trajectory built "
                                                  "(smoothing off, or no path)"))
