"""Building a trajectory from a re-simulated path: split at the direction changes, shortcut
cusps and detours, smooth each piece, profile its speed, and check it closed loop, with the
retries that keep a piece no slower than the search's geometry."""

from __future__ import annotations

import dataclasses
import math
import time
from typing import TYPE_CHECKING

import numpy as np

from ompl_terrain.trajectory.detours import shortcut_detours
from ompl_terrain.trajectory.geometry import (
    Piece,
    curvatures,
    piece_curvatures,
    piece_headings,
    split_pieces,
)
from ompl_terrain.trajectory.margin import STEP_SHARE
from ompl_terrain.trajectory.shortcut import RADIUS_FACTORS, shortcut_cusps
from ompl_terrain.trajectory.smoother import (
    MIN_SMOOTHING_POINTS,
    envelope_faults,
    smooth_piece,
)
from ompl_terrain.trajectory.speed_profile import (
    LIMITS,
    PLANNED_GRIP_SHARE,
    SpeedProfile,
    piece_profile,
)
from ompl_terrain.trajectory.tracking import track
from ompl_terrain.trajectory.types import Trajectory, TrajectoryPiece
from ompl_terrain.vehicle.status import STALL, STEP

if TYPE_CHECKING:
    from ompl_terrain.ompl_glue.problem import TerrainProblem
    from ompl_terrain.terrain.map import TerrainMap
    from ompl_terrain.vehicle.params import VehicleParams

SAMPLE_SPACING_M = 0.25
"""Spacing of the trajectory's points along the ground (m): the simulator's substep."""
SLOWER_SHARE = 0.01
"""A smoothed piece whose profiled time exceeds the search geometry's by more than this
share is smoothed again over a shorter length, and keeps the search's geometry when even
the shortest is too slow."""
SHORTCUT_RADIUS_LADDER = (RADIUS_FACTORS, RADIUS_FACTORS[-1:])
"""The cusp shortcuts' turning radii (in the steering's smallest) tried in turn: with the
wider turns first, and, if that trajectory is feasible, used a wider turn and fails its
closed-loop check, the tightest only (after the margin's rebuild, :func:`build_trajectory`,
when the failure was a wheel step; wider turns halve the curvature change, but on the
quarry KPIECE1's path one of them made a reverse climb the tracker, 4° behind the plan's
heading on a bench edge, stalled on)."""
SMOOTHING_LENGTHS_M = (6.0, 3.0, 1.5, 0.75)
"""The lengths over which a piece's curvature is averaged (m, :func:`.smooth_piece`), tried
in turn: a marginal climb's switchbacks keep their speed only when smoothed lightly."""


