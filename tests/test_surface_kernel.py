"""The surface layer in the one simulator (issue 18): each class's ξ, μ and speed cap read per
substep by the propagator, the search's primitives, the heuristics and re-simulation.

Oracles: the closed-form terminal speed of the longitudinal model per class, the position of
a class boundary, consistency between the search's primitives and the propagator, the
distance per class recomputed from the layer, and the planner's choice against routes forced
through each alternative.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ompl_terrain.ompl_glue.problem import TerrainProblem
from ompl_terrain.planners.heuristics import admissible_terrain_heuristic, terrain_heuristic
from ompl_terrain.run.plan import plan
from ompl_terrain.terrain import synthetic
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.terrain.surface_layer import DEFAULT_CLASSES, SurfaceLayer
from ompl_terrain.vehicle import surface
from ompl_terrain.vehicle.braking import arc_speed_cap_of, simulate_brake
from ompl_terrain.vehicle.motion_model import MODE_INTEGRATED, MODE_PAPER, SUBSTEP_M
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.primitive import simulate_arc
from ompl_terrain.vehicle.propagate import propagate, simulate_controls
from ompl_terrain.vehicle.status import OK, SURFACE_CAP

NAMES = [c.name for c in DEFAULT_CLASSES]
VEHICLES = {"envelope": VehicleParams(), "paper": VehicleParams.paper()}


def _uniform(name: str, width_m: float = 400.0, height_m: float = 40.0) -> TerrainMap:
    tm = synthetic.flat(width_m=width_m, height_m=height_m)
    codes = np.full(tm.shape, NAMES.index(name), dtype=np.uint8)
    return tm.with_surfaces(SurfaceLayer(codes))


def _closed_form_terminal_m_s(vehicle: VehicleParams, c: object) -> float:
    """sqrt(A / b) on flat ground, A = n M / r − m g ξ / r, ξ the class's c_rr · r (the
    vehicle's own for ground), capped by the class's and the vehicle's speed caps."""
    c_rr = c.rolling_resistance_coeff
    xi = vehicle.rolling_resistance_m if c_rr is None else c_rr * vehicle.wheel_radius_m
    a_n = vehicle.n_driven_wheels * vehicle.drive_torque_nm / vehicle.wheel_radius_m \
        - vehicle.mass_kg * vehicle.gravity_m_s2 * xi / vehicle.wheel_radius_m
    return min(math.sqrt(a_n / vehicle.drag_kg_per_m), c.speed_cap_m_s, vehicle.max_speed_m_s)


@pytest.mark.parametrize("profile", sorted(VEHICLES))
@pytest.mark.parametrize("name", NAMES)
def test_terminal_speed_per_class_is_the_closed_form(name, profile):
    vehicle = VEHICLES[profile]
    tm = _uniform(name)
    p = surface.kernel_params(vehicle, tm)
    e, o, g, r = tm.grids()
    st, x, _y, _yaw, v = propagate(e, o, g, r, p, 5.0, 20.0, 0.0, 0.0, 0.0, 1.0, 60.0)
    assert st == OK
    expected = _closed_form_terminal_m_s(vehicle, DEFAULT_CLASSES[NAMES.index(name)])
    # 60 s is many relaxation lengths (m / 2b = 5 m) on every class: terminal to 1e-6.
    assert v == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("sloped", [False, True])
def test_a_layer_of_ground_drives_as_no_layer(sloped):
    """Class 0 is the vehicle's own surface: the same motion to rounding, with the envelope
    on (on a 4° x 2° plane too). With the paper's profile a layer switches the motion to
    the per-substep profile (the body plane's slope, the roll in the normal force), which
    is the paper's model only on flat ground: checked there."""
    make = (lambda: synthetic.tilted_plane(width_m=200.0, height_m=200.0, slope_x_deg=4.0,
                                           slope_y_deg=2.0)) if sloped else \
        (lambda: synthetic.flat(width_m=200.0, height_m=200.0))
    plain = make()
    layered = plain.with_surfaces(SurfaceLayer(np.zeros(plain.shape, dtype=np.uint8)))
    for profile, vehicle in VEHICLES.items():
        if sloped and profile == "paper":
            continue
        out = []
        for tm in (plain, layered):
            e, o, g, r = tm.grids()
            p = surface.kernel_params(vehicle, tm)
            out.append(propagate(e, o, g, r, p, 50.0, 100.0, 0.0, 1.0, 0.1, 1.0,
                                          20.0))
        assert out[0][0] == out[1][0] == OK
        assert np.allclose(out[0][1:], out[1][1:], rtol=0, atol=1e-9)


