"""Removing detours within a piece: Reeds–Shepp shortcuts between two of its points.

A sampling planner's path wanders: KPIECE1's smoke path loops round a point in the open
before it turns to its goal, and no smoother removes a loop (it averages curvature over a few
metres, it does not re-route). :mod:`.shortcut` removes needless cusps; this module removes
needless length between cusps. It is the same shortcut step of path post-processing
(Geraerts and Overmars, IJRR 26(8), 2007; OMPL's ``PathSimplifier::shortcutPath``, which
joins two points anywhere on the path, not only its vertices), restricted to curves that
drive one way, so that a piece stays a piece and its cusps stay where they are.

Within each piece, any two anchors (every :data:`ANCHOR_SPACING_M` of arc, at most
:data:`WINDOW_M` apart) are a candidate when the shortest Reeds–Shepp curve between their
poses at one of the given turning radii (the wider first) drives the piece's own direction
throughout and is shorter than the stretch between them by :data:`MIN_GAIN_M` and by
:data:`MIN_GAIN_SHARE` of it. Candidates are tried best first, the most length saved: one is
put in when the body is clear at every point of its curve (the simulator's footprint check;
on a rebuild, the tracker's margin to the wheel step limit too, :mod:`.margin`), its points
pass the envelope's tilt and wheel-step checks, and the piece drives no slower with it:
judged first on a window round the curve profiled between the piece's own speeds
(:func:`_no_slower_locally`), then on the whole piece's profile. When the piece's own
profile is infeasible, only curves over the failing step are tried, any piece whose failure
they leave behind is better, and the piece is returned changed only if its profile ends up
feasible; then the candidates of the new piece are listed again. Only stretches longer than
the straight line between their ends by the gain asked for are looked at (no curve is
shorter than that line), so a path that already runs straight costs no curve at all; and
after :data:`MAX_FAILED_TRIES` candidates in a row found wanting by the profile or the
envelope check the piece is left as it is, so a route whose length is the price of its slope
(round a pit, a zig-zag up a climb the vehicle cannot take straight) costs a few profiles.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Iterator

import numpy as np

from ompl_terrain.planners import reeds_shepp
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.trajectory.geometry import Piece, max_curvature_per_m, piece_headings
from ompl_terrain.trajectory.margin import piece_step_ratios, room
from ompl_terrain.trajectory.shortcut import RADIUS_FACTORS, curve_pieces
from ompl_terrain.trajectory.smoother import envelope_faults, piece_violations
from ompl_terrain.trajectory.speed_profile import SpeedProfile, piece_profile
from ompl_terrain.vehicle.params import VehicleParams

ANCHOR_SPACING_M = 2.0
"""Arc length between the points a detour may start or end at (m)."""
WINDOW_M = 40.0
"""The longest stretch of a piece one curve may replace (m of arc)."""
MIN_GAIN_M = 1.0
"""How much shorter than the stretch a curve must be (m): less is left to the smoother."""
MIN_GAIN_SHARE = 0.2
"""How much shorter than the stretch a curve must be, as a share of the stretch."""
LOCAL_MARGIN_M = 5.0
"""The piece kept on each side of a candidate's stretch when it is timed (m): room to brake
for the curve's arcs and to run up after it."""
MAX_FAILED_TRIES = 4
"""Candidates found wanting in a row (by the profile, or by the envelope's check on their
points, which stands in for a profile that would fail) without one put in, after which a
piece is left as it is (OMPL's ``shortcutPath`` bounds its "empty steps" so): a route whose
length is the price of its slope (round a pit, up a zig-zag) costs a few profiles, not one
per candidate."""
_WIDENINGS = 4  # window sides double at most this often in all (one side: 5 m -> 80 m)