def build_trajectory(problem: TerrainProblem, x: np.ndarray, y: np.ndarray, yaw: np.ndarray,
                     v: np.ndarray, steer: np.ndarray | None = None, *, smooth: bool = True,
                     check: bool = True, shortcut: bool = True,
                     spacing_m: float = SAMPLE_SPACING_M) -> Trajectory:
    """The trajectory along a re-simulated path ``(x, y, ψ, v)`` of ``problem`` (``steer``:
    the steering per sample, which gives the unsmoothed path its exact curvature): smoothed
    (unless ``smooth`` is False), profiled, and tracked closed loop (unless ``check`` is
    False). Unless ``shortcut`` or ``smooth`` is False, stretches between cusps are first
    replaced by Reeds–Shepp curves where that drops direction changes and drives no slower
    (:mod:`.shortcut`), then detours within each piece by one-way curves where that drives
    no slower (:mod:`.detours`; ``stats["detours_removed"]``). Each piece is smoothed over
    the first of :data:`SMOOTHING_LENGTHS_M` that drives no more than :data:`SLOWER_SHARE`
    slower than the search's geometry (see :func:`_best_smoothed`); a piece whose smoothing
    fails its checks or its profile, or is slower at every length, keeps the search's
    geometry, with the reasons in its ``fallback_reason``. Three fallbacks follow a failed
    closed-loop check: within each build, a drive that stalls is driven again with every arc
    planned at the whole grip (:func:`_tracked`); then, when the first build is feasible and
    fails, in this order until one passes: if its drive met the wheel step limit, the same
    build with the lines it puts in keeping the tracker's margin to that limit
    (:mod:`.margin`; ``stats["step_share"]``); if its cusp shortcuts used a wider turn, a
    build with the tightest ones only (:data:`SHORTCUT_RADIUS_LADDER`, no margin; the
    detours keep the widest radius either way); and after a wheel step, the tightest turns
    with the margin. The first trajectory that passes is returned, else the first built;
    ``stats["attempts"]`` counts the builds (four at most), and the time stats are their
    sums."""
    terrain, vehicle = problem.terrain, problem.vehicle
    t0 = time.perf_counter()
    searched = split_pieces(x, y, yaw, v, spacing_m, steer, vehicle.wheelbase_m,
                            vehicle.rear_to_cg_m)
    split_time_s = time.perf_counter() - t0
    cache = _ProfileCache(terrain, vehicle)
    ladder = SHORTCUT_RADIUS_LADDER if smooth and shortcut else (None,)
    first = _from_pieces(searched, problem, smooth, check, ladder[0], cache, spacing_m)
    built = [first]
    if check and first.feasible and not first.passed:
        retries: list[tuple[tuple[float, ...] | None, float | None]] = []
        step = smooth and first.tracking.simulator_status == STEP
        if step:
            retries.append((ladder[0], STEP_SHARE))  # the same, the lines put in with room
        wider_used = ladder[0] is not None and any(
            f != ladder[-1][-1] for f in first.stats["shortcut_radius_factors"])
        if len(ladder) > 1 and wider_used:
            retries.append((ladder[-1], None))  # the tightest turns only
            if step:
                retries.append((ladder[-1], STEP_SHARE))  # and both
        for factors, step_share in retries:
            built.append(_from_pieces(searched, problem, smooth, check, factors, cache,
                                      spacing_m, step_share))
            if built[-1].passed:
                break
    out = next((t for t in built if t.passed), built[0])
    out.stats["attempts"] = len(built)
    out.stats["smoothing_time_s"] = split_time_s + sum(t.stats["smoothing_time_s"]
                                                       for t in built)
    out.stats["tracking_time_s"] = sum(t.stats["tracking_time_s"] for t in built)
    return out


class _ProfileCache:
    """Each unsmoothed piece's :func:`_profiled` result, computed once per build: the
    shortcut times the pieces it keeps, and the smoothing starts from the same profiles.
    The piece is kept with its result, so its ``id`` cannot be reused while it is cached."""

    def __init__(self, terrain: TerrainMap, vehicle: VehicleParams) -> None:
        self.terrain, self.vehicle = terrain, vehicle
        self._cached: dict[tuple[int, bool],
                           tuple[Piece, SpeedProfile, tuple[TrajectoryPiece, str, int]]] = {}

    def get(self, piece: Piece, last: bool) -> tuple[TrajectoryPiece, str, int]:
        return self._entry(piece, last)[2]

    def speed_profile(self, piece: Piece, last: bool) -> SpeedProfile:
        """The piece's profile from rest (to rest unless ``last``)."""
        return self._entry(piece, last)[1]

    def _entry(self, piece: Piece, last: bool
               ) -> tuple[Piece, SpeedProfile, tuple[TrajectoryPiece, str, int]]:
        key = (id(piece), last)
        if key not in self._cached:
            prof = piece_profile(piece, self.terrain, self.vehicle, 0.0,
                                 None if last else 0.0)
            self._cached[key] = (piece, prof, _profiled(piece, self.terrain, self.vehicle,
                                                        False, "", last, prof=prof))
        return self._cached[key]

    def keep_only(self, *piece_lists: list[Piece]) -> None:
        """Forget every piece but those of ``piece_lists`` (the shortcut's rejected
        candidates)."""
        keep = {id(pc) for pieces in piece_lists for pc in pieces}
        self._cached = {k: v for k, v in self._cached.items() if k[0] in keep}