def _split_map(left: str, right: str, boundary_x_m: float) -> TerrainMap:
    tm = synthetic.flat(width_m=200.0, height_m=40.0)
    codes = np.full(tm.shape, NAMES.index(left), dtype=np.uint8)
    codes[:, int(boundary_x_m / tm.resolution_m):] = NAMES.index(right)
    return tm.with_surfaces(SurfaceLayer(codes))


def _drive(tm: TerrainMap, vehicle: VehicleParams, duration_s: float, dt_s: float = 0.005
           ) -> np.ndarray:
    """Rows (t, x, y, ψ, v) every ``dt_s`` of full drive east from rest at (5, 20)."""
    e, o, g, r = tm.grids()
    p = surface.kernel_params(vehicle, tm)
    st, _k, _b, dense = simulate_controls(
        e, o, g, r, p, np.array([5.0, 20.0, 0.0, 0.0]), np.array([[0.0, 1.0]]),
        np.array([duration_s]), 0.5, dt_s)
    assert st == OK
    return np.asarray(dense)


@pytest.mark.parametrize(("left", "right"), [("road", "mud"), ("road", "low_vegetation")])
def test_speed_changes_where_the_layer_changes(left, right):
    """Road then mud (or undergrowth, capped at 2 m/s) at x = 100 m: the speed rises up to
    the boundary and falls after it; where it starts to fall is within one substep of the
    boundary (the simulator reads the class under each substep's end). Ahead of the capped
    class the vehicle brakes first (issue 37): from where braking at ``braking_decel_m_s2``
    reaches the cap by the substep that enters it, d = (v² − cap²) / 2a before it."""
    boundary = 100.0
    vehicle = VehicleParams()
    dense = _drive(_split_map(left, right, boundary), vehicle, 60.0)
    x, v = dense[:, 1], dense[:, 4]
    falling = np.flatnonzero(np.diff(v) < -1e-9)
    assert falling.size
    first_x = x[falling[0]]
    if right == "low_vegetation":
        road_v = _closed_form_terminal_m_s(vehicle, DEFAULT_CLASSES[NAMES.index(left)])
        room = (road_v ** 2 - 2.0 ** 2) / (2.0 * vehicle.braking_decel_m_s2)
        entry = boundary - SUBSTEP_M  # the start of the substep that ends on the class
        assert entry - room - SUBSTEP_M - 0.05 <= first_x <= entry - room + 0.05
        assert np.all(v[x >= boundary] <= 2.0 + 1e-9)  # entered at the cap
        # ... having braked within the brakes: the speed's fall, per metre, at most what
        # braking_decel_m_s2 and the road's rolling resistance and drag give (a dv/dx bound).
        road = DEFAULT_CLASSES[NAMES.index(left)]
        resist = vehicle.gravity_m_s2 * road.rolling_resistance_coeff + \
            vehicle.drag_kg_per_m * road_v ** 2 / vehicle.mass_kg
        brake = (v[:-1] ** 2 - v[1:] ** 2) / (2.0 * np.maximum(np.diff(x), 1e-12))
        assert np.max(brake[np.diff(x) > 1e-6]) <= (vehicle.braking_decel_m_s2 + resist) * 1.01
    else:
        assert boundary - SUBSTEP_M - 0.05 <= first_x <= boundary + 1e-9
    assert np.all(np.diff(v[: falling[0] + 1]) >= -1e-12)  # no slowing before it
    road = _closed_form_terminal_m_s(vehicle, DEFAULT_CLASSES[NAMES.index(left)])
    slow = _closed_form_terminal_m_s(vehicle, DEFAULT_CLASSES[NAMES.index(right)])
    assert v[falling[0]] == pytest.approx(road, rel=1e-3)  # ~95 m of road: terminal
    assert v[-1] == pytest.approx(slow, rel=1e-4)
    beyond = x > boundary + SUBSTEP_M
    if right == "low_vegetation":  # a speed cap holds from the first substep past it
        assert np.all(v[beyond] <= 2.0 + 1e-9)


