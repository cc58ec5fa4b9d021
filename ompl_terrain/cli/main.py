"""The ``ompl-terrain`` command: the parser, one module per command, and the exit codes
(:mod:`~ompl_terrain.cli.exit_codes`).

Exit codes: 0 success, 1 no path found, 2 bad input (a one-line error naming the problem;
the traceback only with ``--verbose``), 3 internal error, 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys
import traceback
from collections.abc import Sequence

from ompl_terrain import installed_version
from ompl_terrain.cli import bench, cache, compare, info, plan, prepare, terrain
from ompl_terrain.cli import compile as compile_command
from ompl_terrain.cli.console import Console
from ompl_terrain.cli.exit_codes import EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED
from ompl_terrain.cli.guards import guards
from ompl_terrain.cli.options import option_bounds
from ompl_terrain.errors import OmplTerrainError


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
    plan.add_parser(sub, common)
    compare.add_parser(sub, common)
    info.add_parsers(sub, common)
    terrain.add_parser(sub, common)
    prepare.add_parser(sub, common)
    compile_command.add_parser(sub, common)
    cache.add_parser(sub, common)
    bench.add_parsers(sub, common)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    con = Console(getattr(args, "quiet", False), getattr(args, "verbose", False))
    problem = option_bounds(args)
    if problem:
        print(f"ompl-terrain: error: {problem}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        with guards(args):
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
