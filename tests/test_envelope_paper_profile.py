"""The paper profile (every envelope limit off) reproduces the pre-envelope results.

The reference is known data: what Hybrid-A* returned on every bundled scenario at commit
abea762, the last commit before the envelope, recorded by
``tests/benchmarks/paper_profile_reference.py`` (the status, the search's counts, the travel
times and the whole re-simulated path array).

The comparison has tolerances, not byte equality: the same code gives other last digits on
another CPU or with another build of numpy, numba or libm (vectorised transcendental
functions, fused multiply-adds where the CPU has them, numpy's SIMD dispatch by CPU
features), so a hash of float arrays recorded on one machine fails on the next. The search
is deterministic given its floats, and those last-digit differences are far below what would
change a comparison between two nodes' costs, so the counts are compared exactly. A
bit-for-bit check of two codes belongs on one machine, in one run of that script for each.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE / "benchmarks"))
from paper_profile_reference import run_case  # noqa: E402

REFERENCE = json.loads((HERE / "data" / "paper_profile_reference.json").read_text())["cases"]
#: Where the reference planner's own model changed since: ``braking_decel_m_s2`` is the
#: vehicle's deceleration, the brakes taking what rolling resistance and drag leave
#: (issue 37, ``vehicle/brake_law.py``; before, the brakes alone gave it), so the paper
#: model's stops at the cusps the search explores differ. On the 65 N·m hill the search
#: expands 36158 nodes (36248 at abea762); its path, times and controls are unchanged.
SINCE_BRAKING = {"hill-torque-sweep/paper-torque": {"expanded_nodes": 36158}}

TIME_RTOL = 1e-9
"""Relative tolerance of a travel time (and of the path's time column)."""
LENGTH_ATOL_M = 1e-6
ANGLE_ATOL_RAD = 1e-9
SPEED_ATOL_M_S = 1e-6
TORQUE_ATOL_NM = 1e-6
#: Per column of ``PlanResult.path_array()`` (t, x, y, z, yaw, v, steer, torque): the
#: absolute tolerance, and the relative one.
PATH_TOLERANCES = [(1e-9, TIME_RTOL), (LENGTH_ATOL_M, 0.0), (LENGTH_ATOL_M, 0.0),
                   (LENGTH_ATOL_M, 0.0), (ANGLE_ATOL_RAD, 0.0), (SPEED_ATOL_M_S, 0.0),
                   (ANGLE_ATOL_RAD, 0.0), (TORQUE_ATOL_NM, TIME_RTOL)]


def assert_same_result(got: dict, want: dict) -> None:
    """``got`` is ``want`` up to the stated float tolerances (counts and status exactly)."""
    for key in ("status", "expanded_nodes", "n_controls"):
        assert got[key] == want[key], key
    for key in ("travel_time_s", "resim_travel_time_s"):
        if want[key] is None or not math.isfinite(want[key]):
            assert got[key] == want[key] or not math.isfinite(got[key]), key
        else:
            assert got[key] == pytest.approx(want[key], rel=TIME_RTOL, abs=0.0), key
    if want["path"] is None:
        assert got["path"] is None
        return
    path, ref = np.asarray(got["path"]), np.asarray(want["path"])
    assert path.shape == ref.shape
    for column, (atol, rtol) in enumerate(PATH_TOLERANCES):
        np.testing.assert_allclose(path[:, column], ref[:, column], rtol=rtol, atol=atol,
                                   err_msg=f"path column {column}")


@pytest.mark.paper
@pytest.mark.parametrize("key", sorted(REFERENCE))
def test_paper_profile_reproduces_the_pre_envelope_planner(key):
    name, variant = key.split("/")
    assert_same_result(run_case(name, variant), {**REFERENCE[key], **SINCE_BRAKING.get(key, {})})


def test_the_comparison_catches_a_small_change():
    """The tolerances are tight: a path moved by 10 µm, or a time changed in its eighth
    digit, fails."""
    want = REFERENCE[sorted(REFERENCE)[0]]
    moved = json.loads(json.dumps(want))
    moved["path"][len(moved["path"]) // 2][1] += 1e-5
    with pytest.raises(AssertionError):
        assert_same_result(moved, want)
    slower = dict(want, travel_time_s=want["travel_time_s"] * (1 + 1e-8))
    with pytest.raises(AssertionError):
        assert_same_result(slower, want)
    assert_same_result(json.loads(json.dumps(want)), want)