@pytest.mark.parametrize("mode", [MODE_PAPER, MODE_INTEGRATED])
def test_a_primitive_across_a_boundary_takes_the_propagators_time(mode):
    """The search's primitive over a class boundary (several classes in one primitive) and
    the propagator agree: replaying the primitive's control for its simulated time ends
    where the primitive ends (flat ground, so the paper mode's one slope is exact)."""
    tm = _split_map("road", "mud", 100.0)
    vehicle = VehicleParams()
    p = surface.kernel_params(vehicle, tm)
    e, o, g, r = tm.grids()
    for x0 in (98.2, 99.0, 99.9):
        st, x1, y1, _yaw, v1, t, _cap = simulate_arc(
            e, o, g, r, p, x0, 20.0, 0.0, 4.0, 1, 0.0, 2.0, SUBSTEP_M, mode)
        assert st == OK
        st2, x2, y2, _yaw2, v2 = propagate(e, o, g, r, p, x0, 20.0, 0.0, 4.0, 0.0,
                                                    1.0, t)
        assert st2 == OK
        assert x2 == pytest.approx(x1, abs=1e-6) and y2 == pytest.approx(y1, abs=1e-9)
        assert v2 == pytest.approx(v1, abs=1e-6)


def test_admissible_bound_takes_the_fastest_class_everywhere():
    """On a 53° plane rising towards the goal, a straight uphill grid step is a wall for mud
    (entering at v_max it stops within the step) but not for road: the all-mud bound must
    zigzag and is higher. The bound on a mud map with one road cell equals the all-road
    bound everywhere (the fastest class present, in every cell)."""
    plane = synthetic.tilted_plane(width_m=40.0, height_m=12.0, slope_x_deg=53.0)
    vehicle = VehicleParams()
    goal = (38.5, 6.5)

    def bound(codes: np.ndarray) -> np.ndarray:
        return admissible_terrain_heuristic(plane.with_surfaces(SurfaceLayer(codes)),
                                            vehicle, goal, 2.0)

    mud = np.full(plane.shape, NAMES.index("mud"), dtype=np.uint8)
    road = np.full(plane.shape, NAMES.index("road"), dtype=np.uint8)
    mixed = mud.copy()
    mixed[0, 0] = NAMES.index("road")
    all_mud, all_road = bound(mud), bound(road)
    assert np.array_equal(bound(mixed), all_road)
    assert np.all(all_mud >= all_road) and np.any(all_mud > all_road + 1e-9)


def test_guidance_heuristic_reads_each_class_and_the_bound_the_fastest():
    """On a flat all-mud map, the steady-speed guidance along a row is distance / the mud's
    terminal speed; the admissible bound stays below it."""
    tm = _uniform("mud", width_m=120.0, height_m=20.0)
    vehicle = VehicleParams()
    goal = (110.5, 10.5)
    guide = terrain_heuristic(tm, vehicle, goal)
    bound = admissible_terrain_heuristic(tm, vehicle, goal, 2.0)
    v_mud = _closed_form_terminal_m_s(vehicle, DEFAULT_CLASSES[NAMES.index("mud")])
    i, j = 10, 10
    assert guide[i, j] == pytest.approx(100.0 / v_mud, rel=1e-9)
    assert bound[i, j] <= guide[i, j]
    assert bound[i, j] <= 100.0 / vehicle.max_speed_m_s


