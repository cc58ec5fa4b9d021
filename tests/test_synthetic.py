"""Oracles about the geometry of the synthetic terrains (not snapshots)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage
from scipy.spatial import cKDTree

from ompl_terrain.errors import TerrainError
from ompl_terrain.terrain import synthetic as S
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle.params import VehicleParams

DRIVABLE_DEG = 9.0  # just below the default vehicle's 9.58 deg steady-state climb


# --- helpers -------------------------------------------------------------------------------
def connected(m: TerrainMap, mask: np.ndarray, a, b) -> bool:
    """Whether local points ``a`` and ``b`` lie in one 4-connected component of ``mask``."""
    lab, _ = ndimage.label(mask)
    la, lb = lab[m.cell_of_local(a[0], a[1])], lab[m.cell_of_local(b[0], b[1])]
    return bool(la != 0 and la == lb)


def cell_centres(m: TerrainMap) -> tuple[np.ndarray, np.ndarray]:
    rows, cols = m.shape
    return np.meshgrid((np.arange(cols) + 0.5) * m.resolution_m,
                       (np.arange(rows) + 0.5) * m.resolution_m)


def distance_to(m: TerrainMap, polyline_xy: np.ndarray) -> np.ndarray:
    X, Y = cell_centres(m)
    d, _ = cKDTree(polyline_xy).query(np.column_stack([X.ravel(), Y.ravel()]))
    return d.reshape(m.shape)


def centreline_slopes_deg(m: TerrainMap, xy: np.ndarray, step_m: float = 2.0) -> np.ndarray:
    """DTM slope (deg) between consecutive points ``step_m`` apart along a polyline."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    si = np.arange(0.0, s[-1], step_m)
    x, y = np.interp(si, s, xy[:, 0]), np.interp(si, s, xy[:, 1])
    z = np.array([m.elevation_at(a, b) for a, b in zip(x, y, strict=True)])
    return np.degrees(np.arctan(np.abs(np.diff(z)) / step_m))


def line_slopes_deg(m: TerrainMap, a, b, step_m: float = 0.5) -> np.ndarray:
    """Uphill-positive slope (deg) along the heading a -> b, sampled on the segment."""
    h = math.atan2(b[1] - a[1], b[0] - a[0])
    t = np.arange(0.0, math.hypot(b[0] - a[0], b[1] - a[1]), step_m)
    return np.array([m.slope_along_deg(a[0] + u * math.cos(h), a[1] + u * math.sin(h), h)
                     for u in t])


def line_cells_max_slope(m: TerrainMap, a, b) -> float:
    sl = m.slope_grid_deg()
    n = int(math.hypot(b[0] - a[0], b[1] - a[1]) / (0.5 * m.resolution_m)) + 2
    cells = {m.cell_of_local(a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t)
             for t in np.linspace(0.0, 1.0, n)}
    return max(float(sl[i, j]) for i, j in cells)


def assert_dsm_consistent(m: TerrainMap) -> None:
    assert m.valid.all()
    if m.surface_m is None:
        assert not m.obstacle.any()
    else:
        assert np.array_equal(m.obstacle, (m.surface_m - m.elevation_m) > 0.5)
        assert (m.surface_m >= m.elevation_m).all()


@pytest.fixture(scope="module")
def quarry0():
    return S.quarry(seed=0), S.quarry_poses(seed=0)


@pytest.fixture(scope="module")
def pits0():
    return S.two_pits(seed=0), S.two_pits_poses(seed=0)


@pytest.fixture(scope="module")
def hill0():
    return S.switchback_hill(seed=0), S.switchback_hill_poses(seed=0)


# --- determinism ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["quarry", "two_pits", "switchback_hill", "smoke"])
def test_same_seed_same_arrays_different_seed_different(name):
    a, b, c = S.generate(name, seed=3), S.generate(name, seed=3), S.generate(name, seed=4)
    assert np.array_equal(a.elevation_m, b.elevation_m)
    assert np.array_equal(a.obstacle, b.obstacle)
    if a.surface_m is not None:
        assert np.array_equal(a.surface_m, b.surface_m)
    assert a.fingerprint() == b.fingerprint()
    assert not np.array_equal(a.elevation_m, c.elevation_m)
    assert a.fingerprint() != c.fingerprint()


@pytest.mark.parametrize("name", sorted(S.GENERATORS))
def test_every_generator_defaults(name):
    m = S.generate(name)
    p = S.poses(name)
    assert isinstance(m, TerrainMap)
    assert m.resolution_m == 1.0
    assert_dsm_consistent(m)
    sx, sy, psi = p["start"]
    gx, gy = p["goal"]
    assert math.isfinite(psi)
    for x, y in ((sx, sy), (gx, gy)):
        assert m.inside(x, y) and m.is_free(x, y)


