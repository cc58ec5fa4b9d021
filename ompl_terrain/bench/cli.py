"""Subcommands of ``ompl-terrain`` for benchmark campaigns: ``bench`` and ``report``.

``ompl-terrain bench SCENARIO... [--planners a,b] [--runs N] [--time-limit S] [--out DIR]
[--workers N | --scheduler ADDRESS] [--resume]`` runs a campaign (SCENARIO: bundled scenario
names or scenario files, or one campaign file such as ``campaign-paper``) and writes
``DIR/results.db``, the OMPL logs, ``planner_arena.db`` and the report; ``ompl-terrain report
DIR`` rewrites the logs, database and report from ``DIR/results.db``.

Exit codes: 0 the campaign is complete; 1 it is complete but some runs errored (their worker
died twice, or an exception); 2 bad input (one line on stderr, nothing written); 130
interrupted (the runs recorded so far stay; ``--resume`` completes the rest).
"""

from __future__ import annotations

import argparse
import math
import shutil
import signal
import sys
import time
from pathlib import Path
from typing import Any

from ompl_terrain.bench.campaign import plural

EXIT_OK = 0
EXIT_RUN_ERRORS = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


def add_bench_commands(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    """Register ``bench`` and ``report``."""
    b = sub.add_parser(
        "bench", parents=[common],
        help="benchmark campaign: scenarios x variants x planners x runs, in parallel",
        description="Run every planner on every variant of every scenario, N seeded runs "
                    "each, on local worker processes or a Dask cluster; results go to "
                    "DIR/results.db as they finish, then OMPL logs, planner_arena.db and a "
                    "report.")
    b.add_argument("scenarios", nargs="+", metavar="SCENARIO",
                   help="bundled scenario names or scenario files, or one campaign file "
                        "(e.g. campaign-paper)")
    b.add_argument("--planners", help="comma-separated registry names (default: each "
                                      "scenario's, or the campaign's)")
    b.add_argument("--variants", help="comma-separated variant names (default: all)")
    b.add_argument("--runs", type=int, help="seeded runs per planner and variant")
    b.add_argument("--time-limit", dest="time_limit", type=float,
                   help="seconds per run, the same for every planner")
    b.add_argument("--memory-limit", dest="memory_limit", type=float,
                   help="MB per run above the worker's size at the start of the run "
                        "(default 4096; 0: none)")
    b.add_argument("--seed", type=int, help="base seed: run k uses seed + k (default: the "
                                            "scenario's planning.seed)")
    b.add_argument("--no-smooth", dest="no_smooth", action="store_true",
                   help="skip each path's trajectory (smoothing, speed profile, closed-loop "
                        "check)")
    b.add_argument("--out", help="output folder (default: out/bench-NAME)")
    where = b.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int,
                       help="local worker processes (default: the machine's cores)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="an existing Dask scheduler, e.g. tcp://host:8786")
    b.add_argument("--connect-timeout", dest="connect_timeout", type=float, default=5.0,
                   help="seconds to wait for the scheduler (default 5)")
    b.add_argument("--resume", action="store_true",
                   help="complete the campaign already in --out (skip recorded runs)")
    b.add_argument("--retry-errors", dest="retry_errors", action="store_true",
                   help="with --resume, also re-run the runs recorded as errors")
    b.add_argument("--no-report", dest="no_report", action="store_true",
                   help="skip the HTML/Markdown report (logs and databases are written)")
    b.set_defaults(func=cmd_bench)

    r = sub.add_parser("report", parents=[common],
                       help="(re)write the report, OMPL logs and planner_arena.db of a "
                            "campaign folder")
    r.add_argument("dir", help="the campaign's output folder (holding results.db)")
    r.set_defaults(func=cmd_report)


class _Progress:
    """A progress bar on a terminal's stderr; a line per finished run with --verbose."""

    def __init__(self, con: Any, out: Path) -> None:
        self.con = con
        self.out = out
        self.tty = sys.stderr.isatty() and not con.quiet and not con.verbose
        self.t0 = time.monotonic()
        self.first = 0
        self.total = 0
        self._drawn = False

    def start(self, plan: Any, already: int, to_run: int, backend: str) -> None:
        self.first, self.total = already, plan.total
        self.t0 = time.monotonic()
        where = f"on {backend}"
        self.con.out(f"campaign {plan.name}: {plan.describe()} -> {self.out}")
        if already:
            self.con.out(f"resuming: {already} of {plural(plan.total, 'run')} recorded, "
                         f"{to_run} to run {where}")
        else:
            self.con.out(f"running {plural(to_run, 'run')} {where}")
        self._draw(already, "")

    def record(self, rec: dict[str, Any], done: int, total: int) -> None:
        label = run_label(rec)
        if self.con.verbose and not self.con.quiet:
            print(f"[{done}/{total}] {label}", flush=True)
        self._draw(done, label)

    def _draw(self, done: int, label: str) -> None:
        if not self.tty:
            return
        ran = done - self.first
        left = self.total - done
        elapsed = time.monotonic() - self.t0
        eta = _duration(elapsed / ran * left) if ran else "?"
        width = shutil.get_terminal_size((100, 20)).columns
        bar_w = 24
        filled = int(bar_w * done / self.total) if self.total else bar_w
        head = (f"[{'#' * filled}{'-' * (bar_w - filled)}] {done}/{self.total} "
                f"{100 * done / max(self.total, 1):3.0f}% ETA {eta:>7s} ")
        text = (head + label)[:max(width - 1, 20)]
        sys.stderr.write("\r" + text.ljust(max(width - 1, 20)))
        sys.stderr.flush()
        self._drawn = True

    def close(self) -> None:
        if self._drawn:
            sys.stderr.write("\n")
            sys.stderr.flush()
            self._drawn = False


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    s = int(round(seconds))
    if s >= 3600:
        return f"{s // 3600}h{s % 3600 // 60:02d}m"
    if s >= 60:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s}s"