@pytest.fixture(scope="module")
def road_and_mud_plans():
    """The road_and_mud scenario planned as it is, and with the road (and the ground north
    of it) made obstacles, which forces the route through the mud."""
    tm = synthetic.generate("road_and_mud")
    poses = synthetic.poses("road_and_mud")
    params = {"anytime": False}
    chosen = plan(TerrainProblem(tm, start=poses["start"], goal=poses["goal"]),
                  time_limit_s=600.0, planner_params=params, smooth=False)
    codes = tm.surfaces.codes
    rows = np.arange(tm.shape[0])[:, None] * tm.resolution_m + 0.5
    cols = np.arange(tm.shape[1])[None, :] * tm.resolution_m + 0.5
    start_x, goal_x = poses["start"][0], poses["goal"][0]
    # The road's top and everything north of it are walls; the legs stay (start and goal).
    blocked = (rows >= poses["road_y_m"] - 4.0) & (cols > start_x + 4.0) & (cols < goal_x - 4.0)
    forced_map = TerrainMap(tm.elevation_m, blocked | tm.obstacle, tm.valid, tm.resolution_m,
                            name="road_and_mud_forced", surfaces=SurfaceLayer(codes))
    forced = plan(TerrainProblem(forced_map, start=poses["start"], goal=poses["goal"]),
                  time_limit_s=600.0, planner_params=params, smooth=False)
    return tm, chosen, forced


def test_the_road_beats_the_mud_by_simulation(road_and_mud_plans):
    """The planner takes the longer road; the best route forced through the mud is slower,
    both as re-simulated (travel time is the only cost: no surface weight exists)."""
    tm, chosen, forced = road_and_mud_plans
    assert chosen.status == "exact" and forced.status == "exact"
    assert chosen.surfaces["road"]["distance_m"] > 150.0
    assert chosen.surfaces.get("mud", {"distance_m": 0.0})["distance_m"] < 5.0
    assert forced.surfaces["mud"]["distance_m"] > 50.0
    assert chosen.resim_travel_time_s < forced.resim_travel_time_s
    assert chosen.path_length_2d_m > forced.path_length_2d_m  # the road is the longer way


def test_distance_and_time_per_class_match_the_layer(road_and_mud_plans):
    """Recomputed from the layer's codes under the re-simulated path: the distances per class
    sum to the path's length and the times to its travel time; in the mud the speed never
    is the mud's terminal speed once the vehicle is 40 m into it (eight relaxation lengths
    m / 2b: what it carried in from the ground has decayed to 0.2 %)."""
    tm, _chosen, forced = road_and_mud_plans
    per_class = forced.surfaces
    assert sum(c["distance_m"] for c in per_class.values()) == pytest.approx(
        forced.path_length_2d_m, rel=1e-3)
    assert sum(c["time_s"] for c in per_class.values()) == pytest.approx(
        forced.resim_travel_time_s, rel=1e-9)
    # Independently: the cells under the rows, and the speed a few metres into the mud.
    i = np.clip((forced.y / tm.resolution_m).astype(int), 0, tm.shape[0] - 1)
    j = np.clip((forced.x / tm.resolution_m).astype(int), 0, tm.shape[1] - 1)
    in_mud = tm.surfaces.codes[i, j] == NAMES.index("mud")
    mud_x = synthetic.poses("road_and_mud")["mud_x_m"]
    # The layer under the rows agrees with the per-class report: the share of the path's
    # length between rows whose both ends lie in the mud is at most the reported mud
    # distance, and all but the two crossings' segments of it.
    seg = np.hypot(np.diff(forced.x), np.diff(forced.y))
    both = in_mud[:-1] & in_mud[1:]
    either = in_mud[:-1] | in_mud[1:]
    assert seg[both].sum() <= per_class["mud"]["distance_m"] + 1e-6
    assert per_class["mud"]["distance_m"] <= seg[either].sum() + 1e-6
    deep = in_mud & (forced.x > mud_x[0] + 40.0) & (forced.x < mud_x[1] - 1.0)
    v_mud = _closed_form_terminal_m_s(VehicleParams(), DEFAULT_CLASSES[NAMES.index("mud")])
    assert deep.any()
    assert np.abs(forced.v[deep]).max() <= v_mud * 1.01