def _from_pieces(searched: list[Piece], problem: TerrainProblem, smooth: bool, check: bool,
                 radius_factors: tuple[float, ...] | None, cache: _ProfileCache,
                 spacing_m: float, step_share: float | None = None) -> Trajectory:
    """The trajectory of the search's pieces: their cusps shortcut at ``radius_factors``
    (None: not), smoothed (unless ``smooth`` is False), profiled and tracked (unless
    ``check`` is False); the lines put in keep ``step_share`` of the wheel step limit
    (:mod:`.margin`; None: no margin)."""
    terrain, vehicle = problem.terrain, problem.vehicle
    t0 = time.perf_counter()
    raw, cusps_removed, detours_removed, factors_used = searched, 0, 0, []
    if radius_factors is not None:
        def drive_time_s(pc: Piece, last: bool) -> float:
            return _time_s(cache.get(pc, last))

        raw, cusps_removed, factors_used = shortcut_cusps(
            searched, terrain, vehicle, drive_time_s, spacing_m, radius_factors, step_share)
        cache.keep_only(searched, raw)
        # At the widest radius only, whatever the cusp shortcuts' ladder: a tight arc put
        # in for a planner's gentle wander bends more than the smoother leaves of the
        # wander (EST's 143 N·m hill path: a dκ/ds drop of 4.1x with the 1.25 curves, 5.5x
        # without them).
        raw, detours_removed = shortcut_detours(
            raw, terrain, vehicle, spacing_m, RADIUS_FACTORS[:1], cache.speed_profile,
            step_share)
        cache.keep_only(searched, raw)
    plist: list[TrajectoryPiece] = []
    problems: list[str] = []  # why a piece's profile is infeasible
    fallbacks = 0
    for k, piece in enumerate(raw):
        last = k == len(raw) - 1
        raw_out, raw_problem, _ = cache.get(piece, last)
        piece_out, problem_text = None, ""
        if smooth:
            piece_out, why = _best_smoothed(piece, terrain, vehicle, last, raw_out,
                                            raw_problem, step_share)
            fallbacks += piece_out is None
        else:
            why = "smoothing off"
        if piece_out is None:
            # A copy: the cached profile is shared between attempts.
            raw_out = dataclasses.replace(raw_out, fallback_reason=why)
            piece_out, problem_text = raw_out, raw_problem
        plist.append(piece_out)
        if problem_text:
            problems.append(f"piece {k}: {problem_text}")
    t_smooth = time.perf_counter()
    traj = _assemble(plist, terrain, not problems and bool(plist),
                     "; ".join(problems) if plist else "the path has no motion")
    if check and plist:
        traj = _tracked(traj, plist, problem)
    t_end = time.perf_counter()
    # Both from the points by the same estimator (a piece kept unsmoothed profiles with the
    # search's exact steering, whose steps would not compare with the estimate).
    traj.stats = {
        "pieces": len(plist), "cusps_removed": cusps_removed,
        "detours_removed": detours_removed,
        "shortcut_radius_factors": factors_used, "step_share": step_share,
        "smoothing_fallbacks": fallbacks,
        "smoothing_time_s": t_smooth - t0, "tracking_time_s": t_end - t_smooth,
        "mean_abs_dkappa_ds_raw": _mean_abs_dkds([curvatures(pc.xy) for pc in searched],
                                                 spacing_m),
        "mean_abs_dkappa_ds": _mean_abs_dkds([curvatures(pc.xy) for pc in plist], spacing_m),
    }
    return traj


def _tracked(traj: Trajectory, plist: list[TrajectoryPiece], problem: TerrainProblem) -> Trajectory:
    """``traj`` driven closed loop. When the drive stalls, with arcs planned at
    :data:`.speed_profile.PLANNED_GRIP_SHARE` of the slope's grip, the pieces are planned
    again at the whole grip (the geometry kept) and driven again, and that trajectory is
    reported if it reaches the goal: the margin the tracker is left on rolled turns can cost
    a marginal climb its momentum (the 43 N·m hill's saved path stalled so at t = 275 s on
    a full-lock reverse climb rolled 22°, until the profile took the pieces' own end
    headings; planning only the stalled piece at the whole grip did not help, the pieces
    before it decide how the climb is entered)."""
    terrain, vehicle = problem.terrain, problem.vehicle
    traj.tracking = track(plist, problem)
    rep = traj.tracking
    if rep.reached_goal or rep.simulator_status != STALL or \
            all(pc.grip_share >= 1.0 for pc in plist):
        return traj
    whole = []
    for k, pc in enumerate(plist):
        geometry = Piece(pc.xy, pc.direction, float(pc.yaw_rad[0]), float(pc.yaw_rad[-1]),
                         pc.kappa_per_m)
        out, problem_text, _ = _profiled(geometry, terrain, vehicle, pc.smoothed,
                                         pc.fallback_reason, k == len(plist) - 1, 1.0)
        if problem_text:
            return traj
        out.smoothing_length_m = pc.smoothing_length_m
        whole.append(out)
    retimed = _assemble(whole, terrain, traj.feasible, traj.reason)
    retimed.tracking = track(whole, problem)
    return retimed if retimed.tracking.reached_goal else traj


