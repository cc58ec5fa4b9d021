"""Subcommands of ``ompl-terrain`` for benchmark campaigns (filled in by the bench issue)."""

from __future__ import annotations

import argparse


def add_bench_commands(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    """Register ``bench`` and ``report`` (none yet: campaigns are not implemented)."""
    return None