@pytest.mark.realdata
def test_the_isprs_surfaces_example_classifies_its_labelled_points():
    """The real-data example: the LAZ's object points (class 1) below the obstacle tolerance
    are low vegetation, by majority per cell; cells without points are ground."""
    import os

    from ompl_terrain.scenario.files import load_scenario

    if not os.environ.get("OMPL_TERRAIN_DATA"):
        pytest.skip("OMPL_TERRAIN_DATA is not set")
    sc = load_scenario("examples/isprs-samp53-surfaces")
    terrain = sc.terrain()
    layer = terrain.surfaces
    shares = layer.shares(terrain.valid)
    assert 0.001 < shares["low_vegetation"] < 0.05
    assert shares["ground"] + shares["low_vegetation"] == pytest.approx(1.0)
    low = layer.classes[layer.code("low_vegetation")]
    assert (low.rolling_resistance_coeff, low.speed_cap_m_s) == (0.2, 2.5)


def test_path_figure_shows_the_surface_classes(road_and_mud_plans, tmp_path):
    """path.png tints the classes present (not ground) and names them in the legend, and the
    tint's pixels lie where the layer holds them (mud's colour over the mud's cells)."""
    from ompl_terrain.outputs import plot
    from ompl_terrain.outputs.figures import path_figure

    tm, chosen, _forced = road_and_mud_plans
    fig = path_figure(tm, [chosen], start=chosen.states[0][:3], goal=(180.0, 48.0),
                      path=tmp_path / "path.png")
    labels = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert "road" in labels and "mud" in labels and "ground" not in labels
    ax = fig.axes[0]
    tint = next(im for im in ax.get_images() if im.get_array().ndim == 3)
    rgba = np.asarray(tint.get_array())
    mud = tm.surfaces.codes == tm.surfaces.code("mud")
    assert np.allclose(rgba[mud], plot._SURFACE_RGBA["mud"])
    assert np.all(rgba[tm.surfaces.codes == 0][:, 3] == 0.0)
    assert (tmp_path / "path.png").stat().st_size > 0


def test_braking_into_a_slower_class_never_moves_back():
    """Braking towards an arc's cap (3.38 m/s) as the vehicle reaches undergrowth (capped at
    2 m/s): too close to slow to 2 m/s by it, the brake fails naming the surface cap (issue
    37: it used to be met at the cap where the undergrowth begins), at a point never behind
    the start; far enough before it, the brake reaches its target first."""
    tm = _split_map("road", "low_vegetation", 100.0)
    vehicle = VehicleParams()
    p = surface.kernel_params(vehicle, tm)
    e, o, g, r = tm.grids()
    for x0 in (99.0, 99.5, 99.9):
        st, x1, _y1, _yaw1, _t = simulate_brake(e, o, g, r, p, x0, 20.0, 0.0, 4.9, 1,
                                                0.0, SUBSTEP_M, 3.378)
        assert st == SURFACE_CAP
        assert x0 <= x1 <= 100.0 + SUBSTEP_M
    st, x1, _y1, _yaw1, t = simulate_brake(e, o, g, r, p, 90.0, 20.0, 0.0, 4.9, 1, 0.0,
                                           SUBSTEP_M, 3.378)
    assert st == OK and 90.0 < x1 < 100.0 - SUBSTEP_M and t > 0.0



# --- fuzz: the kernels on random layers ------------------------------------------------------
_FUZZ_MAPS: dict[int, TerrainMap] = {}


