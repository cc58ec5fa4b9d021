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
import signal
import sys
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any

from ompl_terrain.bench.campaign import plural
from ompl_terrain.cli.exit_codes import EXIT_INTERRUPTED, EXIT_OK, EXIT_RUN_ERRORS

if TYPE_CHECKING:
    from ompl_terrain.bench.campaign import Campaign, CampaignPlan
    from ompl_terrain.cli.console import Console, Update

RunRecord = dict[str, Any]
"""One run's row of ``results.db``, as a dict of column values."""


def add_parsers(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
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
    b.add_argument("--memory-limit", dest="run_memory_limit_mb", type=float,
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
    b.set_defaults(func=run_bench)

    r = sub.add_parser("report", parents=[common],
                       help="(re)write the report, OMPL logs and planner_arena.db of a "
                            "campaign folder")
    r.add_argument("dir", help="the campaign's output folder (holding results.db)")
    r.set_defaults(func=run_report)


class _CampaignProgress:
    """The campaign's progress on the console's live bar (rich, on a terminal); a line per
    finished run with ``--verbose``."""

    def __init__(self, con: Console, out: Path, update: Update) -> None:
        self.con = con
        self.out = out
        self.update = update

    def start(self, plan: CampaignPlan, already: int, to_run: int, backend: str) -> None:
        where = f"on {backend}"
        self.con.out(f"campaign {plan.name}: {plan.describe()} -> {self.out}")
        if already:
            self.con.out(f"resuming: {already} of {plural(plan.total, 'run')} recorded, "
                         f"{to_run} to run {where}")
        else:
            self.con.out(f"running {plural(to_run, 'run')} {where}")
        self.update(total=plan.total, completed=already,
                    description=f"{already}/{plan.total} runs")

    def record(self, rec: RunRecord, done: int, total: int) -> None:
        label = run_label(rec)
        self.con.detail(f"[{done}/{total}] {label}")
        self.update(completed=done, description=f"{done}/{total} runs: {label}")


def run_label(rec: RunRecord) -> str:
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


def build_campaign(args: argparse.Namespace) -> Campaign:
    """The :class:`Campaign` the ``bench`` arguments describe (raises BenchError)."""
    from ompl_terrain.bench.campaign import BenchError, Campaign, resolve_campaign_path

    if args.runs is not None and args.runs < 1:
        raise BenchError(f"--runs must be >= 1, got {args.runs}")
    if args.workers is not None and args.workers < 1:
        raise BenchError(f"--workers must be >= 1, got {args.workers}")
    if args.run_memory_limit_mb is not None and not args.run_memory_limit_mb >= 0:
        raise BenchError(f"--memory-limit must be >= 0 MB, got {args.run_memory_limit_mb}")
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
                 "memory_limit_mb": args.run_memory_limit_mb, "seed": args.seed,
                 "variants": variants, "smooth": False if args.no_smooth else None}
    if campaign_files:
        if len(args.scenarios) > 1:
            raise BenchError(f"a campaign file ({campaign_files[0]}) must be the only "
                             "SCENARIO argument")
        return Campaign.load(campaign_files[0]).with_overrides(**overrides)
    return Campaign(scenarios=list(args.scenarios)).with_overrides(**overrides)


def run_bench(args: argparse.Namespace, con: Console) -> int:
    from ompl_terrain.bench.report import headline_markdown, load_campaign
    from ompl_terrain.bench.runner import require_dask, run_campaign

    require_dask()
    plan = build_campaign(args).build()
    out = Path(args.out) if args.out else Path("out") / f"bench-{plan.name}"
    previous = signal.getsignal(signal.SIGTERM)

    def on_term(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    try:
        signal.signal(signal.SIGTERM, on_term)
    except ValueError:  # not the main thread
        previous = None
    try:
        with con.live(f"campaign {plan.name}", None) as update:
            progress = _CampaignProgress(con, out, update)
            outcome = run_campaign(plan, out, workers=args.workers, scheduler=args.scheduler,
                                   resume=args.resume, retry_errors=args.retry_errors,
                                   connect_timeout_s=args.connect_timeout,
                                   report=not args.no_report, on_start=progress.start,
                                   on_record=progress.record)
    except KeyboardInterrupt:
        from ompl_terrain.bench.store import inspect_store

        stored = inspect_store(out)
        done = stored.done if stored else 0
        print(f"ompl-terrain: interrupted: {done} of {plan.total} runs recorded in "
              f"{out / 'results.db'}; run the same command with --resume to complete it",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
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


def run_report(args: argparse.Namespace, con: Console) -> int:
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
