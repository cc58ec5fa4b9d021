"""``ompl-terrain prepare MOSAIC [--dsm DSM] [--cell-m M] [--cluster [ADDRESS]]``: compute a
mosaic's per-tile products (the decimated view's statistics, and the gradient bounds the
default vehicle's search asks for; ``--no-grids`` skips those) into the cache once, so that
every plan across it (``plan --dtm MOSAIC``, out of core) reads them instead.

Serial by default; ``--cluster`` runs the tiles on Dask: a local cluster of worker
processes (``--workers N``, default the machine's cores), or the scheduler at ADDRESS (its
workers must see the tiles and the cache directory). A worker that dies loses nothing: its
tiles are computed again elsewhere, and each is written whole or not at all. Dask is the
``[cluster]`` extra; without it ``--cluster`` says what to install (exit 2).
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from ompl_terrain.cli.exit_codes import EXIT_OK

if TYPE_CHECKING:
    from ompl_terrain.cli.console import Console

LOCAL = "local"
"""``--cluster``'s value when given without an address: a local cluster."""


def add_parser(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("prepare", parents=[common],
                       help="precompute a mosaic's per-tile products for planning across it",
                       description="Compute a mosaic's per-tile products (the decimated "
                                   "view's statistics, the search's gradient bounds) into the "
                                   "cache ($OMPL_TERRAIN_CACHE_DIR), serially or on a Dask "
                                   "cluster.")
    p.add_argument("mosaic", help="a mosaic of GeoTIFF tiles: a .vrt, a directory, a quoted "
                                  "glob, a .gpkg tile index (or one GeoTIFF)")
    p.add_argument("--dsm", help="DSM mosaic on the same grid, for the obstacle share")
    p.add_argument("--cell-m", type=float, default=8.0,
                   help="coarse cell (m, a whole multiple of the resolution; default 8)")
    p.add_argument("--cluster", nargs="?", const=LOCAL, metavar="ADDRESS",
                   help="run on Dask: a local cluster of processes, or the scheduler at "
                        "ADDRESS (tcp://host:8786)")
    p.add_argument("--no-grids", action="store_true",
                   help="skip the per-tile gradient bounds (the decimated view's statistics "
                        "only)")
    p.add_argument("--workers", type=int,
                   help="worker processes of the local cluster (default: the cores)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace, con: Console) -> int:
    from ompl_terrain.bench.prepare import prepare_tiles
    from ompl_terrain.errors import OmplTerrainError
    from ompl_terrain.terrain.tile_products import tile_tasks

    if args.workers is not None and args.cluster not in (LOCAL,):
        raise OmplTerrainError("--workers goes with --cluster (a local cluster), not with "
                               "a scheduler's address or a serial run")
    radii: tuple[float, ...] = ()
    if not args.no_grids:
        from ompl_terrain.run.gradient_radii import search_radii
        from ompl_terrain.terrain.mosaic import open_mosaic
        from ompl_terrain.vehicle.params import VehicleParams

        radii = search_radii(VehicleParams(), open_mosaic(args.mosaic, "DTM").resolution_m)
    tasks = tile_tasks(args.mosaic, dsm=args.dsm, cell_m=args.cell_m, grid_radii_m=radii)
    backend = None
    if args.cluster is not None:
        from ompl_terrain.bench.runner import CLUSTER_EXTRA_HINT, Backend

        try:
            import distributed  # noqa: F401
        except ImportError as exc:
            raise OmplTerrainError(f"--cluster runs the tiles on Dask, which is not installed "
                                   f"({exc}); install it with: {CLUSTER_EXTRA_HINT}") from exc
        backend = Backend(workers=args.workers,
                          scheduler=None if args.cluster == LOCAL else args.cluster)
    where = "in this process" if backend is None else f"on {backend.description}"
    con.note(f"preparing {len(tasks)} tile products {where}")
    try:
        with con.live("tiles", len(tasks)) as update:
            report = prepare_tiles(tasks, backend, on_tile=lambda name, _c, done, total:
                                   update(completed=done, description=f"tile {name}"))
    finally:
        if backend is not None:
            backend.close()
    again = f"; {len(report.resubmitted)} submitted again after their worker died" \
        if report.resubmitted else ""
    con.out(f"prepared {report.tiles} tile products {where}: {report.computed} computed, "
            f"{report.tiles - report.computed} already cached{again}")
    return EXIT_OK
