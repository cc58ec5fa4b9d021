"""The output formats a run writes, chosen by name (``plan --formats``), and the writing of
them into an output folder (the CLI stages and commits it: :mod:`.folder`).

``summary.json`` (and the figures, unless ``--no-figures``) are always written; the formats
are :data:`FORMATS`, by default :data:`DEFAULT_FORMATS`. Those in WGS84
(:data:`NEEDS_CRS`) are skipped, with a line saying why, on a map without a CRS.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ompl_terrain.errors import OmplTerrainError
from ompl_terrain.outputs.clock import parse_start_time

if TYPE_CHECKING:
    from ompl_terrain.run.result import PlanResult
    from ompl_terrain.terrain.map import TerrainMap

FORMATS: dict[str, tuple[str, ...]] = {
    "csv": ("path.csv", "trajectory.csv"),
    "gpkg": ("path.gpkg",),
    "geojson": ("path.geojson",),
    "ros": ("trajectory_ros.json", "trajectory_ros_utm.json"),
    "mcap": ("plan.mcap",),
    "gpx": ("path.gpx",),
    "kml": ("path.kml",),
}
"""Each format's name and the files it may write."""
DEFAULT_FORMATS = ("csv", "gpkg", "geojson", "ros", "gpx", "kml")
NEEDS_CRS = ("geojson", "gpx", "kml")
"""Formats in WGS84: a map without a CRS has no place on Earth."""
FORMAT_FILES = tuple(name for files in FORMATS.values() for name in files)
SUMMARY_FILE = "summary.json"
FORMATS_HELP = (f"the files to write, of {', '.join(FORMATS)} (mcap needs the [ros] extra; "
                f"default: {','.join(DEFAULT_FORMATS)})")
START_TIME_HELP = ("the calendar time of the plan's start (ISO 8601; default: now, UTC): "
                   "GPX, GeoPackage and GeoJSON times and ROS stamps count from it")


def parse_formats(text: str | None, option: str = "--formats") -> tuple[str, ...]:
    """The formats a comma-separated list names (None: :data:`DEFAULT_FORMATS`), in
    :data:`FORMATS`'s order. Refused, naming ``option`` and listing the valid names, for an
    unknown or no name; ``mcap`` without the ``[ros]`` extra says what to install."""
    if text is None:
        return DEFAULT_FORMATS
    names = [n.strip().lower() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in FORMATS]
    if unknown or not names:
        what = f"unknown format {', '.join(map(repr, unknown))}" if unknown else "no format"
        raise OmplTerrainError(f"{option}: {what}; the valid ones are {', '.join(FORMATS)}")
    if "mcap" in names:
        from ompl_terrain.outputs.mcap import require_ros_extra

        require_ros_extra()
    return tuple(n for n in FORMATS if n in names)


@dataclass(frozen=True)
class OutputChoice:
    """What a run writes: the formats (names of :data:`FORMATS`) and the calendar time of
    its ``t = 0`` (UTC)."""

    formats: tuple[str, ...] = DEFAULT_FORMATS
    start_time: datetime = field(default_factory=lambda: parse_start_time(None))

    @classmethod
    def parse(cls, formats: str | None, start_time: str | None) -> OutputChoice:
        """From ``--formats`` and ``--start-time`` (None: their defaults); bad input
        raises :class:`OmplTerrainError` naming the option."""
        return cls(parse_formats(formats), parse_start_time(start_time))

    def skipped(self, terrain: TerrainMap) -> list[str]:
        """One line for the formats a map cannot have (none, or those of :data:`NEEDS_CRS`
        on a map without a CRS), naming their files and why."""
        placeless = [n for n in self.formats if n in NEEDS_CRS] if terrain.crs is None else []
        if not placeless:
            return []
        names = ", ".join(f for n in placeless for f in FORMATS[n])
        return [f"no {names}: the map has no CRS, so no place on Earth (WGS84)"]


def write_formats(folder: Path, result: PlanResult, terrain: TerrainMap,
                     summary: dict[str, Any], start: tuple[float, ...],
                     goal: tuple[float, ...], choice: OutputChoice) -> list[Path]:
    """Write ``summary.json`` (``summary`` plus the coordinates and the time origin) and
    every file of ``choice``'s formats the result has data for into ``folder``.
    ``start``/``goal``: the start and goal poses (local m)."""
    from ompl_terrain.outputs import files, gis
    from ompl_terrain.outputs.ros import frames_summary

    start_time = choice.start_time
    coordinates = {**gis.crs_summary(terrain), "ros_frames": frames_summary(terrain),
                   "time_origin_utc": start_time.isoformat().replace("+00:00", "Z")}
    written = [files.write_json({**summary, "coordinates": coordinates},
                                folder / SUMMARY_FILE)]
    if result.x is None:
        return written
    for name in choice.formats:
        if terrain.crs is not None or name not in NEEDS_CRS:
            written.extend(_write_format(name, folder, result, terrain, start, goal,
                                         start_time))
    return written


def _write_format(name: str, folder: Path, result: PlanResult, terrain: TerrainMap,
                  start: tuple[float, ...], goal: tuple[float, ...],
                  start_time: datetime) -> list[Path]:
    """The files of format ``name``; those of the trajectory only when there is one."""
    from ompl_terrain.outputs import field as field_formats
    from ompl_terrain.outputs import files, gis, ros

    traj = result.trajectory
    timed = traj is not None and len(traj.t) > 1
    if name == "csv":
        return [files.write_csv(result, terrain, folder / "path.csv"),
                *([files.write_trajectory_csv(result, terrain, folder / "trajectory.csv")]
                  if timed else [])]
    if name == "gpkg":
        return [gis.write_geopackage(result, terrain, folder / "path.gpkg", start, goal,
                                     start_time)]
    if name == "geojson":
        return [gis.write_geojson(result, terrain, folder / "path.geojson", start_time)]
    if not timed:
        return []
    if name == "ros":
        return ros.write_ros_paths(traj, terrain, folder, start_time)
    if name == "mcap":
        from ompl_terrain.outputs.mcap import MCAP_FILE, write_mcap

        return [write_mcap(traj, terrain, folder / MCAP_FILE, start_time)]
    if name == "gpx":
        return [field_formats.write_gpx(traj, terrain, folder / field_formats.GPX_FILE,
                                        start_time)]
    return [field_formats.write_kml(traj, terrain, folder / field_formats.KML_FILE,
                                    start_time)]
