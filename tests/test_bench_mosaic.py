"""A ``bench`` campaign over a mosaic prepares the mosaic's per-tile gradient bounds on the
campaign's own cluster before its runs (bench/prepare.py ``campaign_grid_tasks``), and the
runs' maps read them (``tile_grids.with_tile_grids``)."""

from __future__ import annotations

import textwrap

import numpy as np
from tile_sets import X0, Y0, cut_tiles, north_up

from ompl_terrain.bench.campaign import Campaign
from ompl_terrain.bench.runner import run_campaign
from ompl_terrain.run.gradient_radii import search_radii
from ompl_terrain.terrain.tile_grids import TileGrids
from ompl_terrain.vehicle.params import VehicleParams

ROWS, COLS = 40, 70  # (1 m cells: a gentle slope cut into four tiles)


def test_a_campaign_over_a_mosaic_prepares_its_tiles_on_its_cluster(tmp_path, monkeypatch):
    monkeypatch.setenv("OMPL_TERRAIN_CACHE_DIR", str(tmp_path / "cache"))  # (workers too)
    yy, xx = np.mgrid[0:ROWS, 0:COLS]
    z = (200.0 + 0.03 * xx + 0.02 * yy + 0.05 * np.sin(xx / 3.0)).astype(np.float32)
    cut_tiles(tmp_path / "tiles", z, (0, 25, ROWS), (0, 30, COLS), transform=north_up(1.0))
    scenario = tmp_path / "mosaic.toml"
    scenario.write_text(textwrap.dedent(f"""
        name = "mosaic"
        frame = "crs"
        [terrain]
        dtm = "tiles"
        [start]
        x = {X0 + 8.0}
        y = {Y0 - 20.0}
        yaw_deg = 0.0
        [goal]
        x = {X0 + 60.0}
        y = {Y0 - 20.0}
        tolerance_m = 2.0
    """))
    outcome = run_campaign(Campaign([str(scenario)], planners=["hybrid_astar"], runs=1,
                                    time_limit_s=20.0), tmp_path / "out", workers=1,
                           report=False)
    assert outcome.ran == 1 and outcome.errors == 0
    grids = TileGrids(tmp_path / "tiles")
    radii = search_radii(VehicleParams(), 1.0)
    assert radii and len(grids.mosaic.tiles) == 4
    for tile in grids.mosaic.tiles:
        for radius in radii:
            assert grids.cached(tile, radius) is not None, (tile.path.name, radius)
