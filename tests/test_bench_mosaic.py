"""A ``bench`` campaign over a mosaic prepares the mosaic's per-tile gradient bounds on the
campaign's own cluster before its runs (bench/prepare.py ``campaign_grid_tasks``), and the
runs' maps read them (``tile_grids.with_tile_grids``): the tasks and the reading checked
serially by default, the whole campaign on a cluster with ``-m slow``."""

from __future__ import annotations

import dataclasses
import textwrap

import numpy as np
import pytest
from tile_sets import X0, Y0, cut_tiles, north_up

from ompl_terrain.bench.campaign import Campaign
from ompl_terrain.bench.prepare import campaign_grid_tasks, prepare_tiles
from ompl_terrain.bench.runner import run_campaign
from ompl_terrain.run.gradient_radii import search_radii
from ompl_terrain.terrain.tile_grids import TileGrids
from ompl_terrain.vehicle.params import VehicleParams

ROWS, COLS = 40, 70  # (1 m cells: a gentle slope cut into four tiles)


def mosaic_scenario(tmp_path):
    """A scenario over a mosaic of four tiles (a gentle slope), and the tiles' folder."""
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
    return scenario, tmp_path / "tiles"


def test_a_campaign_over_a_mosaic_has_its_tiles_prepared_and_its_maps_read_them(
        tmp_path, monkeypatch):
    from ompl_terrain.bench.worker import scenario_from_text

    monkeypatch.setenv("OMPL_TERRAIN_CACHE_DIR", str(tmp_path / "cache"))
    scenario, tiles = mosaic_scenario(tmp_path)
    plan = Campaign([str(scenario)], planners=["hybrid_astar", "rrt"], runs=2,
                    time_limit_s=5.0).build()
    tasks = campaign_grid_tasks(plan.specs)
    radii = search_radii(VehicleParams(), 1.0)
    assert len(tasks) == 4 and {t.radii_m for t in tasks} == {radii}  # (once per tile)
    assert prepare_tiles(tasks).computed == 4
    terrain = scenario_from_text(plan.specs[0].scenario_text,
                                 plan.specs[0].scenario_path).terrain()
    plain = dataclasses.replace(terrain, gradient_source=None)
    for radius in radii:  # the run's map copies them in: the arrays it would compute
        served = terrain.gradient_source(terrain, radius)
        assert served is not None
        np.testing.assert_array_equal(served, plain.max_gradient_within(radius))


@pytest.mark.slow
def test_a_campaign_over_a_mosaic_prepares_its_tiles_on_its_cluster(tmp_path, monkeypatch):
    monkeypatch.setenv("OMPL_TERRAIN_CACHE_DIR", str(tmp_path / "cache"))  # (workers too)
    scenario, tiles = mosaic_scenario(tmp_path)
    outcome = run_campaign(Campaign([str(scenario)], planners=["hybrid_astar"], runs=1,
                                    time_limit_s=20.0), tmp_path / "out", workers=1,
                           report=False)
    assert outcome.ran == 1 and outcome.errors == 0
    grids = TileGrids(tiles)
    radii = search_radii(VehicleParams(), 1.0)
    assert radii and len(grids.mosaic.tiles) == 4
    for tile in grids.mosaic.tiles:
        for radius in radii:
            assert grids.cached(tile, radius) is not None, (tile.path.name, radius)