def run_label(rec: dict[str, Any]) -> str:
    """One line for a finished run: ``smoke rrt #1 (seed 2): exact, travel 53.0 s ...``."""
    exp = rec["scenario"] if rec.get("variant") in (None, "default") else \
        f"{rec['scenario']}/{rec['variant']}"
    head = f"{exp} {rec['planner']} #{rec['run_index']} (seed {rec['seed']}): {rec['status']}"
    parts = []
    if rec.get("success") and rec.get("travel_time_s") is not None:
        parts.append(f"travel {rec['travel_time_s']:.1f} s")
    if rec.get("compute_time_s") is not None:
        parts.append(f"compute {rec['compute_time_s']:.2f} s")
    if rec.get("expanded_nodes") is not None:
        parts.append(f"{rec['expanded_nodes']} expanded")
    if rec.get("peak_memory_mb") is not None:
        parts.append(f"{rec['peak_memory_mb']:.0f} MB")
    if rec.get("found") and rec.get("drivable") is False:
        parts.append(f"found, not drivable: {str(rec.get('drivable_reason'))[:100]}")
    elif not rec.get("success") and rec.get("reason"):
        parts.append(str(rec["reason"])[:120])
    if rec.get("attempts", 1) and rec.get("attempts", 1) > 1:
        parts.append(f"{rec['attempts']} attempts")
    return head + (", " + ", ".join(parts) if parts else "")


def _split(text: str | None) -> list[str] | None:
    if text is None:
        return None
    items = [p.strip() for p in text.split(",") if p.strip()]
    return items


