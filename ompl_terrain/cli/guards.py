"""``--strict`` and ``--memory-limit``: terrain warnings as errors, and a watchdog on the
process's resident memory, for the length of a command."""

from __future__ import annotations

import argparse
import math
import warnings
from collections.abc import Iterator
from contextlib import contextmanager

from ompl_terrain.errors import MemoryLimitError, OmplTerrainError, TerrainWarning
from ompl_terrain.resources import rss_limit


def add_guard_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--strict", action="store_true",
                   help="treat terrain warnings (a DSM that adds no obstacle or covers too "
                        "little of the DTM, implausible elevations) as errors")
    p.add_argument("--memory-limit", type=float, metavar="MB",
                   help="stop a run whose resident memory grows more than this beyond the "
                        "process's size at the start (an error, exit 2, not a crash); a plan "
                        "out of core also sizes its windows to it (default: half the "
                        "available memory)")


@contextmanager
def guards(args: argparse.Namespace) -> Iterator[None]:
    """``--strict`` (terrain warnings raise) and ``--memory-limit`` (a watchdog on the
    resident memory) for the block; terrain warnings printed as one line each."""
    limit = getattr(args, "memory_limit", None)
    if limit is not None and not 0 < limit < math.inf:
        raise OmplTerrainError(f"--memory-limit must be > 0 MB (and finite), got {limit:g}")
    formatting = warnings.formatwarning  # (catch_warnings does not restore it)
    with warnings.catch_warnings(), rss_limit(limit) as watch:
        args.memory_watch = watch  # (planning blocks defer its error: RssWatch.deferred)
        warnings.formatwarning = one_line_warning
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


def one_line_warning(message: Warning | str, category: type[Warning], filename: str,
                     lineno: int, line: str | None = None) -> str:
    """A warning as one line, ``ompl-terrain: warning: ...`` (not Python's ``file:line:``
    form with a line of the package's source)."""
    return f"ompl-terrain: warning: {' '.join(str(message).split())}\n"
