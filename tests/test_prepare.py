"""``ompl-terrain prepare`` (bench/prepare.py, terrain/tile_products.py): the per-tile
statistics and gradient bounds a serial run caches are what the decimated view and a
window's assembly read, and a Dask run with a worker killed midway leaves the same cache,
entry for entry."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest
from tile_sets import cut_tiles, north_up, rough_dtm

from ompl_terrain.bench.prepare import prepare_tiles
from ompl_terrain.terrain.mosaic import open_mosaic
from ompl_terrain.terrain.overview import decimated_view
from ompl_terrain.terrain.raster import load_geotiff
from ompl_terrain.terrain.tile_grids import TileGrids
from ompl_terrain.terrain.tile_products import tile_tasks

ROWS, COLS = 1200, 1600
EDGES_R = (0, 300, 600, 900, ROWS)
EDGES_C = (0, 400, 800, 1200, COLS)  # 16 tiles
RADII_M = (1.8, 4.4)  # (gradient bounds: about the default car's search's)


@pytest.fixture(scope="module")
def tiles(tmp_path_factory):
    root = tmp_path_factory.mktemp("prepare")
    cut_tiles(root / "tiles", rough_dtm(ROWS, COLS), EDGES_R, EDGES_C,
              transform=north_up(res=1.0))
    return root / "tiles"


def entries(folder):
    """Every cache entry's arrays, by file name (the view's, then the grids')."""
    out = {}
    for path in sorted(folder.glob("*.npz")):
        with np.load(path) as f:
            out[path.name] = {k: f[k] for k in f.files}
    for path in sorted((folder / "grids").glob("*.npy")):
        out[path.name] = {"grid": np.load(path)}
    return out


def tasks(tiles, cache):
    return tile_tasks(tiles, cache_dir=cache, grid_radii_m=RADII_M, grids_dir=cache / "grids")


def test_a_serial_prepare_caches_what_the_view_reads(tiles, tmp_path):
    cache = tmp_path / "cache"
    report = prepare_tiles(tasks(tiles, cache))
    assert (report.tiles, report.computed) == (32, 32)
    view = decimated_view(tiles, cache_dir=cache)
    assert (view.tiles_computed, view.tiles_cached) == (0, 16)
    assert prepare_tiles(tasks(tiles, cache)).computed == 0
    view_mosaic = open_mosaic(tiles)
    grids = TileGrids(view_mosaic, cache / "grids")
    xmin, ymin, xmax, ymax = view_mosaic.bounds
    window = load_geotiff(view_mosaic, window=(xmin + 350, ymin + 250, xmax - 350, ymax - 250))
    for radius in RADII_M:  # (every tile it touches cached: assembled, not computed)
        np.testing.assert_array_equal(grids.window_bound(window, radius),
                                      window.max_gradient_within(radius))


def test_a_worker_killed_midway_loses_nothing(tiles, tmp_path):
    from ompl_terrain.bench.runner import Backend

    serial = tmp_path / "serial"
    prepare_tiles(tasks(tiles, serial))
    cache = tmp_path / "cluster"
    killed: list[int] = []
    backend = Backend(workers=2)
    try:
        client = backend.client
        pids = dict(client.run(os.getpid))

        def kill_one(_name, _computed, done, _total):
            if killed:
                return
            # A worker with a tile in hand (the other took the next as this one finished).
            busy = [w for w, keys in client.processing().items() if keys] or list(pids)
            pid = pids[busy[0]]
            os.kill(pid, signal.SIGKILL)  # (a process this test's cluster started)
            killed.append(pid)

        report = prepare_tiles(tasks(tiles, cache), backend, on_tile=kill_one)
    finally:
        backend.close()
    assert killed and report.done == report.tiles == 32
    got, want = entries(cache), entries(serial)
    assert sorted(got) == sorted(want)
    for name, arrays in want.items():
        for key, value in arrays.items():
            np.testing.assert_array_equal(got[name][key], value, err_msg=f"{name}: {key}")
    assert len(got) == 16 + 16 * 2 * len(RADII_M)  # (a bound and a validity per radius)
    assert not list(cache.rglob(".*.tmp"))  # nothing half-written left behind


def test_cli_prepare_says_what_it_did(tiles, tmp_path, monkeypatch, capsys):
    from ompl_terrain.cli import main as cli

    monkeypatch.setenv("OMPL_TERRAIN_CACHE_DIR", str(tmp_path / "cache"))
    assert cli.main(["prepare", str(tiles), "--no-grids"]) == 0
    assert "prepared 16 tile products in this process: 16 computed, 0 already cached" in \
        capsys.readouterr().out
    assert cli.main(["prepare", str(tiles), "--workers", "2"]) == 2
    assert "--workers goes with --cluster" in capsys.readouterr().err


def test_cli_prepare_on_a_cluster_without_dask_says_what_to_install(tiles, monkeypatch,
                                                                    capsys):
    import sys

    from ompl_terrain.cli import main as cli

    monkeypatch.setitem(sys.modules, "distributed", None)  # (import distributed fails)
    assert cli.main(["prepare", str(tiles), "--cluster"]) == 2
    assert "install it with: pip install 'ompl_terrain[cluster]'" in capsys.readouterr().err