# --- flat / tilted -------------------------------------------------------------------------
def test_flat_and_tilted_plane():
    m = S.flat(width_m=50, height_m=30, elevation_m=12.5)
    assert m.shape == (30, 50) and (m.elevation_m == 12.5).all()
    t = S.tilted_plane(width_m=100, height_m=80, slope_x_deg=10.0, slope_y_deg=-5.0)
    gx, gy = t.gradient_at(40.3, 33.7)
    assert gx == pytest.approx(math.tan(math.radians(10.0)), abs=1e-9)
    assert gy == pytest.approx(math.tan(math.radians(-5.0)), abs=1e-9)
    assert t.slope_along_deg(50, 40, 0.0) == pytest.approx(10.0, abs=1e-9)
    assert t.elevation_at(0.5, 0.5) == pytest.approx(0.5 * math.tan(math.radians(10))
                                                     - 0.5 * math.tan(math.radians(5)))


# --- wall with gap -------------------------------------------------------------------------
def test_wall_with_gap_geometry():
    m = S.wall_with_gap()
    p = S.wall_with_gap_poses()
    assert_dsm_consistent(m)
    assert (m.elevation_m == 0).all()
    gx, gy = p["gap_xy"]
    assert (gx, gy) == (100.0, 150.0)
    assert m.is_free(gx, gy) and m.is_free(gx, gy + 4.0)
    assert m.is_obstacle(gx, gy + 6.0) and m.is_obstacle(gx, 100.0) and m.is_obstacle(101.5, 10)
    assert not m.is_obstacle(97.5, 100.0) and not m.is_obstacle(102.5, 100.0)
    free = ~m.obstacle
    assert connected(m, free, p["start"], p["goal"])
    narrow = S.wall_with_gap(gap_width_m=2.0)
    assert narrow.obstacle[:, 98].sum() == 200 - 2  # a 2 m gap is two cells
    assert connected(narrow, ~narrow.obstacle, p["start"], p["goal"])
    no_gap = ~m.obstacle & ~((np.abs(cell_centres(m)[1] - gy) < 5.0)
                             & (np.abs(cell_centres(m)[0] - gx) < 2.0))
    assert not connected(m, no_gap, p["start"], p["goal"])


# --- quarry --------------------------------------------------------------------------------
def test_quarry_floor_rim_and_steep_walls_around_start(quarry0):
    m, p = quarry0
    sx, sy, _ = p["start"]
    assert m.elevation_at(sx, sy) == pytest.approx(-20.0, abs=0.5)
    assert m.elevation_at(*p["goal"]) == pytest.approx(0.0, abs=1.01)
    x0, y0, x1, y1, _ = p["floor_rect_m"]
    # walls north, east and south of the start: far steeper than the vehicle can climb
    for end in ((sx, y1 + 25.0), (m.width_m - 1.0, sy), (sx, y0 - 25.0)):
        assert line_cells_max_slope(m, (sx, sy), end) >= 25.0
    vmax = math.degrees(VehicleParams().max_climbable_slope_rad())
    assert line_cells_max_slope(m, (sx, sy), (sx, y1 + 25.0)) > 2.5 * vmax


def test_quarry_ramp_is_graded_and_wide(quarry0):
    m, p = quarry0
    xy = p["ramp_centreline_xy"]
    slopes = centreline_slopes_deg(m, xy)
    assert slopes.max() <= 7.5
    assert p["ramp_climb_length_m"] >= 20.0 / math.tan(math.radians(7.5))
    d = distance_to(m, xy)
    sl = m.slope_grid_deg()
    assert sl[d <= 4.0].max() <= DRIVABLE_DEG  # >= 8 m wide drivable strip
    # the foot is on the floor, the top at rim level
    assert m.elevation_at(*p["ramp_lead_in_xy"]) == pytest.approx(-20.0, abs=0.05)
    assert m.elevation_at(*p["ramp_top_xy"]) == pytest.approx(0.0, abs=1.01)


def test_quarry_ramp_is_the_only_way_out(quarry0):
    m, p = quarry0
    drivable = m.slope_grid_deg() <= DRIVABLE_DEG
    assert connected(m, drivable, p["start"], p["goal"])
    assert connected(m, drivable, p["ramp_lead_in_xy"], p["ramp_top_xy"])
    ramp = distance_to(m, p["ramp_centreline_xy"]) <= 0.5 * p["ramp_width_m"] + 2.0
    assert not connected(m, drivable & ~ramp, p["start"], p["goal"])
    closed = S.quarry(seed=0, with_ramp=False)
    assert not connected(closed, closed.slope_grid_deg() <= DRIVABLE_DEG, p["start"], p["goal"])


