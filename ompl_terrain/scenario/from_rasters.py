"""A scenario straight from terrain files, for ``ompl-terrain plan --dtm``: the tables a
scenario file would hold, and that file's text, written beside the outputs so that the run
can be repeated and edited."""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ompl_terrain.errors import ScenarioError
from ompl_terrain.terrain.mosaic import is_glob, source_exists, source_name

POINT_SUFFIXES = (".xyz", ".txt", ".csv", ".las", ".laz")


def parse_pose(text: str, option: str, *, with_yaw: bool) -> tuple[float, ...]:
    """``"X,Y"`` (or ``"X,Y,YAW_DEG"`` when ``with_yaw``) as floats; a clear error names
    ``option`` otherwise."""
    parts = [p.strip() for p in text.split(",")]
    allowed = "X,Y[,YAW_DEG]" if with_yaw else "X,Y"
    if len(parts) not in ((2, 3) if with_yaw else (2,)):
        raise ScenarioError(f"{option} expects {allowed}, got {text!r}")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise ScenarioError(f"{option} expects numbers as {allowed}, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise ScenarioError(f"{option}: every value must be finite, got {text!r}")
    return values


def parse_crop(text: str, option: str = "--crop") -> tuple[float, float, float, float]:
    """``"XMIN,YMIN,XMAX,YMAX"`` (m, map CRS) as floats, ordered; a clear error naming
    ``option`` otherwise."""
    parts = [p.strip() for p in text.split(",")]
    try:
        box = tuple(float(p) for p in parts)
    except ValueError:
        raise ScenarioError(f"{option} expects numbers as XMIN,YMIN,XMAX,YMAX, got "
                            f"{text!r}") from None
    if len(box) != 4 or not all(math.isfinite(v) for v in box) \
            or not (box[0] < box[2] and box[1] < box[3]):
        raise ScenarioError(f"{option} expects XMIN,YMIN,XMAX,YMAX (m, the map's CRS) with "
                            f"XMIN < XMAX and YMIN < YMAX, got {text!r}")
    return box[0], box[1], box[2], box[3]


def scenario_tables(dtm: str | os.PathLike[str], start: Sequence[float],
                    goal: Sequence[float], *, dsm: str | os.PathLike[str] | None = None,
                    frame: str = "crs", goal_tolerance_m: float | None = None,
                    vehicle: Mapping[str, Any] | None = None, planner: str = "hybrid_astar",
                    planner_params: Mapping[str, Any] | None = None,
                    time_limit_s: float | None = None,
                    resample_dsm: bool = False,
                    crop: Sequence[float] | None = None) -> dict[str, Any]:
    """The tables of a one-case scenario over the terrain file ``dtm`` (a GeoTIFF DTM, with
    an optional GeoTIFF ``dsm``, or a point file), from ``start = (x, y[, yaw_deg])`` to
    ``goal = (x, y)``, in map coordinates (``frame = "crs"``) or local metres
    (``"local"``). ``dtm`` and ``dsm`` may be mosaics (a VRT, a directory or glob of tiles,
    a tile index); ``crop = (xmin, ymin, xmax, ymax)`` (m, map CRS) reads only that window.
    File paths are stored absolute, so the scenario file can move."""
    if frame not in ("crs", "local"):
        raise ScenarioError(f"--frame must be 'crs' or 'local', got {frame!r}")
    dtm_path = input_file(dtm, "--dtm")
    if crop is not None and dtm_path.suffix.lower() in POINT_SUFFIXES:
        raise ScenarioError("--crop applies to a raster --dtm (a GeoTIFF or a mosaic)")
    if dtm_path.suffix.lower() in POINT_SUFFIXES:
        if dsm is not None:
            raise ScenarioError(f"--dsm: a point file ({dtm_path.name}) builds its own DSM "
                                "from its points; leave --dsm out")
        if resample_dsm:
            raise ScenarioError("--resample-dsm applies to a GeoTIFF --dtm with a --dsm")
        terrain: dict[str, Any] = {"points": str(dtm_path)}
    else:
        terrain = {"dtm": str(dtm_path)}
        if dsm is not None:
            terrain["dsm"] = str(input_file(dsm, "--dsm"))
        if resample_dsm:
            if dsm is None:
                raise ScenarioError("--resample-dsm needs a --dsm")
            terrain["resample_dsm"] = True
        if crop is not None:
            terrain["crop"] = [float(v) for v in crop]
    start_table: dict[str, Any] = {"x": float(start[0]), "y": float(start[1])}
    if len(start) > 2:
        start_table["yaw_deg"] = float(start[2])
    goal_table: dict[str, Any] = {"x": float(goal[0]), "y": float(goal[1])}
    if goal_tolerance_m is not None:
        goal_table["tolerance_m"] = float(goal_tolerance_m)
    planning: dict[str, Any] = {"planners": [planner]}
    if time_limit_s is not None:
        planning["time_limit_s"] = float(time_limit_s)
    raw: dict[str, Any] = {
        "name": source_name(dtm_path),
        "description": f"{dtm_path.name}, planned with ompl-terrain plan --dtm",
        "frame": frame, "terrain": terrain, "start": start_table, "goal": goal_table,
        "planning": planning,
    }
    if vehicle:
        raw["vehicle"] = dict(vehicle)
    if planner_params:
        raw["planners"] = {planner: dict(planner_params)}
    return raw


def input_file(text: str | os.PathLike[str], option: str) -> Path:
    """The absolute path of the file ``option`` names (or of a mosaic: a directory or glob
    of tiles); refused, naming ``option``, when it is empty or missing."""
    if not str(text).strip():
        raise ScenarioError(f"{option} is empty; give a file")
    path = Path(text).expanduser()
    # (a glob is made absolute without resolving: its pattern is no file)
    path = path.absolute() if is_glob(text) else path.resolve()
    if not source_exists(path):
        raise ScenarioError(f"{option}: no such file {path}")
    return path


#: The scenario keys a ``plan --dtm`` run sets, and the options that set them (the first that
#: starts a message names it).
KEY_OPTIONS = (("goal.tolerance_m", "--goal-tolerance"), ("goal", "--goal"),
               ("start", "--start"), ("planning.planners[0]", "--planner"),
               ("planning.time_limit_s", "--time-limit"), ("planning.seed", "--seed"),
               ("terrain.dsm", "--dsm"), ("terrain.resample_dsm", "--resample-dsm"),
               ("terrain.crop", "--crop"),
               ("terrain", "--dtm"), ("vehicle", "--vehicle"), ("frame", "--frame"))


def option_message(message: str, source: str | os.PathLike[str]) -> str:
    """An error about the scenario a ``plan --dtm`` run built (its file ``source`` exists
    nowhere) in the words of the command line: without the file's name, the leading key
    named by its option (``goal.tolerance_m`` -> ``--goal-tolerance``, ``planners.NAME`` ->
    ``--planner-param``), and the library's ``resample_dsm=True`` as ``--resample-dsm``."""
    text = message
    for prefix in {f"{Path(source).resolve()}: ", f"{source}: "}:
        text = text.replace(prefix, "")
    text = text.replace("Pass resample_dsm=True", "Pass --resample-dsm")
    text = re.sub(r"terrain\.crop = \[([-0-9., ]+)\]",
                  lambda m: "--crop " + m.group(1).replace(" ", ""), text)
    text = re.sub(r"^planners\.[A-Za-z0-9_]+(?: \(with variants\[[^]]*\] overrides\))?",
                  "--planner-param", text)
    for key, option in KEY_OPTIONS:
        found = re.match(rf"{re.escape(key)}(?:\.[\w\[\]]+)*(?![\w\[])", text)
        if found:
            return option + text[found.end():]
    return text


def scenario_toml(raw: Mapping[str, Any]) -> str:
    """The scenario file's text (TOML, written by tomli-w)."""
    import tomli_w

    return tomli_w.dumps(dict(raw))