def _best_smoothed(piece: Piece, terrain: TerrainMap, vehicle: VehicleParams, last: bool,
                   raw_out: TrajectoryPiece, raw_problem: str, step_share: float | None = None
                   ) -> tuple[TrajectoryPiece | None, str]:
    """The piece smoothed over the first of :data:`SMOOTHING_LENGTHS_M` that drives no more
    than :data:`SLOWER_SHARE` slower than the search's geometry ``raw_out`` (any length when
    that geometry's own profile is infeasible, ``raw_problem``), or None and why not.

    A shorter length is tried only when the longer one drove too slowly, not when it failed
    its checks or its profile: such a piece (a switchback at full lock on a marginal climb)
    smoothed over 0.75 m passed its profile on the 43 N·m hill, but at the steering's limit
    it left the tracker nothing to correct with, and the drive stalled on it."""
    if len(piece.xy) < MIN_SMOOTHING_POINTS:
        return None, "too short to smooth"
    reasons = []
    for length_m in SMOOTHING_LENGTHS_M:
        out, why = _smoothed_and_profiled(piece, terrain, vehicle, last, length_m,
                                          step_share=step_share)
        if out is None:
            reasons.append(f"over {length_m:g} m, {why}")
            break
        if raw_problem or out.time_s[-1] <= raw_out.time_s[-1] * (1.0 + SLOWER_SHARE):
            return out, ""
        # Travel time is the plan's cost: a smoother line that drives slower (a climb
        # straightened) is not a better trajectory.
        reasons.append(f"over {length_m:g} m it takes {out.time_s[-1]:.1f} s against the "
                       f"search's {raw_out.time_s[-1]:.1f} s")
    return None, "; ".join(reasons)


def _smoothed_and_profiled(piece: Piece, terrain: TerrainMap, vehicle: VehicleParams, last: bool,
                           smoothing_length_m: float, rounds: int = 8, hold_m: float = 4.0,
                           step_share: float | None = None
                           ) -> tuple[TrajectoryPiece | None, str]:
    """The piece smoothed over ``smoothing_length_m`` (:func:`.smooth_piece`, which may
    shorten it) with a feasible speed profile, or None and why not. Where the smoothed
    geometry's profile fails (a climb the new line makes steeper, a side force), the
    stretch within ``hold_m`` of the failure keeps the search's path and the piece is
    smoothed again (up to ``rounds`` times), the stretch doubling each round. Points that
    fail the envelope's geometry checks (:func:`.envelope_faults`) are held so, ``hold_m``
    round each and all at once, before the profile is run."""
    s0 = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(piece.xy, axis=0).T))])
    hold = np.zeros(len(piece.xy), bool)
    reach = hold_m
    why = ""
    for _ in range(rounds + 1):
        result = smooth_piece(piece, terrain, vehicle, smoothing_length_m, hold=hold,
                              step_share=step_share)
        if not result.smoothed:
            return None, result.reason if not why else f"{why}; then {result.reason}"
        # The envelope's geometry (a wheel step, a tilt) first, all at once and without
        # a profile: the profile finds one such point per run (three in turn on the two
        # pits' path, a whole smoothing and profile each).
        faults = envelope_faults(result.piece, terrain, vehicle)
        faults = faults[~hold[faults]]  # held points are the search's own geometry
        if len(faults):
            k = int(faults[0])
            why = (f"the smoothed piece's envelope (tilt or a wheel step) at "
                   f"({result.piece.xy[k, 0]:.1f}, {result.piece.xy[k, 1]:.1f})")
            for k in faults:
                hold |= np.abs(s0 - s0[k]) <= hold_m
            continue
        out, problem_text, failed_at = _profiled(result.piece, terrain, vehicle, True, "",
                                                 last)
        if not problem_text:
            # The length the accepted λ = (length / spacing)⁴ stands for.
            spacing_m = piece.length_m / (len(piece.xy) - 1)
            out.smoothing_length_m = spacing_m * result.smoothing_weight ** 0.25
            return out, why
        why = f"the smoothed piece's speed profile: {problem_text}"
        k = min(max(failed_at, 0), len(s0) - 1)
        hold |= np.abs(s0 - s0[k]) <= reach
        # Failures along a climb at the stall limit come one after the other (the search's
        # path zig-zags to keep its slope, which smoothing straightens): the stretch held
        # doubles each round, so a long climb keeps its searched line in a few rounds.
        reach *= 2.0
    return None, why