def test_quarry_obstacles_near_start_leave_a_way_between_them(quarry0):
    m, p = quarry0
    assert_dsm_consistent(m)
    xmin, ymin, xmax, ymax = p["obstacle_region_m"]
    X, Y = cell_centres(m)
    band = (X >= xmin - 4) & (X <= xmax + 4) & (Y >= ymin - 4) & (Y <= ymax + 4)
    _, n_band = ndimage.label(m.obstacle & band)
    assert n_band >= 8
    assert xmin > p["ramp_lead_in_xy"][0] and xmax < p["start"][0]
    # with obstacles grown by 2 m (vehicle clearance) the start still reaches the ramp
    free = (m.slope_grid_deg() <= DRIVABLE_DEG) & ~ndimage.binary_dilation(m.obstacle,
                                                                           iterations=2)
    assert connected(m, free, p["start"], p["ramp_lead_in_xy"])
    assert connected(m, free, p["start"], p["goal"])
    for seed in (1, 2):
        q = S.quarry(seed=seed)
        free = (q.slope_grid_deg() <= DRIVABLE_DEG) & ~ndimage.binary_dilation(q.obstacle,
                                                                               iterations=2)
        assert connected(q, free, p["start"], p["goal"])


# --- two pits ------------------------------------------------------------------------------
def test_two_pits_passage_is_the_only_connection(pits0):
    m, p = pits0
    drivable = m.slope_grid_deg() <= DRIVABLE_DEG
    assert connected(m, drivable, p["start"], p["goal_floor"])
    X, _ = cell_centres(m)
    gap = (X > p["pit_a_rect_m"][2]) & (X < p["pit_b_rect_m"][0])
    passage = (distance_to(m, p["passage_centreline_xy"]) <= 0.5 * p["passage_width_m"] + 3.0)
    assert not connected(m, drivable & ~(passage & gap), p["start"], p["goal_floor"])
    # pit A has no other exit: the rim is reached only through the passage and B's ramp
    assert p["goal"] == p["goal_rim"]
    assert connected(m, drivable, p["start"], p["goal"])
    assert not connected(m, drivable & ~(passage & gap), p["start"], p["goal"])
    ramp = distance_to(m, p["ramp_centreline_xy"]) <= 5.0 + 2.0
    assert not connected(m, drivable & ~ramp, p["goal_floor"], p["goal"])
    assert m.elevation_at(*p["start"][:2]) == pytest.approx(p["pit_a_floor_z_m"], abs=0.5)
    assert m.elevation_at(*p["goal_floor"]) == pytest.approx(p["pit_b_floor_z_m"], abs=0.5)
    assert m.elevation_at(*p["goal"]) == pytest.approx(0.0, abs=1.01)
    closed = S.two_pits(exit_ramp=False)
    q = S.two_pits_poses(exit_ramp=False)
    assert q["goal"] == q["goal_floor"] and "goal_rim" not in q
    assert connected(closed, closed.slope_grid_deg() <= DRIVABLE_DEG, q["start"], q["goal"])


