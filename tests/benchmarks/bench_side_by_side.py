#!/usr/bin/env python
"""Run ``bench_search_kernel.py`` for an old checkout and this one (or any named sides),
interleaved, each run in its own process, and print each side's median k nodes per CPU
second, the ratios to the first side, and the CPU model.

Run: ``python tests/benchmarks/bench_side_by_side.py OLD_CHECKOUT [--rounds 3] [-- ARGS]``,
where ``OLD_CHECKOUT`` is a worktree of the code to compare against (``git worktree add
/tmp/old <commit>``) and ``ARGS`` go to ``bench_search_kernel.py`` (e.g. ``--profile paper``)
for both sides. Or name each side, with its own arguments::

    python tests/benchmarks/bench_side_by_side.py --rounds 3 \\
        --side "abea762=/work/abea" \\
        --side "envelope=. --profile envelope" --side "paper=. --profile paper"

(``NAME=CHECKOUT [ARGS...]``; the ratios are to the first side; ``ARGS`` after ``--`` are
added to every side's). Each side's kernels are compiled (or loaded from its own cache)
before the first timed round. The rate is expanded nodes per second of the process's CPU
time over the search (on a shared host the wall clock counts the other sessions' time). The
paths' costs are printed too: code that changes speed only must give the same.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
NEW = HERE.parent.parent
KERNEL = HERE / "bench_search_kernel.py"
RATE = re.compile(r"cost ([\d.]+) s; cpu [\d.]+ s, ([\d.]+) k nodes/cpu-s")


def run_once(checkout: Path, args: list[str]) -> tuple[float, str, str]:
    """One process of ``bench_search_kernel.py --repeats 1`` on ``checkout``: (k nodes per
    CPU second, cost, the CPU line)."""
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    proc = subprocess.run([sys.executable, str(KERNEL), "--repeats", "1", *args], env=env,
                          capture_output=True, text=True, check=True)
    cpu = next(line for line in proc.stdout.splitlines() if line.startswith("cpu:"))
    match = RATE.search(proc.stdout)
    if match is None:
        raise RuntimeError(f"no rate in the output of {checkout}:\n{proc.stdout}")
    return float(match.group(2)), match.group(1), cpu


def parse_side(text: str, common: list[str]) -> tuple[str, Path, list[str]]:
    """``NAME=CHECKOUT [ARGS...]`` -> (name, checkout, arguments)."""
    name, sep, rest = text.partition("=")
    words = shlex.split(rest)
    if not sep or not name or not words:
        raise SystemExit(f"--side {text!r}: expected NAME=CHECKOUT [ARGS...]")
    return name, Path(words[0]).resolve(), [*words[1:], *common]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("old", type=Path, nargs="?",
                        help="checkout of the code to compare against (without --side)")
    parser.add_argument("--side", action="append", default=[],
                        help="NAME=CHECKOUT [ARGS...] (repeatable; replaces OLD_CHECKOUT)")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--no-warm", action="store_true",
                        help="skip the untimed first run of each side (its caches are warm)")
    argv = sys.argv[1:]
    cut = argv.index("--") if "--" in argv else len(argv)
    args = parser.parse_args(argv[:cut])
    common = argv[cut + 1:]  # for bench_search_kernel.py
    if args.side:
        sides = [parse_side(text, common) for text in args.side]
    elif args.old is not None:
        sides = [("old", args.old.resolve(), common), ("new", NEW, common)]
    else:
        parser.error("give OLD_CHECKOUT or --side")
    for _name, checkout, side_args in [] if args.no_warm else sides:
        run_once(checkout, side_args)  # compile each side's kernels untimed
    rates: dict[str, list[float]] = {name: [] for name, _c, _a in sides}
    costs: dict[str, set[str]] = {name: set() for name, _c, _a in sides}
    cpu = ""
    for round_ in range(args.rounds):
        for name, checkout, side_args in sides:
            rate, cost, cpu = run_once(checkout, side_args)
            rates[name].append(rate)
            costs[name].add(cost)
            print(f"round {round_ + 1} {name}: {rate:.1f} k nodes/cpu-s, cost {cost} s",
                  flush=True)
    print(f"{cpu}; {args.rounds} interleaved rounds; load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    base = sides[0][0]
    for name, checkout, side_args in sides:
        med = statistics.median(rates[name])
        # Each round's runs are neighbours in time: their ratio cancels the host's drift.
        paired = statistics.median(n / o for n, o in zip(rates[name], rates[base],
                                                         strict=True))
        print(f"{name} ({checkout} {' '.join(side_args)}): median {med:.1f} k nodes/cpu-s "
              f"{[round(r, 1) for r in rates[name]]}; / {base}: "
              f"{med / statistics.median(rates[base]):.3f} (medians), {paired:.3f} (median "
              f"of the rounds' ratios); costs {sorted(costs[name])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
