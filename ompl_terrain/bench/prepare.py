"""``ompl-terrain prepare``'s work: a mosaic's per-tile products
(:mod:`ompl_terrain.terrain.tile_products`) computed serially or on a Dask cluster (the
campaigns' :class:`~ompl_terrain.bench.runner.Backend`: local worker processes, or a
scheduler's workers, which must see the same files and cache directory).

A tile whose worker dies is submitted again (up to ``max_attempts`` in all): its task
writes its cache entry atomically, so nothing the dead worker did is left half-written, and
the cache ends as a serial run leaves it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ompl_terrain.bench.campaign import BenchError
from ompl_terrain.terrain.tile_products import GridTask, TileTask, grid_tasks

if TYPE_CHECKING:
    from ompl_terrain.bench.campaign import RunSpec
    from ompl_terrain.bench.runner import Backend
    from ompl_terrain.terrain.mosaic import Mosaic

TileDoneFn = Callable[[str, bool, int, int], None]
"""``on_tile(tile name, computed (not cached), done, total)``, after each tile."""


@dataclass
class PrepareReport:
    """What :func:`prepare_tiles` did."""

    tiles: int = 0
    done: int = 0
    """Tiles finished so far."""
    computed: int = 0
    """Tiles whose products this run computed (the others were cached)."""
    resubmitted: list[str] = field(default_factory=list)
    """Tiles submitted again after their worker died."""


def _run_task(task: TileTask | GridTask) -> bool:
    return task.run()


def prepare_tiles(tasks: list[TileTask | GridTask], backend: Backend | None = None,
                  on_tile: TileDoneFn | None = None, max_attempts: int = 3) -> PrepareReport:
    """Run every task: in this process without ``backend``, else on its cluster."""
    report = PrepareReport(tiles=len(tasks))

    def finished(task: TileTask | GridTask, computed: bool) -> None:
        report.done += 1
        report.computed += int(computed)
        if on_tile is not None:
            on_tile(task.name, computed, report.done, len(tasks))

    if backend is None:
        for task in tasks:
            finished(task, task.run())
        return report
    from distributed import KilledWorker, as_completed

    client = backend.client
    attempts: dict[str, int] = {}
    by_key: dict[str, TileTask | GridTask] = {}
    ac = as_completed(loop=client.loop)

    def submit(task: TileTask | GridTask) -> None:
        n = attempts.get(task.name, 0) + 1
        attempts[task.name] = n
        fut = client.submit(_run_task, task, key=f"ompl-terrain-prepare-{task.name}-{n}",
                            pure=False, retries=0)
        by_key[fut.key] = task
        ac.add(fut)

    for task in tasks:
        submit(task)
    for fut in ac:
        task = by_key.pop(fut.key)
        try:
            computed = bool(fut.result())
        except KilledWorker as exc:
            if attempts[task.name] >= max_attempts:
                raise BenchError(f"tile {task.path}: its worker died "
                                 f"{attempts[task.name]} times ({exc})") from exc
            report.resubmitted.append(task.name)
            submit(task)
            continue
        finally:
            fut.release()
        finished(task, computed)
    return report


def campaign_grid_tasks(specs: Sequence[RunSpec]) -> list[GridTask]:
    """The per-tile gradient bounds the Hybrid-A* runs of a campaign over mosaics read
    (:func:`~ompl_terrain.terrain.tile_grids.with_tile_grids`): for each mosaic a scenario's
    terrain names, the radii of each vehicle and parameters planned across it (one probe
    plan each, :func:`~ompl_terrain.run.gradient_radii.search_radii`)."""
    from ompl_terrain.bench.worker import scenario_from_text
    from ompl_terrain.run.gradient_radii import search_radii
    from ompl_terrain.terrain.mosaic import is_mosaic_source, open_mosaic

    radii: dict[str, set[float]] = {}
    probed: dict[str, tuple[float, ...]] = {}
    mosaics: dict[str, Mosaic] = {}
    for spec in specs:
        scenario = scenario_from_text(spec.scenario_text, spec.scenario_path)
        dtm = scenario.dtm_path()
        if spec.planner != "hybrid_astar" or dtm is None or not is_mosaic_source(dtm):
            continue
        if str(dtm) not in mosaics:
            mosaics[str(dtm)] = open_mosaic(dtm, "DTM")
        res = mosaics[str(dtm)].resolution_m
        vehicle = scenario.case(spec.variant, planners=[spec.planner]).vehicle
        key = repr((vehicle, sorted(spec.planner_params.items()), res))
        if key not in probed:
            probed[key] = search_radii(vehicle, res, spec.planner_params)
        radii.setdefault(str(dtm), set()).update(probed[key])
    return [task for dtm, rs in radii.items()
            for task in grid_tasks(mosaics[dtm], tuple(sorted(rs)))]