def test_two_pits_passage_is_narrow_and_bends(pits0):
    m, p = pits0
    c = p["passage_centreline_xy"]
    x_a, x_b = p["pit_a_rect_m"][2], p["pit_b_rect_m"][0]
    inner = c[(c[:, 0] > x_a + 8.0) & (c[:, 0] < x_b - 8.0)]
    y0 = p["start"][1]
    assert inner[:, 1].max() - y0 >= 10.0 and y0 - inner[:, 1].min() >= 10.0  # S-bend
    # the drivable strip the floors connect through is the passage itself, 8 m wide
    # (the cells touching the walls are steep on a 1 m grid)
    sl = m.slope_grid_deg()
    X, _ = cell_centres(m)
    d = distance_to(m, inner)
    gap = (X > x_a + 8.0) & (X < x_b - 8.0) & (d < 20.0)
    lab, _ = ndimage.label(sl <= DRIVABLE_DEG)
    main = lab == lab[m.cell_of_local(*p["start"][:2])]
    low = m.elevation_m < p["pit_a_floor_z_m"] + 8.0  # in the slot, not on the rim above it
    assert d[gap & main & low].max() <= 0.5 * p["passage_width_m"] + 0.5
    assert sl[gap & (d <= 0.5 * p["passage_width_m"] - 1.5)].max() <= DRIVABLE_DEG
    assert line_cells_max_slope(m, inner[len(inner) // 2],
                                inner[len(inner) // 2] + np.array([0.0, 25.0])) >= 25.0


# --- switchback hill -----------------------------------------------------------------------
def test_hill_direct_line_too_steep_for_default_vehicle_but_smooth(hill0):
    m, p = hill0
    a, b = p["direct_line_xy"]
    slopes = line_slopes_deg(m, a, b)
    vmax = math.degrees(VehicleParams().max_climbable_slope_rad())
    vmax_strong = math.degrees(VehicleParams(drive_torque_nm=2.2 * 65).max_climbable_slope_rad())
    assert slopes.max() > vmax
    assert (slopes > vmax).sum() * 0.5 >= 50.0  # a sustained climb, not a spike
    assert 13.0 <= slopes.max() <= 18.0
    assert slopes.max() < min(30.0, vmax_strong)
    assert m.elevation_at(*b) - m.elevation_at(*a) == pytest.approx(25.0, abs=1.0)


def test_hill_gullies_block_contour_traverses(hill0):
    m, p = hill0
    x_line = p["direct_line_xy"][0][0]
    vmax = math.degrees(VehicleParams().max_climbable_slope_rad())
    for y in (110.0, 130.0, 150.0):
        east = line_slopes_deg(m, (x_line - 20.0, y), (x_line + 20.0, y))
        west = line_slopes_deg(m, (x_line + 20.0, y), (x_line - 20.0, y))
        assert east.max() > vmax and west.max() > vmax
    flat_face = S.switchback_hill(gully_slope_deg=0.0)
    east = line_slopes_deg(flat_face, (x_line - 20.0, 130.0), (x_line + 20.0, 130.0))
    assert abs(east).max() < 3.0


def test_hill_roads_are_graded_routes_to_the_top(hill0):
    m, p = hill0
    sl = m.slope_grid_deg()
    haul, zig = p["haul_road_centreline_xy"], p["switchback_centreline_xy"]
    assert centreline_slopes_deg(m, haul).max() <= p["haul_road_grade_deg"] + 0.5
    assert centreline_slopes_deg(m, zig).max() <= p["switchback_grade_deg"] + 0.5
    assert _polyline_len(zig) > 1.3 * _polyline_len(haul)  # the long zigzag
    near_haul = distance_to(m, haul) <= 0.5 * p["road_width_m"] + 4.0
    near_zig = distance_to(m, zig) <= 0.5 * p["road_width_m"] + 4.0
    start, goal = p["start"], p["goal"]
    assert connected(m, sl <= DRIVABLE_DEG, start, goal)
    assert not connected(m, (sl <= DRIVABLE_DEG) & ~near_haul & ~near_zig, start, goal)
    # a vehicle limited to 8 deg can use the 7 deg haul road; one limited to 6.5 deg cannot,
    # and needs the 5 deg switchback
    assert connected(m, (sl <= 8.0) & ~near_zig, start, goal)
    assert not connected(m, (sl <= 6.5) & ~near_zig, start, goal)
    assert connected(m, (sl <= 6.5) & ~near_haul, start, goal)
    # neither road touches the direct line
    x_line = p["direct_line_xy"][0][0]
    assert haul[:, 0].min() > x_line + 15.0 and zig[:, 0].max() < x_line - 15.0


def test_hill_forest_leaves_roads_and_firebreak_open(hill0):
    m, p = hill0
    assert_dsm_consistent(m)
    assert m.obstacle_fraction() > 0.3
    free = ~m.obstacle
    a, b = p["direct_line_xy"]
    for t in np.linspace(0.0, 1.0, 200):
        assert m.is_free(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
    for key in ("haul_road_centreline_xy", "switchback_centreline_xy"):
        assert all(m.is_free(x, y) for x, y in p[key][::10])
    drivable = (m.slope_grid_deg() <= DRIVABLE_DEG) & free
    assert connected(m, drivable, p["start"], p["goal"])
    bare = S.switchback_hill(forest=False)
    assert bare.surface_m is None and np.array_equal(bare.elevation_m, m.elevation_m)


def _polyline_len(xy: np.ndarray) -> float:
    return float(np.hypot(*np.diff(xy, axis=0).T).sum())


# --- scatter_obstacles ---------------------------------------------------------------------
def test_scatter_obstacles():
    base = S.tilted_plane(width_m=120, height_m=100, slope_x_deg=3.0)
    keep = [(20.0, 50.0, 8.0), (100.0, 50.0, 8.0)]
    a = S.scatter_obstacles(base, 25, radius_m=(1.0, 2.5), height_m=(3.0, 9.0), seed=5,
                            keep_clear=keep, min_gap_m=3.0)
    b = S.scatter_obstacles(base, 25, radius_m=(1.0, 2.5), height_m=(3.0, 9.0), seed=5,
                            keep_clear=keep, min_gap_m=3.0)
    c = S.scatter_obstacles(base, 25, radius_m=(1.0, 2.5), height_m=(3.0, 9.0), seed=6,
                            keep_clear=keep, min_gap_m=3.0)
    assert np.array_equal(a.surface_m, b.surface_m)
    assert not np.array_equal(a.surface_m, c.surface_m)
    assert np.array_equal(a.elevation_m, base.elevation_m)
    assert_dsm_consistent(a)
    _, n = ndimage.label(a.obstacle)
    assert n == 25  # min_gap keeps them apart
    h = (a.surface_m - a.elevation_m)[a.obstacle]
    assert h.min() >= 3.0 - 1e-9 and h.max() <= 9.0 + 1e-9
    X, Y = cell_centres(a)
    for x, y, r in keep:
        assert not a.obstacle[np.hypot(X - x, Y - y) <= r].any()
    # region and composition: adding to an existing DSM keeps the old obstacles
    r = S.scatter_obstacles(a, 5, radius_m=1.5, height_m=4.0, seed=1,
                            region_m=(40.0, 10.0, 80.0, 30.0), shape="box")
    assert (r.obstacle >= a.obstacle).all()
    new = r.obstacle & ~a.obstacle
    assert new.any() and (Y[new] <= 30.0 + 2.2).all() and (Y[new] >= 10.0 - 2.2).all()


def test_scatter_obstacles_errors():
    base = S.flat(width_m=20, height_m=20)
    with pytest.raises(TerrainError, match="count"):
        S.scatter_obstacles(base, 40, radius_m=3.0, min_gap_m=2.0)
    with pytest.raises(TerrainError, match=r"radius_m.*\[0.1, 50\]"):
        S.scatter_obstacles(base, 3, radius_m=-1.0)
    with pytest.raises(TerrainError, match="keep_clear"):
        S.scatter_obstacles(base, 3, keep_clear=[(1.0, 2.0)])
    with pytest.raises(TerrainError, match="shape"):
        S.scatter_obstacles(base, 3, shape="star")


# --- smoke ---------------------------------------------------------------------------------
def test_smoke_is_small_gentle_and_blocked_straight():
    m = S.smoke()
    p = S.smoke_poses()
    assert m.shape == (60, 60)
    assert m.slope_grid_deg().max() < 6.0
    assert 2 <= ndimage.label(m.obstacle)[1] <= 4
    (sx, sy, _), (gx, _) = p["start"], p["goal"]
    xs = np.linspace(sx, gx, 200)
    assert any(m.is_obstacle(x, sy) for x in xs)
    assert connected(m, ~ndimage.binary_dilation(m.obstacle, iterations=2), p["start"], p["goal"])


# --- registry and validation ---------------------------------------------------------------
def test_generate_errors():
    with pytest.raises(TerrainError, match=r"unknown synthetic terrain 'volcano'.*quarry"):
        S.generate("volcano")
    with pytest.raises(TerrainError, match=r"unknown parameter\(s\) depth_m.*allowed:.*size_m"):
        S.generate("quarry", depth_m=3)
    with pytest.raises(TerrainError, match=r"unknown parameter"):
        S.poses("two_pits", bogus=1)
    with pytest.raises(TerrainError, match=r"size_m must be in \[240, 1500\]"):
        S.generate("quarry", size_m=10)
    with pytest.raises(TerrainError, match=r"passage_width_m must be in \[4, 20\]"):
        S.generate("two_pits", passage_width_m=2)
    with pytest.raises(TerrainError, match=r"face_slope_deg must be in \[10, 22\]"):
        S.generate("switchback_hill", face_slope_deg=40)
    with pytest.raises(TerrainError, match="seed"):
        S.generate("quarry", seed=-1)
    with pytest.raises(TerrainError, match="seed"):
        S.generate("quarry", seed=1.5)
    with pytest.raises(TerrainError, match="gap_centre_y_m"):
        S.wall_with_gap(gap_centre_y_m=199.0)
    with pytest.raises(TerrainError, match="slope_x_deg"):
        S.tilted_plane(slope_x_deg=float("nan"))
    with pytest.raises(TerrainError, match="with_ramp"):
        S.quarry(with_ramp="yes")
    with pytest.raises(TerrainError, match="passage_bend_m"):
        S.two_pits(passage_bend_m=20.0)
    assert set(S.GENERATORS) == set(S.POSES)
