"""Work a second plan on a prepared mosaic used to repeat, now done once or skipped: each
shortcut against the computation it replaces (the same numbers), and its memo against a stale
key (a changed input is recomputed)."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from scipy import ndimage

from ompl_terrain.terrain.map import TerrainMap


# --- a window's clearance when nothing inside it is blocked ----------------------------------
def _edt_clearance(obstacle: np.ndarray, valid: np.ndarray, res: float) -> np.ndarray:
    """The distance transform with the ring outside the map blocked (the general path)."""
    blocked = np.pad(~valid | obstacle, 1, constant_values=True)
    dist = ndimage.distance_transform_edt(~blocked)[1:-1, 1:-1]
    return np.ascontiguousarray(dist * res, dtype=np.float32)


@pytest.mark.parametrize("shape", [(1, 1), (1, 9), (4, 2), (0, 3), (37, 61), (120, 45)])
@pytest.mark.parametrize("res", [1.0, 0.5, 0.3])
def test_an_unblocked_map_s_clearance_is_the_distance_transform_s(shape, res):
    from ompl_terrain.terrain.obstacles import clearance_m, edge_clearance_m

    obstacle, valid = np.zeros(shape, bool), np.ones(shape, bool)
    want = _edt_clearance(obstacle, valid, res)
    got = clearance_m(obstacle, valid, res)
    assert got.dtype == np.float32 and got.shape == shape
    assert np.array_equal(got, want)  # (whole cell counts times res: exact, not close)
    assert np.array_equal(edge_clearance_m(shape, res), want)


def test_one_blocked_cell_takes_the_distance_transform():
    # The shortcut holds only with nothing blocked inside: a single obstacle or invalid cell
    # changes the distances around it, which the edge's distance alone would miss.
    from ompl_terrain.terrain.obstacles import clearance_m, edge_clearance_m

    for what in ("obstacle", "invalid"):
        obstacle, valid = np.zeros((40, 50), bool), np.ones((40, 50), bool)
        (obstacle if what == "obstacle" else valid)[20, 25] = what == "obstacle"
        got = clearance_m(obstacle, valid, 0.5)
        assert np.array_equal(got, _edt_clearance(obstacle, valid, 0.5))
        assert got[20, 25] == 0.0 and got[20, 27] == pytest.approx(1.0)
        assert not np.array_equal(got, edge_clearance_m((40, 50), 0.5))


# --- the body's clearance samples along a re-simulated path ----------------------------------
def _sample_poses(dense: np.ndarray, step_m: float) -> tuple[np.ndarray, ...]:
    """The samples as the docstring states them, interval by interval: each row, and
    ``n = ceil(length / step)`` (at least 1) evenly spaced poses up to the next row."""
    x, y, yaw = dense[:, 1], dense[:, 2], np.unwrap(dense[:, 4])
    xs, ys, yaws = [x[0]], [y[0]], [yaw[0]]
    for k in range(len(x) - 1):
        n = max(int(math.ceil(math.hypot(x[k + 1] - x[k], y[k + 1] - y[k]) / step_m)), 1)
        for s in range(1, n + 1):
            f = s / n
            xs.append(x[k] + f * (x[k + 1] - x[k]))
            ys.append(y[k] + f * (y[k + 1] - y[k]))
            yaws.append(yaw[k] + f * (yaw[k + 1] - yaw[k]))
    return np.array(xs), np.array(ys), np.array(yaws)


def test_body_clearance_samples_every_interval_as_documented(monkeypatch):
    from ompl_terrain.ompl_glue.problem import TerrainProblem
    from ompl_terrain.run import resimulate as rs
    from ompl_terrain.vehicle.params import VehicleParams

    terrain = TerrainMap(np.zeros((60, 80)), np.zeros((60, 80), bool), np.ones((60, 80), bool),
                         0.5)
    problem = TerrainProblem(terrain, VehicleParams(), (10.0, 10.0, 0.0), (30.0, 20.0))
    rng = np.random.default_rng(5)
    m = 40
    dense = np.zeros((m, 8))
    dense[:, 1] = 10.0 + np.cumsum(rng.uniform(0.0, 0.7, m))
    dense[:, 2] = 10.0 + np.cumsum(rng.uniform(-0.2, 0.3, m))
    dense[10, 1:3] = dense[9, 1:3]  # (an interval of 0 m: one sample)
    dense[:, 4] = np.cumsum(rng.uniform(-0.5, 0.5, m))
    seen = {}

    def fake(obst, valid, res, vehicle, xs, ys, yaws):
        seen.update(xs=xs.copy(), ys=ys.copy(), yaws=yaws.copy())
        return np.arange(xs.size, dtype=float)[::-1]  # distinct values, least last

    monkeypatch.setattr(rs, "body_clearance_m", fake)
    got = rs.body_clearance_along(problem, dense)
    xs, ys, yaws = _sample_poses(dense, rs.CLEARANCE_STEP_M)
    assert np.array_equal(seen["xs"], xs) and np.array_equal(seen["ys"], ys)
    assert np.array_equal(seen["yaws"], yaws)
    # One value per row, each the least of a run of samples (the runs cover them all).
    per_sample = np.arange(xs.size, dtype=float)[::-1]
    assert got.shape == (m,) and got[-1] == 0.0 and set(got) <= set(per_sample)
    assert np.all(np.diff(got) < 0)


# --- warm-up once per configuration and vehicle ----------------------------------------------
def test_warm_up_runs_once_per_configuration_and_vehicle(monkeypatch):
    from ompl_terrain.planners import warmup
    from ompl_terrain.planners.search import SearchConfig
    from ompl_terrain.vehicle.params import VehicleParams

    calls = []
    corridor = warmup.reversing_corridor

    def counted():
        calls.append(1)
        return corridor()

    monkeypatch.setattr(warmup, "reversing_corridor", counted)
    # (a configuration no other test warms up: its first call here runs)
    config = SearchConfig(primitive_length_m=2.0625)
    first = warmup.warm_up(config, VehicleParams())
    assert calls == [1] and first and set(first) == {"exact"}
    again = warmup.warm_up(SearchConfig(primitive_length_m=2.0625), VehicleParams())
    assert calls == [1] and again == first and again is not first
    warmup.warm_up(config, VehicleParams(max_speed_m_s=VehicleParams().max_speed_m_s * 0.9))
    assert calls == [1, 1]  # another vehicle: warmed up again


# --- tiles' content hashes remembered by the file's identity ---------------------------------
def _write(path, data: bytes) -> None:
    with open(path, "wb") as f:
        f.write(data)


def test_a_remembered_hash_is_the_content_hash_and_skips_the_read(tmp_path, monkeypatch):
    from ompl_terrain.terrain import tile_hashes

    tile = tmp_path / "tile.tif"
    _write(tile, b"elevations" * 1000)
    memo = tmp_path / "hashes"
    want = tile_hashes.content_hash(tile)
    assert tile_hashes.remembered_hash(tile, memo) == want
    assert tile_hashes.remembered_hash(tile, None) == want
    reads = []
    monkeypatch.setattr(tile_hashes, "content_hash", lambda p: reads.append(p) or "read")
    assert tile_hashes.remembered_hash(tile, memo) == want and not reads


@pytest.mark.parametrize("change", ["same size, times set back", "replaced by a copy",
                                    "entry corrupted"])
def test_a_changed_tile_is_hashed_again(tmp_path, change):
    from ompl_terrain.terrain import tile_hashes

    tile, memo = tmp_path / "tile.tif", tmp_path / "hashes"
    _write(tile, b"a" * 4096)
    old = tile_hashes.remembered_hash(tile, memo)
    st = os.stat(tile)
    if change == "same size, times set back":
        _write(tile, b"b" * 4096)  # (in place: same inode, same size)
        os.utime(tile, ns=(st.st_atime_ns, st.st_mtime_ns))  # only the status time differs
        assert os.stat(tile).st_mtime_ns == st.st_mtime_ns
    elif change == "replaced by a copy":
        other = tmp_path / "other.tif"
        _write(other, b"c" * 4096)
        os.utime(other, ns=(st.st_atime_ns, st.st_mtime_ns))
        os.replace(other, tile)
    else:
        for entry in memo.iterdir():
            entry.write_text('{"path": ')
    new = tile_hashes.remembered_hash(tile, memo)
    assert new == tile_hashes.content_hash(tile)
    assert (new == old) == (change == "entry corrupted")


def test_a_view_recomputes_a_changed_tile_and_only_that(tmp_path):
    import rasterio
    from affine import Affine

    from ompl_terrain.terrain.overview import decimated_view

    folder = tmp_path / "tiles"
    folder.mkdir()
    rng = np.random.default_rng(2)
    for j in range(3):
        with rasterio.open(folder / f"t{j}.tif", "w", driver="GTiff", width=16, height=16,
                           count=1, dtype="float32", crs="EPSG:3794",
                           transform=Affine(1.0, 0.0, 1000.0 + 16 * j, 0.0, -1.0, 5016.0)
                           ) as ds:
            ds.write(rng.uniform(0.0, 2.0, (16, 16)).astype(np.float32), 1)
    cache = tmp_path / "cache"
    first = decimated_view(folder, cell_m=4.0, cache_dir=cache)
    assert first.tiles_computed == 3
    with rasterio.open(folder / "t1.tif", "r+") as ds:  # (rewritten in place)
        ds.write(np.full((16, 16), 7.0, np.float32), 1)
    again = decimated_view(folder, cell_m=4.0, cache_dir=cache)
    assert (again.tiles_computed, again.tiles_cached) == (1, 2)
    assert np.allclose(again.elevation_m[:, 4:8], 7.0)
    assert np.array_equal(again.elevation_m[:, :4], first.elevation_m[:, :4])


def test_a_cached_view_is_the_view_assembled_from_its_tiles(tmp_path):
    import dataclasses

    import rasterio
    from affine import Affine

    from ompl_terrain.terrain.overview import decimated_view

    folder = tmp_path / "tiles"
    folder.mkdir()
    rng = np.random.default_rng(4)
    for i, j in ((0, 0), (0, 1), (1, 1)):  # (an L: the missing tile is a gap)
        z = rng.uniform(0.0, 3.0, (12, 20)).astype(np.float32)
        z[3, 4] = -9999.0  # nodata
        with rasterio.open(folder / f"t{i}{j}.tif", "w", driver="GTiff", width=20, height=12,
                           count=1, dtype="float32", crs="EPSG:3794", nodata=-9999.0,
                           transform=Affine(0.5, 0.0, 100.0 + 10.0 * j, 0.0, -0.5,
                                            506.0 - 6.0 * i)) as ds:
            ds.write(z, 1)
    cache = tmp_path / "cache"
    assembled = decimated_view(folder, cell_m=2.0, cache_dir=cache)
    whole = list(cache.glob("view-*.npz"))
    assert assembled.tiles_computed == 3 and len(whole) == 1
    cached = decimated_view(folder, cell_m=2.0, cache_dir=cache)
    assert (cached.tiles_computed, cached.tiles_cached) == (0, 3)
    for f in dataclasses.fields(assembled):
        a, b = getattr(assembled, f.name), getattr(cached, f.name)
        if isinstance(a, np.ndarray):
            assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True), f.name
        elif f.name not in ("tiles_computed", "tiles_cached"):
            assert a == b, f.name
    # Another parameter is another view; the tiles' statistics are reused by neither.
    other = decimated_view(folder, cell_m=1.0, cache_dir=cache)
    assert other.shape == (2 * assembled.shape[0], 2 * assembled.shape[1])
    assert len(list(cache.glob("view-*.npz"))) == 2
    # A half-written or foreign file under the view's name is assembled again.
    whole[0].write_bytes(b"not a view")
    again = decimated_view(folder, cell_m=2.0, cache_dir=cache)
    assert again.tiles_cached == 3 and np.array_equal(again.elevation_m, assembled.elevation_m,
                                                      equal_nan=True)


# --- plan() without its re-simulation, for a caller that re-simulates what it reports -------
def test_an_unreplayed_plan_is_the_planner_s_path_and_no_success():
    from ompl_terrain.ompl_glue.problem import TerrainProblem
    from ompl_terrain.run.plan import plan
    from ompl_terrain.run.resimulate import resimulate
    from ompl_terrain.run.result import STATUSES
    from ompl_terrain.vehicle.params import VehicleParams

    x = (np.arange(60) + 0.5)[None, :] * np.ones((50, 1))
    terrain = TerrainMap(0.03 * x, np.zeros((50, 60), bool), np.ones((50, 60), bool), 1.0)
    problem = TerrainProblem(terrain, VehicleParams(), (8.0, 10.0, 0.3), (48.0, 38.0))
    options = {"seed": 1, "smooth": False, "planner_params": {"anytime": False}}
    replayed = plan(problem, "hybrid_astar", **options)
    raw = plan(problem, "hybrid_astar", replay=False, **options)
    assert replayed.status == "exact", replayed.reason
    assert raw.status == "unreplayed" in STATUSES and not raw.success
    assert raw.x is None
    np.testing.assert_array_equal(raw.states, replayed.states)
    np.testing.assert_array_equal(raw.controls, replayed.controls)
    # What the caller re-simulates is plan()'s own re-simulation.
    res = resimulate(problem, raw.controls, raw.durations, raw.states, math.inf)
    np.testing.assert_array_equal(res.dense[:, 1], replayed.x)
    assert res.travel_time_s == replayed.resim_travel_time_s