def _profiled(piece: Piece, terrain: TerrainMap, vehicle: VehicleParams, smoothed: bool, why: str,
              last: bool, grip_share: float = PLANNED_GRIP_SHARE,
              prof: SpeedProfile | None = None) -> tuple[TrajectoryPiece, str, int]:
    """The piece with its speed profile (at rest at its start, and at its end unless it is
    the last; ``prof`` when it is already computed), "" or why that profile is infeasible,
    and the point where it failed (-1)."""
    xy = piece.xy
    kappa, yaw = piece_curvatures(piece), piece_headings(piece)  # as piece_profile's
    if prof is None:
        prof = piece_profile(piece, terrain, vehicle, 0.0, None if last else 0.0, grip_share)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    tp = TrajectoryPiece(xy, s, piece.direction, kappa, yaw,
                         prof.speed_m_s, prof.accel_m_s2, prof.time_s, prof.tan_pitch,
                         prof.cap_m_s, prof.limited_by, smoothed, why, grip_share)
    return tp, ("" if prof.feasible else prof.reason), prof.failed_at


def drive_time_s(piece: Piece, terrain: TerrainMap, vehicle: VehicleParams, last: bool) -> float:
    """The piece's profiled time (s), ``math.inf`` when its profile is infeasible."""
    return _time_s(_profiled(piece, terrain, vehicle, False, "", last))


def _time_s(profiled: tuple[TrajectoryPiece, str, int]) -> float:
    """The time (s) of a :func:`_profiled` result, ``math.inf`` when it is infeasible."""
    out, problem_text, _ = profiled
    return math.inf if problem_text else float(out.time_s[-1])


def _assemble(pieces: list[TrajectoryPiece], terrain: TerrainMap, feasible: bool, reason: str
              ) -> Trajectory:
    t_parts, t_offset = [], 0.0
    for pc in pieces:
        t_parts.append(pc.time_s + t_offset)
        t_offset += float(pc.time_s[-1])
    cat = (lambda f: np.concatenate([f(pc) for pc in pieces])) if pieces else \
        (lambda f: np.empty(0))
    xy = cat(lambda pc: pc.xy) if pieces else np.empty((0, 2))
    xs = xy[:, 0] if len(xy) else np.empty(0)
    ys = xy[:, 1] if len(xy) else np.empty(0)
    z = terrain.elevations_at(xs, ys)
    limited = [LIMITS[int(i)] for i in cat(lambda pc: pc.limited_by)]
    return Trajectory(
        t=np.concatenate(t_parts) if t_parts else np.empty(0), x=xs, y=ys, z=z,
        yaw=cat(lambda pc: pc.yaw_rad),
        kappa=cat(lambda pc: pc.kappa_per_m * pc.direction),
        v=cat(lambda pc: pc.speed_m_s * pc.direction),
        a=cat(lambda pc: pc.accel_m_s2 * pc.direction),
        cap_m_s=cat(lambda pc: pc.cap_m_s), limited_by=limited, pieces=pieces, tracking=None,
        feasible=feasible, reason=reason)


def _mean_abs_dkds(kappas: list[np.ndarray], spacing_m: float) -> float:
    diffs = [np.abs(np.diff(k)) / spacing_m for k in kappas if len(k) > 1]
    return float(np.concatenate(diffs).mean()) if diffs else 0.0

