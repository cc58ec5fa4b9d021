"""Benchmark campaigns: scenarios × variants × planners × seeded runs, on local processes or a
Dask cluster, with results in SQLite, OMPL benchmark logs, a Planner Arena database and an
HTML/Markdown report.

>>> from ompl_terrain.bench import Campaign, run_campaign               # doctest: +SKIP
>>> outcome = run_campaign(Campaign(["smoke"], planners=["hybrid_astar", "rrt"], runs=3,
...                                 time_limit_s=5.0), "out/bench-smoke", workers=2)
>>> outcome.files                                                       # doctest: +SKIP

Modules: :mod:`~ompl_terrain.bench.campaign` (definitions, run specs, fingerprints),
:mod:`~ompl_terrain.bench.worker` (the task run in a worker), :mod:`~ompl_terrain.bench.runner`
(Dask execution, retry-once, :func:`run_campaign`), :mod:`~ompl_terrain.bench.store`
(``results.db``), :mod:`~ompl_terrain.bench.ompl_log` (OMPL logs, ``planner_arena.db``),
:mod:`~ompl_terrain.bench.report` (HTML and Markdown); the ``bench`` and ``report``
commands are :mod:`ompl_terrain.cli.bench`.
"""

from __future__ import annotations

from typing import Any

__all__ = ["BenchError", "Campaign", "CampaignPlan", "RunSpec", "run_campaign",
           "write_report", "export_ompl", "ResultStore", "run_task"]

_LAZY = {
    "BenchError": "ompl_terrain.bench.campaign",
    "Campaign": "ompl_terrain.bench.campaign",
    "CampaignPlan": "ompl_terrain.bench.campaign",
    "RunSpec": "ompl_terrain.bench.campaign",
    "run_campaign": "ompl_terrain.bench.runner",
    "write_report": "ompl_terrain.bench.report",
    "export_ompl": "ompl_terrain.bench.ompl_log",
    "ResultStore": "ompl_terrain.bench.store",
    "run_task": "ompl_terrain.bench.worker",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'ompl_terrain.bench' has no attribute {name!r}")