def build_campaign(args: argparse.Namespace) -> Any:
    """The :class:`Campaign` the ``bench`` arguments describe (raises BenchError)."""
    from ompl_terrain.bench.campaign import BenchError, Campaign, resolve_campaign_path

    if args.runs is not None and args.runs < 1:
        raise BenchError(f"--runs must be >= 1, got {args.runs}")
    if args.workers is not None and args.workers < 1:
        raise BenchError(f"--workers must be >= 1, got {args.workers}")
    if args.memory_limit is not None and not args.memory_limit >= 0:
        raise BenchError(f"--memory-limit must be >= 0 MB, got {args.memory_limit}")
    if args.connect_timeout is not None and not args.connect_timeout > 0:
        raise BenchError(f"--connect-timeout must be > 0 s, got {args.connect_timeout}")
    if args.retry_errors and not args.resume:
        raise BenchError("--retry-errors needs --resume")
    planners = _split(args.planners)
    if planners is not None and not planners:
        raise BenchError("--planners is empty")
    variants = _split(args.variants)
    if variants is not None and not variants:
        raise BenchError("--variants is empty")
    campaign_files = [a for a in args.scenarios if resolve_campaign_path(a) is not None]
    overrides = {"planners": planners, "runs": args.runs, "time_limit_s": args.time_limit,
                 "memory_limit_mb": args.memory_limit, "seed": args.seed,
                 "variants": variants, "smooth": False if args.no_smooth else None}
    if campaign_files:
        if len(args.scenarios) > 1:
            raise BenchError(f"a campaign file ({campaign_files[0]}) must be the only "
                             "SCENARIO argument")
        return Campaign.load(campaign_files[0]).with_overrides(**overrides)
    return Campaign(scenarios=list(args.scenarios)).with_overrides(**overrides)


def cmd_bench(args: argparse.Namespace, con: Any) -> int:
    from ompl_terrain.bench.report import headline_markdown, load_campaign
    from ompl_terrain.bench.runner import require_dask, run_campaign

    require_dask()
    plan = build_campaign(args).build()
    out = Path(args.out) if args.out else Path("out") / f"bench-{plan.name}"
    progress = _Progress(con, out)
    previous = signal.getsignal(signal.SIGTERM)

    def on_term(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    try:
        signal.signal(signal.SIGTERM, on_term)
    except ValueError:  # not the main thread
        previous = None
    try:
        outcome = run_campaign(plan, out, workers=args.workers, scheduler=args.scheduler,
                               resume=args.resume, retry_errors=args.retry_errors,
                               connect_timeout_s=args.connect_timeout,
                               report=not args.no_report, on_start=progress.start,
                               on_record=progress.record)
    except KeyboardInterrupt:
        progress.close()
        from ompl_terrain.bench.store import inspect_store

        stored = inspect_store(out)
        done = stored.done if stored else 0
        print(f"ompl-terrain: interrupted: {done} of {plan.total} runs recorded in "
              f"{out / 'results.db'}; run the same command with --resume to complete it",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        progress.close()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    if outcome.nothing_to_do:
        con.out(f"nothing to do: all {plural(plan.total, 'run')} of campaign {plan.name} are "
                f"recorded in {out}")
        if outcome.files:
            con.out(f"wrote {', '.join(str(p) for p in outcome.files)}")
    else:
        con.out(f"recorded {plural(outcome.ran, 'run')} ({outcome.already + outcome.ran} of "
                f"{plan.total}){f', {outcome.errors} errored' if outcome.errors else ''}")
        con.out("")
        con.out(headline_markdown(load_campaign(out)))
        con.out("")
        con.out(f"wrote {out / 'results.db'}, "
                f"{', '.join(str(p) for p in outcome.files)}")
    return EXIT_RUN_ERRORS if outcome.errors else EXIT_OK


def cmd_report(args: argparse.Namespace, con: Any) -> int:
    from ompl_terrain.bench.campaign import BenchError
    from ompl_terrain.bench.runner import finish_outputs
    from ompl_terrain.bench.store import inspect_store, writable_folder

    out = Path(args.dir)
    if inspect_store(out) is None:
        raise BenchError(f"{out}: no campaign results (results.db) here")
    if not writable_folder(out):
        raise BenchError(f"{out}: the folder is read-only, and the report, OMPL logs and "
                         f"planner_arena.db are written into it: copy the folder somewhere "
                         f"writable and run report on the copy")
    files = finish_outputs(out, report=True)
    con.out(f"wrote {', '.join(str(p) for p in files)}")
    return EXIT_OK
