"""Shortest Reeds–Shepp curves, compiled: the segments of the analytic shot.

Reeds and Shepp ("Optimal paths for a car that goes both forwards and backwards", Pacific J.
Math. 145(2), 1990) show that a shortest path of a car with a minimum turning radius that
drives both ways is one of 48 words of at most five pieces: arcs left (L) or right (R) at
the minimum radius and straights (S), each driven forwards (+) or backwards (−), from the
families CSC, CCC, CCCC, CCSC and CCSCC. Their section 8 gives each family's base word in
closed form (formulas 8.1 to 8.11, two of them with typos the later literature corrects);
the other words follow by three symmetries of the base problem (x, y, φ), all in units of
the radius:

* timeflip, (−x, y, −φ): every piece driven the other way (lengths negated);
* reflect, (x, −y, −φ): left and right swapped;
* backwards, (x cos φ + y sin φ, x sin φ − y cos φ, φ): the pieces in reverse order.

OMPL's ``ReedsSheppStateSpace`` implements the same formulas; its length is the oracle of
``tests/test_reeds_shepp.py``. It is reimplemented here because the 2.0.1 wheel exposes a
curve's length but not its pieces, and reading the pieces back from ``interpolate`` samples
took most of a shot's time (hundreds of Python calls per curve).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

STRAIGHT, LEFT, RIGHT = 0, 1, -1
"""Piece kinds: the sign of the curvature (left turns are counter-clockwise)."""

MAX_PIECES = 5

_ZERO = 10.0 * 2.220446049250313e-16  # ten machine epsilons, as OMPL's tolerance
_HALF_PI = 0.5 * math.pi


@njit(cache=True, inline="always")
def _mod2pi(a: float) -> float:
    """``a`` wrapped to [−π, π] (fmod, then one turn)."""
    v = np.fmod(a, 2.0 * math.pi)
    if v < -math.pi:
        v += 2.0 * math.pi
    elif v > math.pi:
        v -= 2.0 * math.pi
    return v


@njit(cache=True, inline="always")
def _tau_omega(u: float, v: float, xi: float, eta: float, phi: float) -> tuple[float, float]:
    delta = _mod2pi(u - v)
    a = math.sin(u) - math.sin(delta)
    b = math.cos(u) - math.cos(delta) - 1.0
    t1 = math.atan2(eta * a - xi * b, xi * a + eta * b)
    t2 = 2.0 * (math.cos(delta) - math.cos(v) - math.cos(u)) + 3.0
    tau = _mod2pi(t1 + math.pi) if t2 < 0.0 else _mod2pi(t1)
    return tau, _mod2pi(tau - u + v - phi)


# Base words, each (ok, t, u, v) for the end pose (x, y, phi) in radius units.

@njit(cache=True)
def _lp_sp_lp(x: float, y: float, phi: float) -> tuple[bool, float, float, float]:
    """L+ S+ L+ (formula 8.1)."""
    xi, eta = x - math.sin(phi), y - 1.0 + math.cos(phi)
    u, t = math.hypot(xi, eta), math.atan2(eta, xi)
    v = _mod2pi(phi - t)
    return t >= -_ZERO and v >= -_ZERO, t, u, v


@njit(cache=True)
def _lp_sp_rp(x: float, y: float, phi: float) -> tuple[bool, float, float, float]:
    """L+ S+ R+ (formula 8.2)."""
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho2 = xi * xi + eta * eta
    if rho2 < 4.0:
        return False, 0.0, 0.0, 0.0
    u = math.sqrt(rho2 - 4.0)
    t = _mod2pi(math.atan2(eta, xi) + math.atan2(2.0, u))
    v = _mod2pi(t - phi)
    return t >= -_ZERO and v >= -_ZERO, t, u, v


@njit(cache=True)
def _lp_rm_l(x: float, y: float, phi: float) -> tuple[bool, float, float, float]:
    """L+ R− L (formulas 8.3 and 8.4)."""
    xi, eta = x - math.sin(phi), y - 1.0 + math.cos(phi)
    rho = math.hypot(xi, eta)
    if rho > 4.0:
        return False, 0.0, 0.0, 0.0
    u = -2.0 * math.asin(0.25 * rho)
    t = _mod2pi(math.atan2(eta, xi) + 0.5 * u + math.pi)
    v = _mod2pi(phi - t + u)
    return t >= -_ZERO and u <= _ZERO, t, u, v


@njit(cache=True)
def _lp_rup_lum_rm(x: float, y: float, phi: float) -> tuple[bool, float, float, float]:
    """L+ R+ L− R− (formula 8.7); the middle pieces are u and −u."""
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho = 0.25 * (2.0 + math.hypot(xi, eta))
    if rho > 1.0:
        return False, 0.0, 0.0, 0.0
    u = math.acos(rho)
    t, v = _tau_omega(u, -u, xi, eta, phi)
    return t >= -_ZERO and v <= _ZERO, t, u, v


@njit(cache=True)
def _lp_rum_lum_rp(x: float, y: float, phi: float) -> tuple[bool, float, float, float]:
    """L+ R− L− R+ (formula 8.8); the middle pieces are both u."""
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho = (20.0 - xi * xi - eta * eta) / 16.0
    if rho < 0.0 or rho > 1.0:
        return False, 0.0, 0.0, 0.0
    u = -math.acos(rho)
    if u < -_HALF_PI:
        return False, 0.0, 0.0, 0.0
    t, v = _tau_omega(u, u, xi, eta, phi)
    return t >= -_ZERO and v >= -_ZERO, t, u, v


@njit(cache=True)
def _lp_rm_sm_lm(x: float, y: float, phi: float) -> tuple[bool, float, float, float]:
    """L+ R−(π/2) S− L− (formula 8.9)."""
    xi, eta = x - math.sin(phi), y - 1.0 + math.cos(phi)
    rho = math.hypot(xi, eta)
    if rho < 2.0:
        return False, 0.0, 0.0, 0.0
    r = math.sqrt(rho * rho - 4.0)
    u = 2.0 - r
    t = _mod2pi(math.atan2(eta, xi) + math.atan2(r, -2.0))
    v = _mod2pi(phi - _HALF_PI - t)
    return t >= -_ZERO and u <= _ZERO and v <= _ZERO, t, u, v


@njit(cache=True)
def _lp_rm_sm_rm(x: float, y: float, phi: float) -> tuple[bool, float, float, float]:
    """L+ R−(π/2) S− R− (formula 8.10)."""
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho = math.hypot(-eta, xi)
    if rho < 2.0:
        return False, 0.0, 0.0, 0.0
    t = math.atan2(xi, -eta)
    u = 2.0 - rho
    v = _mod2pi(t + _HALF_PI - phi)
    return t >= -_ZERO and u <= _ZERO and v <= _ZERO, t, u, v


@njit(cache=True)
def _lp_rm_s_lm_rp(x: float, y: float, phi: float) -> tuple[bool, float, float, float]:
    """L+ R−(π/2) S− L−(π/2) R+ (formula 8.11)."""
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho = math.hypot(xi, eta)
    if rho < 2.0:
        return False, 0.0, 0.0, 0.0
    u = 4.0 - math.sqrt(rho * rho - 4.0)
    if u > _ZERO:
        return False, 0.0, 0.0, 0.0
    t = _mod2pi(math.atan2((4.0 - u) * xi - 2.0 * eta, -2.0 * xi + (u - 4.0) * eta))
    v = _mod2pi(t - phi)
    return t >= -_ZERO and v >= -_ZERO, t, u, v


N_WORDS = 8

# Each base word's pieces (kinds) and how many it has: L+S+L+, L+S+R+, L+R−L, L+R+L−R−,
# L+R−L−R+, L+R−S−L−, L+R−S−R−, L+R−S−L−R+ (word 0 to 7).
_WORD_KINDS = np.array([
    [LEFT, STRAIGHT, LEFT, 0, 0],
    [LEFT, STRAIGHT, RIGHT, 0, 0],
    [LEFT, RIGHT, LEFT, 0, 0],
    [LEFT, RIGHT, LEFT, RIGHT, 0],
    [LEFT, RIGHT, LEFT, RIGHT, 0],
    [LEFT, RIGHT, STRAIGHT, LEFT, 0],
    [LEFT, RIGHT, STRAIGHT, RIGHT, 0],
    [LEFT, RIGHT, STRAIGHT, LEFT, RIGHT],
], dtype=np.int64)
_WORD_PIECES = np.array([3, 3, 3, 4, 4, 4, 4, 5], dtype=np.int64)


@njit(cache=True)
def _base_word(word: int, x: float, y: float, phi: float) -> tuple[bool, np.ndarray]:
    """Base word ``word`` (0..7) at (x, y, φ): ``(ok, lengths)``, the pieces' lengths in
    radius units, signed by the direction of travel (kinds: ``_WORD_KINDS[word]``)."""
    lengths = np.zeros(MAX_PIECES)
    if word == 0:
        ok, t, u, v = _lp_sp_lp(x, y, phi)
    elif word == 1:
        ok, t, u, v = _lp_sp_rp(x, y, phi)
    elif word == 2:
        ok, t, u, v = _lp_rm_l(x, y, phi)
    elif word == 3:
        ok, t, u, v = _lp_rup_lum_rm(x, y, phi)
    elif word == 4:
        ok, t, u, v = _lp_rum_lum_rp(x, y, phi)
    elif word == 5:
        ok, t, u, v = _lp_rm_sm_lm(x, y, phi)
    elif word == 6:
        ok, t, u, v = _lp_rm_sm_rm(x, y, phi)
    else:
        ok, t, u, v = _lp_rm_s_lm_rp(x, y, phi)
    lengths[0] = t
    if word <= 2:  # C S C and C C C: t, u, v
        lengths[1] = u
        lengths[2] = v
    elif word <= 4:  # C C C C: t, u, ∓u, v
        lengths[1] = u
        lengths[2] = -u if word == 3 else u
        lengths[3] = v
    elif word <= 6:  # C C(π/2) S C: t, −π/2, u, v
        lengths[1] = -_HALF_PI
        lengths[2] = u
        lengths[3] = v
    else:  # C C(π/2) S C(π/2) C: t, −π/2, u, −π/2, v
        lengths[1] = -_HALF_PI
        lengths[2] = u
        lengths[3] = -_HALF_PI
        lengths[4] = v
    return ok, lengths


@njit(cache=True)
def shortest_path(x: float, y: float, phi: float) -> tuple[int, np.ndarray, np.ndarray, float]:
    """The shortest Reeds–Shepp curve from the origin heading along +x to (x, y, φ), all in
    units of the turning radius: ``(pieces, kinds, lengths, total length)``; ``kinds[k]``
    is ``LEFT``, ``RIGHT`` or ``STRAIGHT``, ``lengths[k]`` the signed length (negative:
    driven backwards; for an arc, the heading change in radians times its sign of travel)."""
    best_n = 0
    best_kinds = np.zeros(MAX_PIECES, dtype=np.int64)
    best_lengths = np.zeros(MAX_PIECES)
    best_total = math.inf
    xb = x * math.cos(phi) + y * math.sin(phi)
    yb = x * math.sin(phi) - y * math.cos(phi)
    for word in range(N_WORDS):
        # CCC and both CCSC words also hold read backwards (the pieces in reverse order).
        n_passes = 2 if word == 2 or word == 5 or word == 6 else 1
        for backwards in range(n_passes):
            bx, by = (xb, yb) if backwards else (x, y)
            for symmetry in range(4):
                flip = symmetry == 1 or symmetry == 3  # timeflip: drive every piece the other way
                reflect = symmetry >= 2  # reflect: left and right swapped
                sx = -bx if flip else bx
                sy = -by if reflect else by
                sphi = -phi if flip != reflect else phi
                ok, lengths = _base_word(word, sx, sy, sphi)
                if not ok:
                    continue
                n = _WORD_PIECES[word]
                kinds = _WORD_KINDS[word]
                total = 0.0
                for k in range(n):
                    total += abs(lengths[k])
                if total >= best_total:
                    continue
                best_total = total
                best_n = n
                for k in range(MAX_PIECES):
                    j = n - 1 - k if backwards else k
                    if k < n:
                        best_kinds[k] = -kinds[j] if reflect else kinds[j]
                        best_lengths[k] = -lengths[j] if flip else lengths[j]
                    else:
                        best_kinds[k] = STRAIGHT
                        best_lengths[k] = 0.0
    return best_n, best_kinds, best_lengths, best_total


@njit(cache=True)
def curve(x0: float, y0: float, yaw0: float, x1: float, y1: float, yaw1: float,
          radius_m: float) -> tuple[int, np.ndarray, np.ndarray, float]:
    """The shortest curve between two poses (m, rad) at turning radius ``radius_m``:
    ``(pieces, kinds, signed lengths in m, total length m)``."""
    dx, dy = x1 - x0, y1 - y0
    c, s = math.cos(yaw0), math.sin(yaw0)
    n, kinds, lengths, total = shortest_path((c * dx + s * dy) / radius_m,
                                             (-s * dx + c * dy) / radius_m, yaw1 - yaw0)
    return n, kinds, lengths * radius_m, total * radius_m


@njit(cache=True)
def end_pose(x: float, y: float, yaw: float, kinds: np.ndarray, lengths_m: np.ndarray,
             n: int, radius_m: float) -> tuple[float, float, float]:
    """Where driving pieces ``kinds``/``lengths_m`` from (x, y, ψ) ends (exact arcs)."""
    for k in range(n):
        s = lengths_m[k]
        if kinds[k] == STRAIGHT:
            x += s * math.cos(yaw)
            y += s * math.sin(yaw)
        else:
            turn = kinds[k] * s / radius_m  # heading change (rad)
            x += kinds[k] * radius_m * (math.sin(yaw + turn) - math.sin(yaw))
            y -= kinds[k] * radius_m * (math.cos(yaw + turn) - math.cos(yaw))
            yaw += turn
    return x, y, yaw
