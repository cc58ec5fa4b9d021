"""``ompl-terrain terrain``: convert points or rasters into a map, print its statistics, and
with ``--out`` write it as a GeoTIFF with a hillshade PNG beside it."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

from ompl_terrain.cli.exit_codes import EXIT_OK
from ompl_terrain.errors import OmplTerrainError

if TYPE_CHECKING:
    from ompl_terrain.cli.console import Console


def add_parser(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    t = sub.add_parser("terrain", parents=[common],
                       help="convert points or rasters into a map; print its statistics")
    t.add_argument("source", help="GeoTIFF DTM, a mosaic of GeoTIFF tiles (a .vrt, a "
                                  "directory, a quoted glob, a .gpkg tile index), or a point "
                                  "file (.xyz/.txt/.csv/.las/.laz)")
    t.add_argument("--dsm", help="GeoTIFF DSM (or mosaic) for obstacles")
    t.add_argument("--crop", metavar="XMIN,YMIN,XMAX,YMAX",
                   help="read only this window of a raster source (m, its CRS)")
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
    t.set_defaults(func=run)


def run(args: argparse.Namespace, con: Console) -> int:
    from ompl_terrain.outputs.folder import check_output_file
    from ompl_terrain.outputs.plot import plot_terrain, save_figure
    from ompl_terrain.terrain.loaders import load_terrain
    from ompl_terrain.terrain.mosaic import is_mosaic_source
    from ompl_terrain.terrain.raster import write_geotiff

    inputs = (args.source, args.dsm, args.surfaces)
    target = png = None
    if args.out:  # checked before any loading: never onto an input, nor over a file
        target = check_output_file(args.out, "--out", inputs, overwrite=args.overwrite)
        png = check_output_file(target.with_suffix(".png"), "--out's hillshade", inputs,
                                overwrite=True)
    options: dict[str, float | bool | tuple[float, ...]] = {
        "obstacle_tolerance_m": args.obstacle_tolerance, "inflation_radius_m": args.inflation}
    if args.crop is not None:
        from ompl_terrain.scenario.from_rasters import parse_crop

        options["window"] = parse_crop(args.crop)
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
    if Path(args.source).suffix.lower() in (".tif", ".tiff") or is_mosaic_source(args.source):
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