def _random_layer_map(seed: int) -> TerrainMap:
    """A 40 m x 40 m plane tilted 0-12° with a random class per 4 m block (every class)."""
    if seed not in _FUZZ_MAPS:
        rng = np.random.default_rng(seed)
        plane = synthetic.tilted_plane(width_m=40.0, height_m=40.0,
                                       slope_x_deg=float(rng.uniform(-12, 12)),
                                       slope_y_deg=float(rng.uniform(-12, 12)))
        blocks = rng.integers(0, len(DEFAULT_CLASSES), size=(10, 10))
        codes = np.kron(blocks, np.ones((4, 4), dtype=np.int64)).astype(np.uint8)
        _FUZZ_MAPS[seed] = plane.with_surfaces(SurfaceLayer(codes))
    return _FUZZ_MAPS[seed]


@settings(max_examples=150, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 7), x=st.floats(12.0, 28.0), y=st.floats(12.0, 28.0),
       yaw=st.floats(-math.pi, math.pi), speed=st.floats(0.0, 5.0),
       steer_share=st.floats(-1.0, 1.0), torque=st.floats(-1.0, 1.0),
       duration=st.floats(0.05, 3.0), target=st.floats(0.0, 4.0))
def test_kernels_on_random_layers_keep_their_invariants(seed, x, y, yaw, speed,
                                                        steer_share, torque, duration,
                                                        target):
    """Whatever the ground: states stay finite and within the speed caps; a primitive's
    time is finite and positive; a brake never ends behind where it started nor takes
    negative time; the propagator agrees with the primitive it replays."""
    tm = _random_layer_map(seed)
    vehicle = VehicleParams()
    p = surface.kernel_params(vehicle, tm)
    e, o, g, r = tm.grids()
    steer = steer_share * vehicle.max_steering_rad
    st_p, x1, y1, yaw1, v1 = propagate(e, o, g, r, p, x, y, yaw, speed, steer,
                                                torque, duration)
    assert all(math.isfinite(q) for q in (x1, y1, yaw1, v1))
    assert -vehicle.max_reverse_speed_m_s - 1e-9 <= v1 <= vehicle.max_speed_m_s + 1e-9
    v0 = min(speed, arc_speed_cap_of(p, 1, steer))
    for mode in (MODE_PAPER, MODE_INTEGRATED):
        st_a, xa, ya, _ya, va, ta, _c = simulate_arc(
            e, o, g, r, p, x, y, yaw, v0, 1, steer, 2.0, SUBSTEP_M, mode)
        if st_a == OK:
            assert math.isfinite(ta) and ta > 0.0 and 0.0 <= va <= 5.0 + 1e-9
            if mode == MODE_INTEGRATED:  # the propagator's own substeps
                st_r, xr, yr, _yr, vr = propagate(e, o, g, r, p, x, y, yaw, v0,
                                                           steer, 1.0, ta)
                assert st_r == OK
                assert math.hypot(xr - xa, yr - ya) < 1e-6 and abs(vr - va) < 1e-6
    if speed > target:
        st_b, xb, yb, _yb, tb = simulate_brake(e, o, g, r, p, x, y, yaw, speed, 1,
                                                        steer, SUBSTEP_M, target)
        if st_b == OK:
            assert tb >= 0.0
            # Not behind the start along the (initial) heading, beyond what the arc bends.
            ahead = (xb - x) * math.cos(yaw) + (yb - y) * math.sin(yaw)
            assert ahead >= -1e-9


def test_compare_reports_the_distance_on_each_class():
    """``compare`` on road-or-mud: the row's median distance per class is the run's own
    (one run), and the run drove mostly on the road."""
    from ompl_terrain.scenario.files import load_scenario

    comparison = load_scenario("road-or-mud").compare(planners=["hybrid_astar"], runs=1,
                                                      smooth=False)
    (row,) = comparison.rows()
    result = comparison.runs[0].result
    assert result.success
    by_class = row["median_distance_by_surface_m"]
    assert by_class == {name: pytest.approx(c["distance_m"])
                        for name, c in result.surfaces.items()}
    assert by_class["road"] > 150.0
