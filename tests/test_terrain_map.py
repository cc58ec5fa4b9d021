"""TerrainMap geometry and queries, and the obstacle-mask functions, against exact oracles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_terrain.errors import TerrainError
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.terrain.obstacles import classify_obstacles, inflate, remove_small

# Tilted plane z = A + B x + C y (local metres).
A, B, C = 100.0, 0.1, -0.05


def plane_map(rows: int = 8, cols: int = 10, res: float = 2.0, **kw) -> TerrainMap:
    cx = (np.arange(cols) + 0.5) * res
    cy = (np.arange(rows) + 0.5) * res
    gx, gy = np.meshgrid(cx, cy)  # south-up: row i <-> y = (i + .5) res
    z = A + B * gx + C * gy
    return TerrainMap(z, np.zeros_like(z, bool), np.ones_like(z, bool), res, **kw)


def test_plane_elevation_and_slopes_are_exact_inside_the_centres():
    m = plane_map()
    rng = np.random.default_rng(1)
    for x, y in rng.uniform([1.0, 1.0], [19.0, 15.0], size=(50, 2)):  # inside the centres
        assert m.elevation_at(x, y) == pytest.approx(A + B * x + C * y, abs=1e-9)
        gx, gy = m.gradient_at(x, y)
        assert (gx, gy) == pytest.approx((B, C), abs=1e-12)
        for heading in (0.0, math.pi / 2, math.pi, 2.0, -0.7):
            expected = math.atan(B * math.cos(heading) + C * math.sin(heading))
            assert m.slope_along_rad(x, y, heading) == pytest.approx(expected, abs=1e-12)
        assert m.max_slope_rad(x, y) == pytest.approx(math.atan(math.hypot(B, C)), abs=1e-12)


def test_elevations_at_many_points_are_the_plane_and_the_single_lookups():
    m = plane_map()
    rng = np.random.default_rng(2)
    xy = rng.uniform([1.0, 1.0], [19.0, 15.0], size=(200, 2))  # inside the centres
    z = m.elevations_at(xy[:, 0], xy[:, 1])
    np.testing.assert_allclose(z, A + B * xy[:, 0] + C * xy[:, 1], atol=1e-9)
    outside = rng.uniform([-5.0, -5.0], [25.0, 21.0], size=(50, 2))  # clamped at the edges
    np.testing.assert_array_equal(m.elevations_at(outside[:, 0], outside[:, 1]),
                                  [m.elevation_at(x, y) for x, y in outside])


def test_geometry_cells_and_frames():
    m = plane_map(rows=8, cols=10, res=2.0, origin_x_m=500.0, origin_y_m=1000.0)
    assert m.shape == (8, 10)
    assert (m.width_m, m.height_m) == (20.0, 16.0)
    assert m.bounds_world == (500.0, 1000.0, 520.0, 1016.0)
    assert m.world_to_local(503.0, 1005.0) == (3.0, 5.0)
    assert m.local_to_world(3.0, 5.0) == (503.0, 1005.0)
    assert m.cell_of_local(0.0, 0.0) == (0, 0)          # south-west corner cell
    assert m.cell_of_local(19.999, 15.999) == (7, 9)    # north-east corner cell
    assert m.cell_of_local(3.0, 5.0) == (2, 1)          # row from y, column from x
    assert m.cell_centre_local(2, 1) == (3.0, 5.0)
    # The export transform maps pixel (col, row) of the north-up file to world corners.
    assert m.transform @ (0, 0) == (500.0, 1016.0)
    assert m.transform @ (10, 8) == (520.0, 1000.0)
    assert m.inside(0.0, 0.0) and not m.inside(20.0, 1.0) and not m.inside(-0.01, 1.0)


def test_invalid_cells_are_filled_from_the_nearest_valid_cell():
    z = np.arange(16, dtype=float).reshape(4, 4)
    valid = np.ones((4, 4), bool)
    z[0, 0] = np.nan
    valid[0, 0] = False
    m = TerrainMap(z, np.zeros((4, 4), bool), valid, 1.0)
    assert np.isfinite(m.elevation_m).all()
    assert m.elevation_m[0, 0] in (1.0, 4.0)  # an edge neighbour
    assert not m.is_valid(0.5, 0.5) and m.is_valid(1.5, 0.5)
    assert not m.is_free(0.5, 0.5)


def test_map_rejects_bad_grids():
    z = np.zeros((3, 3))
    ok = np.ones((3, 3), bool)
    with pytest.raises(TerrainError, match="resolution"):
        TerrainMap(z, ~ok, ok, 0.0)
    with pytest.raises(TerrainError, match="shape"):
        TerrainMap(z, np.zeros((3, 4), bool), ok, 1.0)
    with pytest.raises(TerrainError, match="nodata everywhere"):
        TerrainMap(z, ~ok, ~ok, 1.0)


# --- obstacle masks -----------------------------------------------------------------------
def box_scene():
    """Flat 20x20 DTM at 1 m with three boxes on the DSM and one on invalid cells."""
    dtm = np.full((20, 20), 50.0)
    dsm = dtm.copy()
    valid = np.ones_like(dtm, bool)
    dsm[2:5, 3:7] += 2.0      # box A: 3x4 = 12 cells, 2 m high
    dsm[10, 10] += 0.6        # box B: 1 cell, 0.6 m (just above the 0.5 m tolerance)
    dsm[15:17, 15:17] += 0.4  # box C: 4 cells, 0.4 m (below tolerance: not an obstacle)
    dsm[0:2, 18:20] += 5.0    # box D: 4 cells, on invalid cells
    valid[0:2, 18:20] = False
    return dtm, dsm, valid


def test_classification_finds_the_boxes_above_tolerance():
    dtm, dsm, valid = box_scene()
    mask = classify_obstacles(dtm, dsm, valid, 1.0)
    assert mask.sum() == 12 + 1
    assert mask[2:5, 3:7].all() and mask[10, 10]
    assert not mask[15:17, 15:17].any() and not mask[0:2, 18:20].any()
    # A lower tolerance picks up box C; a higher one drops box B.
    assert classify_obstacles(dtm, dsm, valid, 1.0, tolerance_m=0.3).sum() == 12 + 1 + 4
    assert classify_obstacles(dtm, dsm, valid, 1.0, tolerance_m=0.7).sum() == 12


def test_min_area_keeps_components_at_or_above_the_threshold():
    dtm, dsm, valid = box_scene()
    # At 0.5 m cells (0.25 m² each): box A = 3 m², box B = 0.25 m².
    assert classify_obstacles(dtm, dsm, valid, 0.5, min_area_m2=0.25).sum() == 13
    assert classify_obstacles(dtm, dsm, valid, 0.5, min_area_m2=0.26).sum() == 12
    assert classify_obstacles(dtm, dsm, valid, 0.5, min_area_m2=3.0).sum() == 12
    assert classify_obstacles(dtm, dsm, valid, 0.5, min_area_m2=3.01).sum() == 0


def test_remove_small_uses_eight_connectivity():
    mask = np.zeros((6, 6), bool)
    mask[1, 1] = mask[2, 2] = True  # diagonal pair: one 2-cell component
    mask[4, 5] = True               # isolated cell
    kept = remove_small(mask, 1.0, 2.0)
    assert kept.sum() == 2 and kept[1, 1] and kept[2, 2] and not kept[4, 5]


@pytest.mark.parametrize(("res", "radius", "count"), [
    (1.0, 0.0, 1), (1.0, 0.99, 1), (1.0, 1.0, 5), (1.0, 1.5, 9), (1.0, 2.0, 13),
    (0.5, 1.0, 13),   # 2 cells: lattice points with i² + j² <= 4
    (0.5, 1.5, 29),   # 3 cells: i² + j² <= 9
])
def test_inflation_is_a_disk_of_the_radius(res, radius, count):
    mask = np.zeros((21, 21), bool)
    mask[10, 10] = True
    assert inflate(mask, res, radius).sum() == count


def test_inflation_of_a_box_and_at_the_border():
    dtm, dsm, valid = box_scene()
    grown = classify_obstacles(dtm, dsm, valid, 1.0, tolerance_m=0.7, inflation_radius_m=1.0)
    assert grown.sum() == (3 + 2) * (4 + 2) - 4  # one-cell rim without the corners
    corner = np.zeros((5, 5), bool)
    corner[0, 0] = True
    assert inflate(corner, 1.0, 1.0).sum() == 3
    # Small components are removed before inflation.
    both = classify_obstacles(dtm, dsm, valid, 1.0, min_area_m2=2.0, inflation_radius_m=1.0)
    assert both.sum() == 26


def test_obstacle_parameters_are_checked():
    dtm, dsm, valid = box_scene()
    with pytest.raises(TerrainError, match="tolerance"):
        classify_obstacles(dtm, dsm, valid, 1.0, tolerance_m=-0.1)
    with pytest.raises(TerrainError, match="inflation radius"):
        inflate(valid, 1.0, -1.0)
    with pytest.raises(TerrainError, match="area"):
        remove_small(valid, 1.0, float("nan"))
    with pytest.raises(TerrainError, match="resolution"):
        inflate(valid, 0.0, 1.0)
    with pytest.raises(TerrainError, match="same shape"):
        classify_obstacles(dtm, dsm[:5], valid, 1.0)


def test_slopes_along_headings_in_one_loop_are_the_pointwise_slopes():
    """``queries.directional_slopes_rad`` (re-simulation's per-row slopes) is
    ``directional_slope_rad`` at each point, bit for bit, and a tilted plane's analytic
    slope along each heading."""
    from ompl_terrain.terrain import queries

    rng = np.random.default_rng(3)
    res = 0.5
    x = (np.arange(40) + 0.5) * res
    y = (np.arange(30) + 0.5) * res
    z = np.ascontiguousarray(0.2 * x[None, :] - 0.1 * y[:, None])  # gradient (0.2, -0.1)
    xs = rng.uniform(1.0, 19.0, 200)
    ys = rng.uniform(1.0, 14.0, 200)
    headings = rng.uniform(-math.pi, math.pi, 200)
    slopes = queries.directional_slopes_rad(z, res, xs, ys, headings)
    one_by_one = [queries.directional_slope_rad(z, res, a, b, h)
                  for a, b, h in zip(xs, ys, headings, strict=True)]
    assert np.array_equal(slopes, one_by_one)
    assert slopes == pytest.approx(np.arctan(0.2 * np.cos(headings) - 0.1 * np.sin(headings)),
                                   abs=1e-12)
