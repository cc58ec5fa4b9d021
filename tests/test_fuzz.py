"""Property-based fuzzing (Hypothesis): scenario tables, vehicle parameters and small rasters.

The invariant for every target: the program returns a result or raises the project's own
error type (:class:`~ompl_terrain.errors.OmplTerrainError`). It never raises anything else,
never hangs past its limit plus a margin, and a plan it reports as a path re-simulates.

The default run draws ``FUZZ_EXAMPLES`` examples per target (about a minute in all on a
2-core machine); ``OMPL_TERRAIN_FUZZ_EXAMPLES=10000`` runs the long campaign. Failing
examples found so far are kept below as explicit ``@example`` cases (the corpus).
"""

from __future__ import annotations

import math
import os
import time
import warnings

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from ompl_terrain.errors import OmplTerrainError
from ompl_terrain.vehicle.params import VehicleParams

FUZZ_EXAMPLES = int(os.environ.get("OMPL_TERRAIN_FUZZ_EXAMPLES", "200"))
FUZZ = settings(max_examples=FUZZ_EXAMPLES, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

# Numbers at the edges: zeros of both signs, non-finite, huge, tiny, and plain ones.
edge_floats = st.one_of(
    st.sampled_from([0.0, -0.0, math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, 1e-9,
                     -1.0, 0.5, 1.0, 2.0, 30.0, 1e6]),
    st.floats(-1e4, 1e4, allow_nan=False))
edge_ints = st.sampled_from([0, -1, 1, 2, 7, 255, 256, 2**31, 2**63, -(2**63), 10**30])
values = st.one_of(edge_floats, edge_ints, st.booleans(), st.text(max_size=8),
                   st.lists(edge_floats, max_size=5))

VEHICLE_KEYS = sorted(k for k in VehicleParams.__dataclass_fields__ if not k.startswith("_"))


def _own_error_or_result(call):
    """Run ``call``; an OmplTerrainError is a fine answer, anything else fails the test."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return call()
        except OmplTerrainError:
            return None


# --- vehicle parameters -------------------------------------------------------------------
@FUZZ
@given(st.dictionaries(st.sampled_from(VEHICLE_KEYS + ["profile", "not_a_key"]), values,
                       max_size=4))
@example({"max_speed_m_s": 1e6})                      # item 6: a hang at 12 GB
@example({"n_steering": 256})                          # item 8: int8 overflow
@example({"drive_torque_nm": math.nan})
@example({"drive_torque_nm": 0.0})                     # found: accepted, could not move
@example({"n_driven_wheels": 0.0})                     # found: ZeroDivisionError
@example({"gravity_m_s2": 5e-324, "mass_kg": 5e-324})  # found: m·g underflowed to 0
@example({"wheel_radius_m": 5e-324, "gravity_m_s2": 5e-324})  # found: a NaN climb slope
@example({"max_steering_deg": 5e-324})                 # found: an infinite turning radius
def test_vehicle_params_accept_or_refuse_clearly(changes):
    vehicle = _own_error_or_result(lambda: VehicleParams().replace(**changes))
    if vehicle is not None:  # accepted: its derived quantities are physical
        assert 0.0 <= vehicle.max_climbable_slope_rad() <= math.pi / 2
        assert 0.0 < vehicle.min_turning_radius_m < math.inf
        assert 0.0 < vehicle.max_speed_m_s < math.inf


# --- scenario tables ----------------------------------------------------------------------
def _scenario_tables():
    pose = st.fixed_dictionaries({"x": edge_floats, "y": edge_floats},
                                 optional={"yaw_deg": edge_floats})
    goal = st.fixed_dictionaries({"x": edge_floats, "y": edge_floats},
                                 optional={"tolerance_m": edge_floats, "yaw_deg": edge_floats,
                                           "yaw_tolerance_deg": edge_floats})
    planning = st.fixed_dictionaries({}, optional={
        "planners": st.lists(st.sampled_from(["hybrid_astar", "rrt", "nope"]), max_size=2),
        "time_limit_s": edge_floats, "runs": edge_ints, "seed": edge_ints})
    terrain = st.one_of(
        st.just({"synthetic": "smoke"}),
        st.fixed_dictionaries({"synthetic": st.sampled_from(["smoke", "flat", "nope"])},
                              optional={"params": st.dictionaries(
                                  st.sampled_from(["seed", "size_m", "width_m", "bogus"]),
                                  values, max_size=2),
                                  "inflation_radius_m": edge_floats}),
        st.fixed_dictionaries({"dtm": st.sampled_from(["missing.tif", ""])}))
    return st.fixed_dictionaries(
        {"name": st.sampled_from(["fuzz", ""]), "terrain": terrain, "start": pose,
         "goal": goal},
        optional={"frame": st.sampled_from(["local", "crs", "other"]), "planning": planning,
                  "vehicle": st.dictionaries(st.sampled_from(VEHICLE_KEYS), values,
                                             max_size=2),
                  "planners": st.dictionaries(
                      st.sampled_from(["hybrid_astar", "rrt"]),
                      st.dictionaries(st.sampled_from(["heuristic", "weight", "n_steering",
                                                       "goal_bias", "bogus"]), values,
                                      max_size=2), max_size=1)})


@FUZZ
@given(raw=_scenario_tables())
@example(raw={"name": "fuzz", "terrain": {"synthetic": "smoke"},
              "start": {"x": 8.0, "y": 30.0},
              "goal": {"x": 52.0, "y": 30.0, "yaw_deg": 180.0}})  # item 4: heading, no tolerance
def test_scenario_tables_load_or_refuse_clearly(raw, tmp_path_factory):
    from ompl_terrain.scenario import scenario_from_dict

    source = tmp_path_factory.mktemp("fuzz") / "fuzz.toml"

    def load_and_build():
        scenario = scenario_from_dict(raw, source)
        for case in scenario.cases():
            problem = scenario.problem(case)
            scenario.check_planner_params(case, problem)
        return scenario

    _own_error_or_result(load_and_build)


# --- small rasters, loaded and planned on ---------------------------------------------------
@st.composite
def rasters(draw):
    rows = draw(st.integers(2, 24))
    cols = draw(st.integers(2, 24))
    base = draw(st.floats(-500.0, 4000.0))
    z = base + draw(st.floats(0.0, 5.0)) * np.random.default_rng(
        draw(st.integers(0, 2**16))).random((rows, cols))
    kind = draw(st.sampled_from(["clean", "nodata", "fill", "spike", "nan", "all_nodata"]))
    nodata = -9999.0
    if kind == "nodata":
        z[: rows // 2, :] = nodata
    elif kind == "fill":
        z[0, 0] = -3.4e38  # an undeclared float32 fill value
    elif kind == "spike":
        z[rows // 2, cols // 2] = 1e6
    elif kind == "nan":
        z[:, 0] = np.nan
    elif kind == "all_nodata":
        z[:] = nodata
    declare = draw(st.booleans())
    crs = draw(st.sampled_from(["EPSG:32633", "EPSG:4326", None]))
    res = draw(st.sampled_from([1.0, 0.5, 2.0]))
    return z, (nodata if declare else None), crs, res


@FUZZ
@given(raster=rasters())
def test_small_rasters_load_and_plan_or_refuse_clearly(raster, tmp_path_factory):
    import rasterio
    from affine import Affine

    from ompl_terrain.planning import plan
    from ompl_terrain.problem import TerrainProblem
    from ompl_terrain.terrain.raster import load_geotiff

    z, nodata, crs, res = raster
    path = tmp_path_factory.mktemp("raster") / "dtm.tif"
    rows, cols = z.shape
    with rasterio.open(path, "w", driver="GTiff", width=cols, height=rows, count=1,
                       dtype="float64", crs=crs, nodata=nodata,
                       transform=Affine(res, 0.0, 500000.0, 0.0, -res, 5460000.0)) as ds:
        ds.write(z, 1)
    terrain = _own_error_or_result(lambda: load_geotiff(path))
    if terrain is None:
        return
    start = (0.25 * terrain.width_m, 0.5 * terrain.height_m, 0.0)
    goal = (0.75 * terrain.width_m, 0.5 * terrain.height_m)
    problem = _own_error_or_result(lambda: TerrainProblem(terrain, None, start, goal,
                                                          goal_tolerance_m=1.0))
    if problem is None:
        return
    t0 = time.perf_counter()
    result = _own_error_or_result(lambda: plan(problem, "hybrid_astar", time_limit_s=2.0,
                                               seed=0, smooth=False))
    assert time.perf_counter() - t0 < 2.0 + 30.0  # the limit, plus re-simulation's margin
    if result is not None and result.status == "exact":
        assert result.valid
