"""path.png and profile.png read correctly: reverse stretches, direction changes, colour bars,
legend proxies and map coordinates, checked against oracles computed here (sign changes
counted by hand, the corridor's known plane, a GeoTIFF's known origin), not just "it drew"."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import rasterio
from affine import Affine
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from rasterio.crs import CRS

import ompl_terrain as ot
from ompl_terrain.errors import OmplTerrainError
from ompl_terrain.ompl_glue.problem import TerrainProblem
from ompl_terrain.outputs.figures import (
    direction_changes,
    path_figure,
    profile_figure,
    reverse_segments,
)
from ompl_terrain.outputs.plot import plot_paths
from ompl_terrain.planners.warmup import reversing_corridor
from ompl_terrain.run.plan import plan
from ompl_terrain.run.result import PlanResult
from ompl_terrain.terrain import synthetic as S
from ompl_terrain.vehicle.params import VehicleParams

# the corridor map rises 2 cm per metre east: z = 0.02 x (reversing_corridor's definition)
CORRIDOR_GRADE = 0.02


# --- oracles ------------------------------------------------------------------------------
def sign_changes(v) -> int:
    """Changes of sign along ``v``, zeros skipped: counted one value at a time."""
    count, last = 0, 0.0
    for value in v:
        if value == 0 or not math.isfinite(value):
            continue
        if last and (value > 0) != (last > 0):
            count += 1
        last = value
    return count


def cusp_vertices(v) -> list[int]:
    """For each change of sign of ``v`` (zeros skipped), the slowest vertex from the last one
    moving the old way to the first moving the new way (the first of equals): where the
    vehicle stops. Walked one value at a time."""
    cusps, last = [], None
    for j, value in enumerate(v):
        if value == 0 or not math.isfinite(value):
            continue
        if last is not None and (value > 0) != (v[last] > 0):
            stretch = [abs(u) for u in v[last:j + 1]]
            cusps.append(last + stretch.index(min(stretch)))
        last = j
    return cusps


def legend_labels(fig: Figure) -> list[str]:
    return [t.get_text() for leg in fig.legends for t in leg.get_texts()]


def line_labelled(ax, label: str) -> Line2D | None:
    found = [ln for ln in ax.get_lines() if ln.get_label() == label]
    assert len(found) <= 1, f"{len(found)} lines labelled {label!r}"
    return found[0] if found else None


def colourbar_labels(fig: Figure) -> list[str]:
    return [a.get_ylabel() for a in fig.axes[1:]]


def visible_ticks(ax, which: str) -> list[tuple[float, str]]:
    """(position in local m, label text) of the ticks inside the view, after a draw."""
    axis = ax.xaxis if which == "x" else ax.yaxis
    lo, hi = ax.get_xlim() if which == "x" else ax.get_ylim()
    return [(loc, t.get_text()) for loc, t in zip(axis.get_majorticklocs(),
                                                   axis.get_majorticklabels(), strict=True)
            if lo - 1e-9 <= loc <= hi + 1e-9]


@pytest.fixture(scope="module")
def corridor():
    """A hybrid A* path through the reversing corridor: forward, stop, reverse, forward."""
    terrain, start, goal = reversing_corridor()
    result = plan(TerrainProblem(terrain, VehicleParams(), start, goal,
                                 goal_heading_tolerance_rad=0.35),
                  "hybrid_astar", time_limit_s=60, seed=0)
    assert result.x is not None and (result.v < 0).any() and (result.v > 0).any()
    return terrain, start, goal, result


@pytest.fixture(scope="module")
def smoke():
    scenario = ot.load_scenario("smoke")
    case = scenario.case()
    result = scenario.plan("hybrid_astar", seed=0)
    assert result.x is not None
    return scenario.terrain(), case, result


# --- the cusp and reverse helpers ---------------------------------------------------------
@pytest.mark.parametrize("v, cusps", [
    ([0.0, 1.0, 0.2, 0.0, -0.0, -1.0, -0.5, 0.0, 0.3, 1.0], [3, 7]),  # stops at the zeros
    ([1.0, 0.0, 1.0, 2.0], []),  # a stop that drives on forward is no cusp
    ([2.0, 0.5, -1.0, -2.0], [1]),  # no zero: the slowest vertex between the two ways
    ([-1.0, -1.0], []),
    ([0.0, 0.0], []),
    ([1.0, np.nan, -1.0], [0]),  # NaN is no direction
])
def test_direction_changes_on_known_speeds(v, cusps):
    got = direction_changes(np.array(v))
    assert got.tolist() == cusps == cusp_vertices(v)
    assert len(got) == sign_changes(v)


def test_reverse_segments_are_the_ones_driven_backwards():
    v = np.array([0.0, 1.0, 0.1, -0.0, -1.0, -1.0, 0.0, 1.0])
    # segment k -> k+1 is reverse when the mean of its ends' speeds is negative
    assert reverse_segments(v).tolist() == [False, False, False, True, True, True, False]


# --- path.png -----------------------------------------------------------------------------
def test_path_figure_marks_reverse_stretches_and_direction_changes(corridor):
    terrain, start, goal, r = corridor
    fig = path_figure(terrain, [r], start=start, goal=goal[:2], vehicle=VehicleParams())
    ax = fig.axes[0]
    labels = legend_labels(fig)
    for wanted in ("reverse", "direction change", "obstacle", "start", "goal"):
        assert wanted in labels
    # one marker per change of sign of v, each on a path vertex where the sign flips
    marks = line_labelled(ax, "direction change")
    xy = np.column_stack([marks.get_xdata(), marks.get_ydata()])
    assert len(xy) == sign_changes(r.v) == 2
    for mx, my in xy:
        k = int(np.argmin(np.hypot(r.x - mx, r.y - my)))
        assert math.hypot(r.x[k] - mx, r.y[k] - my) < 1e-12
        before = [u for u in r.v[:k] if u != 0][-1]
        after = [u for u in r.v[k + 1:] if u != 0][0]
        assert np.sign(before) != np.sign(after)
    # the reverse band is one run (the path reverses once) over every vertex moving
    # backwards (faster than a creep: the re-timed stop holds about 1e-9 m/s of either
    # sign) and, beyond them, only the stop at each end
    band = line_labelled(ax, "reverse")
    bx, by = np.asarray(band.get_xdata()), np.asarray(band.get_ydata())
    assert np.isnan(bx).sum() == 1 and np.isnan(bx[-1])
    on_band = [int(np.argmin(np.hypot(r.x - px, r.y - py)))
               for px, py in zip(bx[:-1], by[:-1], strict=True)]
    assert on_band == list(range(on_band[0], on_band[-1] + 1))
    backwards = {k for k, u in enumerate(r.v) if u < -1e-6}
    assert backwards <= set(on_band)
    for k in set(on_band) - backwards:
        neighbour = k + 1 if k + 1 in backwards else k - 1
        assert neighbour in backwards and abs(r.v[k]) < 1e-6 < abs(r.v[neighbour])
    assert {"elevation (m)", "speed (m/s)"} <= set(colourbar_labels(fig))


def test_a_forward_path_has_no_reverse_or_direction_change_entry(smoke):
    terrain, case, r = smoke
    assert (r.v >= 0).all() and sign_changes(r.v) == 0
    fig = path_figure(terrain, [r], start=case.start, goal=case.goal[:2],
                      expanded_xy=r.stats.get("_expanded_xy"), vehicle=case.vehicle)
    labels = legend_labels(fig)
    assert "reverse" not in labels and "direction change" not in labels
    assert line_labelled(fig.axes[0], "reverse") is None
    assert line_labelled(fig.axes[0], "direction change") is None
    assert {"obstacle", "start", "goal", "vehicle body"} <= set(labels)
    assert colourbar_labels(fig) == ["elevation (m)", "speed (m/s)"]
    # no CRS: the ticks are the local metres they sit at
    fig.canvas.draw()
    ax = fig.axes[0]
    assert ax.get_xlabel() == "x (m, local)" and ax.get_ylabel() == "y (m, local)"
    for loc, text in visible_ticks(ax, "x") + visible_ticks(ax, "y"):
        assert float(text.replace("\u2212", "-")) == pytest.approx(loc, rel=0.0, abs=1e-9)


def test_obstacle_legend_patch_has_the_obstacle_raster_colour(smoke):
    terrain, case, r = smoke
    fig = path_figure(terrain, [r], start=case.start, goal=case.goal[:2])
    legend = fig.legends[0]
    patch = legend.legend_handles[legend_labels(fig).index("obstacle")]
    obstacle_image = fig.axes[0].get_images()[-1]  # drawn last, over the tint
    assert np.allclose(patch.get_facecolor(), obstacle_image.cmap(obstacle_image.norm(1)))


def test_no_artist_per_vertex_or_per_cusp():
    """Many direction changes on a long path cost no more artists than two on a short one."""
    m = S.smoke()

    def artists(n: int, turns: int) -> int:
        x = np.linspace(5.0, 55.0, n)
        v = np.sin(np.linspace(0.0, turns * np.pi, n)) + 1e-3
        fig = plot_paths(m, [{"x": x, "y": np.full(n, 30.0), "speed": np.abs(v),
                              "reverse": reverse_segments(v), "cusps": direction_changes(v)}],
                         start=(5.0, 30.0), goal=(55.0, 30.0))
        assert len(line_labelled(fig.axes[0], "direction change").get_xdata()) == \
            sign_changes(v)
        ax = fig.axes[0]
        return len(ax.get_children())

    assert artists(20_000, 60) == artists(50, 2)


def test_plot_paths_rejects_a_reverse_mask_of_the_wrong_length():
    with pytest.raises(OmplTerrainError, match="reverse"):
        plot_paths(S.smoke(), [{"x": [0, 1, 2], "y": [0, 1, 2], "reverse": [True] * 3}])


# --- map coordinates ----------------------------------------------------------------------
def write_tif(path: Path, data: np.ndarray, x0: float, y0: float, epsg: int = 32633) -> Path:
    """A north-up GeoTIFF of 1 m cells whose lower-left corner is (x0, y0) (as
    tests/test_scenario.py writes them)."""
    rows, cols = data.shape
    with rasterio.open(path, "w", driver="GTiff", width=cols, height=rows, count=1,
                       dtype="float64", crs=CRS.from_epsg(epsg),
                       transform=Affine(1.0, 0.0, x0, 0.0, -1.0, y0 + rows),
                       nodata=-9999.0) as ds:
        ds.write(data, 1)
    return path


@pytest.mark.parametrize("x0, y0", [(500_000.0, 5_460_000.0), (500_003.5, 5_460_011.25)])
def test_map_with_a_crs_is_labelled_in_map_coordinates(tmp_path, x0, y0):
    rows, cols = 80, 100
    data = np.tile(100.0 + 0.01 * np.arange(cols), (rows, 1))
    terrain = ot.load_terrain(write_tif(tmp_path / "dtm.tif", data, x0, y0))
    assert terrain.epsg == 32633 and terrain.origin_x_m == x0
    n = 30
    r = PlanResult(planner="test", seed=0, status="exact", reason="", planner_status="",
                   compute_time_s=0.0, time_limit_s=0.0, x=np.linspace(10.0, 90.0, n),
                   y=np.full(n, 40.0), yaw=np.zeros(n), v=np.linspace(0.0, 2.0, n),
                   z=np.zeros(n))
    fig = path_figure(terrain, [r], start=(10.0, 40.0, 0.0), goal=(90.0, 40.0))
    ax = fig.axes[0]
    fig.canvas.draw()
    assert ax.get_xlabel() == "easting (m, EPSG:32633)"
    assert ax.get_ylabel() == "northing (m)"
    for which, origin, size in (("x", x0, cols), ("y", y0, rows)):
        ticks = visible_ticks(ax, which)
        assert len(ticks) >= 3
        values = np.array([float(text) for _, text in ticks])
        assert ((values >= origin - 1e-6) & (values <= origin + size + 1e-6)).all()
        # honest: each label is its position's map coordinate ...
        assert np.allclose(values, [loc + origin for loc, _ in ticks], rtol=0.0, atol=1e-6)
        # ... at round map coordinates even when the origin is not round
        step = float(np.diff(values).min())
        assert np.allclose(values / step, np.round(values / step), rtol=0.0, atol=1e-6)
    # the eastings, six digits each, do not overlap
    lo, hi = ax.get_xlim()
    boxes = sorted((t.get_window_extent() for loc, t in zip(ax.xaxis.get_majorticklocs(),
                                                          ax.get_xticklabels(), strict=True)
                    if lo <= loc <= hi), key=lambda b: b.x0)
    assert all(b.x0 > a.x1 for a, b in zip(boxes, boxes[1:], strict=False))


# --- profile.png --------------------------------------------------------------------------
def test_profile_figure_shows_reversing_and_direction_changes(corridor):
    _, _, _, r = corridor
    fig = profile_figure(r)
    assert len(fig.axes) == 3
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(r.x), np.diff(r.y)))])
    expected = s[cusp_vertices(r.v)]
    assert len(expected) == sign_changes(r.v) == 2
    for ax in fig.axes:  # one vertical line per direction change, on every panel
        cusp_lines = [c for c in ax.collections if isinstance(c, LineCollection)]
        assert len(cusp_lines) == 1
        xs = sorted(seg[0, 0] for seg in cusp_lines[0].get_segments())
        assert np.allclose(xs, expected, rtol=0.0, atol=1e-9)
    speed_ax = fig.axes[0]
    labels = [t.get_text() for t in speed_ax.get_legend().get_texts()]
    assert "reverse" in labels and "direction change" in labels
    # the zero line forward and reverse meet at
    assert any(np.allclose(ln.get_ydata(), 0.0) and ln.get_xdata()[0] == 0
               and ln.get_xdata()[-1] == 1 for ln in speed_ax.get_lines())
    # signed speed: the red curve goes below zero
    speed = line_labelled(speed_ax, "speed (signed: < 0 reversing)")
    assert np.asarray(speed.get_ydata()).min() < 0
    assert line_labelled(fig.axes[2], "pitch along travel (uphill > 0)") is not None


def test_profile_without_margins_shows_the_grade_of_the_known_plane(corridor):
    """Without envelope margins the third panel is the path's grade along travel: on the
    corridor's plane z = 0.02 x that is atan(0.02 dx / ds), uphill positive whichever the
    gear, so it flips sign at each direction change."""
    _, _, _, r = corridor
    fig = profile_figure(dataclasses.replace(r, margins=None))
    slope = line_labelled(fig.axes[2],
                          "slope along travel from the path's elevation (uphill > 0)")
    dx, dy = np.diff(r.x), np.diff(r.y)
    expected = np.degrees(np.arctan(CORRIDOR_GRADE * dx / np.hypot(dx, dy)))
    assert np.allclose(slope.get_ydata(), expected, rtol=0.0, atol=1e-9)
    # the path starts east (uphill) and the reverse leg backs west: downhill along travel
    back = reverse_segments(r.v)
    assert np.nanmean(expected[back]) * np.nanmean(expected[~back]) < 0


def test_forward_profile_has_no_reverse_entry(smoke):
    _, _, r = smoke
    fig = profile_figure(r)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "reverse" not in labels and "direction change" not in labels
    assert not [c for ax in fig.axes for c in ax.collections
                if isinstance(c, LineCollection) and c.get_label() == "direction change"]
