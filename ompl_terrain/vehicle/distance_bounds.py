"""Cheap lower bounds on the closed-form braking distances of
:mod:`ompl_terrain.vehicle.longitudinal`, so that a braking substep that certainly does not
reach its target speed skips the logarithm that says so.

Both distances are ``(m / 2b) ln q`` with ``q >= 1``: to rest
(:func:`~ompl_terrain.vehicle.longitudinal.stopping_distance_m`, ``q = 1 + b v0² / |A|``) and
to a speed ``v1`` (:func:`~ompl_terrain.vehicle.longitudinal.braking_distance_m`,
``q = (b v0² − A) / (b v1² − A)``). For ``q >= 1``, ``ln q >= 2 (q − 1) / (q + 1)``: both
sides are 0 at ``q = 1`` and the left's derivative ``1/q`` is at least the right's
``4 / (q + 1)²`` (as ``(q + 1)² >= 4q``). The bound is within 1 % of ``ln q`` up to
``q = 1.4`` (a substep's share of a braking is far smaller), and it needs no logarithm.

A caller asks whether the distance exceeds a substep's slope length ``s``: True is a proof,
False means "compute it", and the caller's test ``distance <= s`` answers the same either
way, so the shortcut changes no result. The bound is computed from the same rounded ``q``
(or ``q − 1``) as the library's logarithm, so only the rounding of the bound's few
operations and of the logarithm (a few ulps each) separate them: the margin of 1e-12
relative covers them.
"""

from __future__ import annotations

from numba import njit

_MARGIN = 1e-12
"""Relative margin of the proof (rounding of a few ulps is ~1e-15)."""


@njit(cache=True, inline="always")
def stop_beyond(m: float, b: float, a_n: float, v0: float, s: float) -> bool:
    """Whether :func:`~ompl_terrain.vehicle.longitudinal.stopping_distance_m` from ``v0``
    (m/s) under ``A = a_n`` (N) certainly exceeds ``s`` (m): ``(m / 2b) ln(1 + z)`` with
    ``z = b v0² / |A|`` (the library's own argument), at least ``(m / b) z / (2 + z)``.
    False for ``A >= 0`` (the caller's own test handles those)."""
    if not a_n < 0.0:
        return False
    z = b * v0 * v0 / -a_n
    return m / b * z / (2.0 + z) > s * (1.0 + _MARGIN)


@njit(cache=True, inline="always")
def brake_beyond(m: float, b: float, a_n: float, v0: float, v1: float, s: float) -> bool:
    """Whether :func:`~ompl_terrain.vehicle.longitudinal.braking_distance_m` from ``v0``
    down to ``v1`` (m/s) under ``A = a_n < 0`` (N) certainly exceeds ``s`` (m):
    ``(m / 2b) ln q`` with the library's ``q = (b v0² − A) / (b v1² − A)``, at least
    ``(m / b) (q − 1) / (q + 1)`` (``q − 1`` is exact for ``q`` in [1, 2])."""
    if not a_n < 0.0:
        return False
    q = (b * v0 * v0 - a_n) / (b * v1 * v1 - a_n)
    return m / b * (q - 1.0) / (q + 1.0) > s * (1.0 + _MARGIN)