def shortcut_detours(pieces: list[Piece], terrain: TerrainMap, vehicle: VehicleParams,
                     spacing_m: float, radius_factors: tuple[float, ...] = RADIUS_FACTORS,
                     profile_of: Callable[[Piece, bool], SpeedProfile] | None = None,
                     step_share: float | None = None) -> tuple[list[Piece], int]:
    """``pieces`` with detours within each piece replaced by one-way Reeds–Shepp curves
    (module doc), and how many were replaced. Each
    piece is profiled from rest to rest (the last one to its end speed), as the trajectory
    profiles it; ``profile_of(piece, last)``, when given, is that profile of a piece passed
    in (a caller's cache). ``step_share``: the tracker's margin to the wheel step limit a
    curve keeps (:func:`.margin.room`; None: none)."""
    r_min = 1.0 / max_curvature_per_m(vehicle.wheelbase_m, vehicle.rear_to_cg_m,
                                      vehicle.max_steering_rad)
    out: list[Piece] = []
    removed = 0
    for k, piece in enumerate(pieces):
        last = k == len(pieces) - 1
        end_speed = None if last else 0.0
        own = profile_of(piece, last) if profile_of is not None else \
            piece_profile(piece, terrain, vehicle, 0.0, end_speed)
        shortened, n = _piece_without_detours(piece, own, end_speed, terrain, vehicle,
                                              spacing_m, radius_factors, r_min, step_share)
        out.append(shortened)
        removed += n
    return out, removed


def _piece_without_detours(piece: Piece, original_profile: SpeedProfile,
                           end_speed_m_s: float | None, terrain: TerrainMap,
                           vehicle: VehicleParams, spacing_m: float,
                           radius_factors: tuple[float, ...], r_min: float,
                           step_share: float | None = None) -> tuple[Piece, int]:
    """One piece (whose profile is ``original_profile``) with its detours shortcut, best
    first (module doc), and how many curves were put in.
    A curve the local check accepts is put in only if the whole piece's profile with it is
    feasible and no slower (the local check's argument assumes a forward pass that is
    monotone in its start speed, and the simulator's is not quite); a piece whose own
    profile is infeasible is returned changed only if its profile became feasible."""
    if piece.length_m < MIN_GAIN_M + ANCHOR_SPACING_M:
        return piece, 0
    original, profile = piece, original_profile
    step = max(1, round(ANCHOR_SPACING_M / spacing_m))
    blocked: set[tuple[float, ...]] = set()  # not one way, the body or envelope: for good
    wanting: set[tuple[float, ...]] = set()  # profiled in vain: until the piece changes
    put_in = 0
    failures = 0  # candidates in a row found wanting by the profile or the envelope
    while failures < MAX_FAILED_TRIES:
        xy, s, yaw = _poses(piece)
        steps = piece_step_ratios(piece, terrain, vehicle) if step_share is not None \
            else np.zeros(len(xy))
        # An infeasible piece: a curve over the step where its profile fails, first.
        failing = None if profile.feasible else profile.failed_at
        accepted = None
        for a, b, factor in _candidates(xy, s, yaw, step, piece.direction, radius_factors,
                                        r_min, failing):
            key = (*np.round(xy[a], 6), round(float(yaw[a]), 6), *np.round(xy[b], 6),
                   round(float(yaw[b]), 6), factor)
            if key in blocked or key in wanting:
                continue
            curve = curve_pieces((*xy[a], yaw[a]), (*xy[b], yaw[b]), factor * r_min,
                                 spacing_m)
            if curve is None or len(curve) != 1 or len(piece_violations(
                    curve[0], terrain, vehicle,
                    step_room=room(steps[a + 1:b + 1], step_share))[0]):
                blocked.add(key)
                continue
            # A tilt or a wheel step on the curve's own points: the profile would fail there
            # (every candidate it refused on the two pits' path did: four window profiles a
            # build, about a fifth of the trajectory's time), so it counts as one profiled
            # in vain, without the profile.
            faulty = len(envelope_faults(curve[0], terrain, vehicle)) > 0
            whole = None
            if not faulty:  # else found wanting for good: it is the curve's geometry
                candidate = _spliced(piece, a, b, curve[0])
                if failing is None:
                    if _no_slower_locally(piece, profile, s, yaw, a, b, curve[0],
                                          end_speed_m_s, terrain, vehicle):
                        whole = piece_profile(candidate, terrain, vehicle, 0.0, end_speed_m_s)
                        if not whole.feasible or whole.time_s[-1] > profile.time_s[-1]:
                            whole = None
                else:  # feasible, or failing only past the curve: the failure is behind it
                    whole = piece_profile(candidate, terrain, vehicle, 0.0, end_speed_m_s)
                    if not whole.feasible and whole.failed_at <= a + len(curve[0].xy) - 1:
                        whole = None
            if whole is not None:
                accepted = (candidate, whole)
                break
            (blocked if faulty else wanting).add(key)
            failures += 1
            if failures >= MAX_FAILED_TRIES:
                break
        if accepted is None:
            break
        failures = 0
        wanting.clear()  # the speeds round every other candidate may have changed
        piece, profile = accepted
        put_in += 1
    if piece is original or not profile.feasible:
        return original, 0
    return piece, put_in


