"""Per-tile products of a mosaic, each computed on its own: what ``ompl-terrain prepare``
precomputes, serially or on a Dask cluster (:mod:`ompl_terrain.bench.prepare`).

The products are the decimated view's partial statistics
(:mod:`ompl_terrain.terrain.overview`) and the search's gradient bounds for the given radii
(:mod:`ompl_terrain.terrain.tile_grids`), cached per tile by content hash and parameters. A
:class:`TileTask` (a :class:`GridTask`) computes one tile's and writes each file under a
temporary name renamed into place, so a task killed midway leaves nothing half-written,
and a task run twice (a worker lost, its task re-run elsewhere) writes the same bytes'
worth: the cache ends whole and the same whoever computed it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from ompl_terrain.terrain.mosaic import Mosaic, Tile
from ompl_terrain.terrain.overview import (
    DEFAULT_CELL_M,
    _inputs,
    _Job,
    _load_partial,
    _store_partial,
    cache_root,
    hash_folder,
)
from ompl_terrain.terrain.tile_grids import TileGrids


@dataclass(frozen=True)
class TileTask:
    """One tile's decimated-view statistics, to compute unless cached (picklable)."""

    job: _Job
    folder: Path

    @property
    def name(self) -> str:
        """The tile's file name (for progress and errors)."""
        return self.job.tile.path.name

    @property
    def path(self) -> Path:
        """The tile's file."""
        return self.job.tile.path

    def entry(self) -> Path:
        """The tile's cache file (its key hashes the tile's bytes)."""
        return self.folder / f"{self.job.key()}.npz"

    def run(self) -> bool:
        """Compute and store the tile's statistics unless its cache entry is readable;
        True when this call computed them."""
        entry = self.entry()
        if _load_partial(entry) is not None:
            return False
        partial, used = self.job.compute()
        _store_partial(entry, partial, used)
        return True


@dataclass(frozen=True)
class GridTask:
    """One tile's gradient bounds for ``radii_m``, to compute unless cached (picklable)."""

    grids: TileGrids
    tile: Tile
    radii_m: tuple[float, ...]

    @property
    def name(self) -> str:
        """The tile's file name and the product (for progress and errors)."""
        return f"{self.tile.path.name} (gradient bounds)"

    @property
    def path(self) -> Path:
        """The tile's file."""
        return self.tile.path

    def run(self) -> bool:
        """Compute and store the bounds not cached yet; True when this call computed any."""
        return self.grids.compute(self.tile, self.radii_m) > 0


def tile_tasks(dtm: str | os.PathLike[str] | Mosaic, *,
               dsm: str | os.PathLike[str] | Mosaic | None = None,
               cell_m: float = DEFAULT_CELL_M, obstacle_tolerance_m: float = 0.5,
               use_overviews: bool = True, cache_dir: str | os.PathLike[str] | None = None,
               grid_radii_m: tuple[float, ...] = (),
               grids_dir: str | os.PathLike[str] | None = None
               ) -> list[TileTask | GridTask]:
    """One task per tile of the mosaic ``dtm``: the statistics
    :func:`~ompl_terrain.terrain.overview.decimated_view` with the same arguments reads
    from its cache (checked as it checks them); with ``grid_radii_m``, one more per tile:
    its gradient bounds for those radii, into ``grids_dir`` (default
    :class:`~ompl_terrain.terrain.tile_grids.TileGrids`')."""
    mosaic, factor, tol, dsm_mosaic = _inputs(dtm, dsm, cell_m, obstacle_tolerance_m)
    folder = Path(cache_dir) if cache_dir is not None else cache_root() / "decimated"
    tasks: list[TileTask | GridTask] = [
        TileTask(_Job(mosaic, tile, factor, dsm_mosaic, tol, use_overviews,
                      hash_folder(folder)), folder)
        for tile in mosaic.tiles]
    if grid_radii_m:
        tasks += grid_tasks(mosaic, grid_radii_m, grids_dir)
    return tasks


def grid_tasks(dtm: str | os.PathLike[str] | Mosaic, radii_m: tuple[float, ...],
               grids_dir: str | os.PathLike[str] | None = None) -> list[GridTask]:
    """One :class:`GridTask` per tile of the mosaic ``dtm``: its gradient bounds for
    ``radii_m`` into ``grids_dir`` (default
    :class:`~ompl_terrain.terrain.tile_grids.TileGrids`')."""
    grids = TileGrids(dtm, grids_dir)
    return [GridTask(grids, tile, tuple(radii_m)) for tile in grids.mosaic.tiles]
