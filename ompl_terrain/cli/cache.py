"""``ompl-terrain cache``: what the on-disk cache holds, and clearing it."""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING

from ompl_terrain.cli.exit_codes import EXIT_OK
from ompl_terrain.errors import OmplTerrainError

if TYPE_CHECKING:
    from ompl_terrain.cli.console import Console

SECONDS_PER_DAY = 86400.0


def add_parser(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    c = sub.add_parser("cache", parents=[common],
                       help="show what the on-disk cache ($OMPL_TERRAIN_CACHE_DIR) holds, or "
                            "clear it (--clear)")
    c.add_argument("--clear", action="store_true",
                   help="remove the cache's files (all of them, or with --older-than those "
                        "not written for that long); plans rebuild what they need")
    c.add_argument("--older-than", type=float, default=0.0, metavar="DAYS",
                   help="with --clear: only files last written at least DAYS days ago")
    c.set_defaults(func=run)


def run(args: argparse.Namespace, con: Console) -> int:
    from rich.filesize import decimal

    from ompl_terrain.terrain.cache_files import cache_usage, clear_cache
    from ompl_terrain.terrain.overview import cache_root

    days = args.older_than
    if not (math.isfinite(days) and days >= 0.0):
        raise OmplTerrainError(f"--older-than must be a finite number of days >= 0, got {days}")
    if days > 0.0 and not args.clear:
        raise OmplTerrainError("--older-than applies to --clear only")
    root = cache_root()
    if args.clear:
        removed = clear_cache(root, older_than_s=days * SECONDS_PER_DAY)
        con.out(f"removed {removed.files} cache file{'s' * (removed.files != 1)} "
                f"({decimal(removed.size_bytes)}) from {root}")
        return EXIT_OK
    usage = cache_usage(root)
    con.out(f"cache: {root}")
    for kind in usage:
        con.out(f"  {kind.kind:18s} {kind.files:7d} files {decimal(kind.size_bytes):>10s}")
    total = sum(k.size_bytes for k in usage)
    con.out(f"  {'in all':18s} {sum(k.files for k in usage):7d} files {decimal(total):>10s}")
    return EXIT_OK