def _candidates(xy: np.ndarray, s: np.ndarray, yaw: np.ndarray, step: int, direction: int,
                radius_factors: tuple[float, ...], r_min: float, failing: int | None
                ) -> Iterator[tuple[int, int, float]]:
    """The piece's candidate curves ``(a, b, radius factor)``, the most length saved
    first: the stretches from anchor ``a`` to anchor ``b`` (over the step from point
    ``failing``, when given) whose one-way curve saves the gain asked for (module doc),
    each with the radius factors whose curve does, in the order given. Lazily: a stretch's
    curves are computed only when what the straight line would save ranks it next."""
    anchors = np.unique(np.append(np.arange(0, len(xy), step), len(xy) - 1))
    # (−length saved or its bound, a, b, radius factors once computed); a pair is in the
    # heap once at a time, so equal keys fall back to (a, b) and never compare factors.
    heap: list[tuple[float, int, int, tuple[float, ...] | None]] = []
    for k in range(1, len(anchors)):  # anchor pairs k apart, all at once
        a, b = anchors[:-k], anchors[k:]
        stretch = s[b] - s[a]
        near = stretch <= WINDOW_M
        if not near.any():
            break
        if failing is not None:
            near &= (a <= failing) & (b > failing)
        # No curve is shorter than the straight line, so its gain is at most the line's.
        bound = stretch - np.hypot(*(xy[b] - xy[a]).T)
        keep = near & (bound > np.maximum(MIN_GAIN_M, MIN_GAIN_SHARE * stretch))
        heap.extend(zip((-bound[keep]).tolist(), a[keep].tolist(), b[keep].tolist(),
                        [None] * int(keep.sum()), strict=True))
    heapq.heapify(heap)
    while heap:
        key, a, b, factors = heapq.heappop(heap)
        if factors is not None:  # its curves are known, and nothing left can save more
            yield from ((a, b, f) for f in factors)
            continue
        longest = s[b] - s[a] - max(MIN_GAIN_M, MIN_GAIN_SHARE * (s[b] - s[a]))
        lengths = [_one_way_length(xy[a], yaw[a], xy[b], yaw[b], f * r_min, direction)
                   for f in radius_factors]
        usable = tuple(f for f, length in zip(radius_factors, lengths, strict=True)
                       if length <= longest)
        if usable:
            saved = s[b] - s[a] - lengths[radius_factors.index(usable[0])]
            heapq.heappush(heap, (-saved, a, b, usable))


