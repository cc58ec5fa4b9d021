"""How many grid cells a map may have: checked before a loader allocates anything.

A GeoTIFF header can declare 60,000 x 60,000 cells in a 442 kB file, and a point cloud
gridded at 1 cm makes millions of cells per square metre. Without a guard the loader
allocates until the machine swaps. A map and the grids planning derives from it (clearance,
gradient bound, the guidance grids) hold up to about :data:`BYTES_PER_CELL` per cell, so by
default a map may use at most half of the memory available when it is loaded.
"""

from __future__ import annotations

import os

from ompl_terrain.errors import TerrainError

BYTES_PER_CELL = 160
"""Bytes per cell of a map and its planning grids (elevation, surface, masks, clearance,
gradient bound, the momentum guidance's 11 speed nodes) (B)."""

CELL_BUDGET_ENV = "OMPL_TERRAIN_MAX_CELLS"
"""Environment variable that sets the cell budget explicitly."""


def available_memory_bytes() -> int:
    """Memory available to a new allocation now (B): ``MemAvailable`` on Linux."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def default_cell_budget() -> int:
    """The cell budget: ``$OMPL_TERRAIN_MAX_CELLS`` if set, else half the available memory
    over :data:`BYTES_PER_CELL`."""
    text = os.environ.get(CELL_BUDGET_ENV)
    if text:
        try:
            value = int(float(text))
        except ValueError:
            raise TerrainError(f"{CELL_BUDGET_ENV} must be a number of cells, got {text!r}") \
                from None
        if value < 4:
            raise TerrainError(f"{CELL_BUDGET_ENV} must be >= 4 cells, got {value}")
        return value
    return max(available_memory_bytes() // 2 // BYTES_PER_CELL, 4)


class CellBudgetError(TerrainError):
    """A map would have more cells than the budget allows (raised before any is read)."""


WINDOW_HINT = "read a window (terrain.crop)"
"""The advice of :func:`check_cells` on reading less (a mosaic's loader names its extent)."""


def check_cells(source: object, rows: int, cols: int, max_cells: int | None = None,
                window_hint: str = WINDOW_HINT) -> None:
    """Raise :class:`CellBudgetError` naming ``source`` when ``rows x cols`` exceeds the
    budget (``max_cells``, default :func:`default_cell_budget`); ``window_hint`` is the
    advice on reading a window."""
    budget = default_cell_budget() if max_cells is None else int(max_cells)
    cells = int(rows) * int(cols)
    if cells > budget:
        raise CellBudgetError(
            f"{source}: the map would have {rows:,} x {cols:,} = {cells:,} cells, beyond the "
            f"budget of {budget:,} (about {BYTES_PER_CELL} B per cell against the memory "
            f"available); {window_hint}, use a coarser resolution, or raise "
            f"the budget with max_cells or ${CELL_BUDGET_ENV}")
