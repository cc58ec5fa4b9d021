"""The braking distance bounds that let a braking substep skip its logarithm
(:mod:`ompl_terrain.vehicle.distance_bounds`): a proof that the distance exceeds the
substep is never wrong against the library's own distance, and it comes for most substeps
far from their target."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from ompl_terrain.vehicle.distance_bounds import brake_beyond, stop_beyond
from ompl_terrain.vehicle.longitudinal import braking_distance_m, stopping_distance_m

_MASS = st.floats(100.0, 20000.0)
_DRAG = st.floats(1e-3, 5.0)
_FORCE = st.floats(-2e5, -1e-3)
_SPEED = st.floats(0.0, 40.0)
_LENGTH = st.floats(1e-6, 50.0)


@settings(max_examples=400, deadline=None, derandomize=True)
@given(m=_MASS, b=_DRAG, a_n=_FORCE, v0=_SPEED, s=_LENGTH)
def test_a_stop_proven_beyond_the_substep_is_beyond_it(m, b, a_n, v0, s):
    if stop_beyond(m, b, a_n, v0, s):
        assert stopping_distance_m(m, b, a_n, v0) > s


@settings(max_examples=400, deadline=None, derandomize=True)
@given(m=_MASS, b=_DRAG, a_n=_FORCE, v0=_SPEED, share=st.floats(0.0, 1.0), s=_LENGTH)
def test_a_braking_proven_beyond_the_substep_is_beyond_it(m, b, a_n, v0, share, s):
    v1 = share * v0
    if brake_beyond(m, b, a_n, v0, v1, s):
        assert braking_distance_m(m, b, a_n, v0, v1) > s


@settings(max_examples=500, deadline=None, derandomize=True)
@given(m=_MASS, b=_DRAG, a_n=_FORCE, v0=st.floats(0.5, 40.0), share=st.floats(0.0, 0.9))
def test_the_proof_comes_where_the_distance_is_well_beyond(m, b, a_n, v0, share):
    """Within 1 % of ln q up to q = 1.4: a substep 5 % short of the distance is proven."""
    v1 = share * v0
    d_stop = stopping_distance_m(m, b, a_n, v0)
    d_brake = braking_distance_m(m, b, a_n, v0, v1)
    if b * v0 * v0 / -a_n < 0.4:
        assert stop_beyond(m, b, a_n, v0, 0.95 * d_stop)
    if (b * v0 * v0 - a_n) / (b * v1 * v1 - a_n) < 1.4:
        assert brake_beyond(m, b, a_n, v0, v1, 0.95 * d_brake)


def test_no_proof_for_a_force_that_does_not_brake():
    assert not stop_beyond(1500.0, 0.5, 0.0, 5.0, 0.25)
    assert not brake_beyond(1500.0, 0.5, 10.0, 5.0, 2.0, 0.25)