def _no_slower_locally(piece: Piece, profile: SpeedProfile, s: np.ndarray, yaw: np.ndarray,
                       a: int, b: int, curve: Piece, end_speed_m_s: float | None,
                       terrain: TerrainMap, vehicle: VehicleParams) -> bool:
    """Whether the piece with points ``a`` to ``b`` replaced by ``curve`` drives no slower,
    judged on a window round the curve: the window profiled from the piece's own speed at
    its start to its own speed at its end (the piece's end speed at the piece's end)
    feasibly, reaching that end speed, and in no more time than the piece takes there. The
    piece's own profile outside the window and this one inside it then join into a feasible
    profile of the new piece that is no slower, and the time-optimal one is no slower than
    that (were the simulator's forward pass monotone in its start speed; it nearly is, and
    the caller profiles the whole piece before it takes the curve). The window reaches
    :data:`LOCAL_MARGIN_M` beyond the curve on each side at first; a side is doubled (up
    to the piece's end) while the window cannot brake from the start speed (the curve needs
    a slower entry) or arrives slower than the end speed (a shorter run-up)."""
    n = len(s)
    back = ahead = LOCAL_MARGIN_M
    for _ in range(_WIDENINGS + 1):
        a0 = int(np.searchsorted(s, s[a] - back))
        b1 = min(int(np.searchsorted(s, s[b] + ahead)), n - 1)
        window = _spliced(Piece(piece.xy[a0:b1 + 1], piece.direction, float(yaw[a0]),
                                float(yaw[b1]),
                                None if piece.kappa_per_m is None else
                                piece.kappa_per_m[a0:b1 + 1]), a - a0, b - a0, curve)
        v_start = float(profile.speed_m_s[a0])
        v_end = float(profile.speed_m_s[b1]) if b1 < n - 1 else end_speed_m_s
        local = piece_profile(window, terrain, vehicle, v_start, v_end)
        if local.feasible:
            if v_end is None or local.speed_m_s[-1] >= v_end - 1e-6:
                return bool(local.time_s[-1] <= profile.time_s[b1] - profile.time_s[a0])
            ahead *= 2.0  # arrives slower than the piece goes on from: a shorter run-up
        elif local.failed_at == 0 and local.speed_m_s[0] < v_start - 1e-6 and a0 > 0:
            back *= 2.0  # cannot brake from the start speed: the curve needs a slower entry
        else:
            return False  # a stall, a runaway, a wheel step, a side force
    return False


def _poses(piece: Piece) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The piece's points, their arc length (m) and the vehicle's heading there (rad; the
    piece's own at its ends)."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(piece.xy, axis=0).T))])
    return piece.xy, s, piece_headings(piece)


def _one_way_length(xy_a: np.ndarray, yaw_a: float, xy_b: np.ndarray, yaw_b: float,
                    radius_m: float, direction: int) -> float:
    """The length (m) of the shortest Reeds–Shepp curve from pose a to pose b, ``math.inf``
    when it does not drive only ``direction`` (before it is sampled: most candidates fail
    here)."""
    n, _, lengths, total = reeds_shepp.curve(float(xy_a[0]), float(xy_a[1]), float(yaw_a),
                                             float(xy_b[0]), float(xy_b[1]), float(yaw_b),
                                             radius_m)
    # A piece of no length (below curve_pieces' 1e-6 m) drives no way.
    return float(total) if np.all(lengths[:n] * direction > -1e-6) else math.inf


def _spliced(piece: Piece, a: int, b: int, curve: Piece) -> Piece:
    """``piece`` with its points ``a`` to ``b`` replaced by ``curve``'s (which runs from
    point ``a``'s pose to point ``b``'s; its last point stands for point ``b``)."""
    xy = np.concatenate([piece.xy[:a + 1], curve.xy[1:], piece.xy[b + 1:]])
    kappa = None
    if piece.kappa_per_m is not None and curve.kappa_per_m is not None:
        kappa = np.concatenate([piece.kappa_per_m[:a + 1], curve.kappa_per_m[1:],
                                piece.kappa_per_m[b + 1:]])
    return Piece(xy, piece.direction, piece.yaw_start_rad, piece.yaw_end_rad, kappa)
