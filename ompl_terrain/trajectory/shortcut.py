"""Removing needless direction changes: Reeds–Shepp shortcuts between a path's cusps.

A sampling planner's path (RRT, KPIECE1, EST) is a chain of random controls. It reverses
every few metres, often for a few centimetres (RRT's quarry path: 115 pieces, 42 shorter than
a metre), and every such cusp is a stop, a gear change and a place where a tracker a few
degrees off its heading puts a wheel over an edge the plan cleared by centimetres. No
smoother removes them: a cusp is a fixed point of the smoothing (:mod:`.smoother`).

This is the standard shortcut step of path post-processing (Geraerts and Overmars, "Creating
high-quality paths for motion planning", IJRR 26(8), 2007; OMPL's
``PathSimplifier::shortcutPath`` in a Reeds–Shepp space) applied to the cusps: from each
cusp, the farthest later cusp (:data:`WINDOW_CUSPS` pieces ahead at most) that the shortest
Reeds–Shepp curve at a turning radius of :data:`RADIUS_FACTORS` times the steering's reaches
with fewer direction changes, the body clear at every point (and, when asked, the tracker's
margin to the wheel step limit kept, :mod:`.margin`) and a speed profile no slower than the
stretch it replaces, replaces that stretch. The paper's kinematics move the centre
of gravity along circles tangent to the heading (:mod:`ompl_terrain.vehicle.kinematics`), so
a Reeds–Shepp curve of radius ``r_N`` is exactly a path of the model. The curve's profile is
the simulator's (via the caller's ``drive_time_s``), and the trajectory's closed-loop check
drives the result like any other piece, so a shortcut is checked with the same dynamics as
the plan.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ompl_terrain.planners import reeds_shepp
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.trajectory.geometry import Piece, max_curvature_per_m
from ompl_terrain.trajectory.margin import piece_step_ratios, room
from ompl_terrain.trajectory.smoother import piece_violations
from ompl_terrain.vehicle.params import VehicleParams

RADIUS_FACTORS = (2.5, 1.25)
"""The shortcut's turning radii over the steering's smallest, tried in turn for each later
cusp: the wider first (half the curvature, so half the curvature change, and faster arcs),
then 1.25, whose arcs still leave the tracker 0.2 of the curvature the steering allows to
correct its line with."""
WINDOW_CUSPS = 12
"""How many pieces ahead a shortcut may reach, so at most 11 cusps in between (bounds the
curves tried per cusp)."""
_MIN_SEGMENT_M = 1e-6


def shortcut_cusps(pieces: list[Piece], terrain: TerrainMap, vehicle: VehicleParams,
                   drive_time_s: Callable[[Piece, bool], float], spacing_m: float,
                   radius_factors: tuple[float, ...] = RADIUS_FACTORS,
                   step_share: float | None = None) -> tuple[list[Piece], int, list[float]]:
    """``pieces`` (one direction of travel each, consecutive ones meeting at cusps) with
    stretches between cusps replaced by Reeds–Shepp curves where that removes direction
    changes (see the module doc), how many cusps were removed, and the radius factors of
    the curves put in (one entry per curve). ``drive_time_s(piece,
    last)`` is the piece's profiled time from rest to rest (to its end speed when ``last``),
    ``math.inf`` when its profile is infeasible. For each later cusp, the curves at
    ``radius_factors`` times the steering's smallest radius are tried in turn.
    ``step_share``: the tracker's margin to the wheel step limit a curve keeps
    (:func:`.margin.room`; None: none)."""
    m = len(pieces)
    if m < 2:
        return list(pieces), 0, []
    r_min = 1.0 / max_curvature_per_m(vehicle.wheelbase_m, vehicle.rear_to_cg_m,
                                      vehicle.max_steering_rad)
    # The cusps' poses: anchor k starts piece k; anchor m ends the path.
    anchors = [(*pc.xy[0], pc.yaw_start_rad) for pc in pieces]
    anchors.append((*pieces[-1].xy[-1], pieces[-1].yaw_end_rad))
    times = [drive_time_s(pc, k == m - 1) for k, pc in enumerate(pieces)]
    worst_steps = [float(piece_step_ratios(pc, terrain, vehicle).max()) for pc in pieces] \
        if step_share is not None else [0.0] * m
    out: list[Piece] = []
    out_times: list[float] = []
    factors_used: list[float] = []
    i = 0
    while i < m:  # out ends at anchor i, a cusp (or the start)
        accepted = None
        for j, factor in ((j, f) for j in range(min(m, i + WINDOW_CUSPS), i + 1, -1)
                          for f in radius_factors):
            candidate = curve_pieces(anchors[i], anchors[j], factor * r_min, spacing_m)
            # Fewer pieces than the stretch's j − i, so at least one cusp fewer.
            if candidate is None or len(candidate) >= j - i:
                continue
            step_room = room(np.array(worst_steps[i:j]), step_share)
            if any(len(piece_violations(pc, terrain, vehicle, step_room=step_room)[0])
                   for pc in candidate):
                continue
            # A curve that leaves or meets the path driving the same way joins the piece
            # there: no stop, so the joined piece is what is timed (and must profile; a
            # run-up that the stop had cut could also end in a stall).
            left = bool(out) and out[-1].direction == candidate[0].direction
            right = j < m and pieces[j].direction == candidate[-1].direction
            joined = [out[-1]] if left else []
            for pc in candidate:
                _append(joined, pc)
            if right:
                _append(joined, pieces[j])
            end = j + 1 if right else j  # the anchor the joined pieces end at
            joined_times = [drive_time_s(pc, end == m and k == len(joined) - 1)
                            for k, pc in enumerate(joined)]
            old_time = (out_times[-1] if left else 0.0) + sum(times[i:end])
            if sum(joined_times) < math.inf and sum(joined_times) <= old_time:
                accepted = (left, joined, joined_times, end)
                factors_used.append(factor)
                break
        if accepted is None:
            out.append(pieces[i])
            out_times.append(times[i])
            i += 1
            continue
        left, joined, joined_times, i = accepted
        if left:
            out.pop()
            out_times.pop()
        out.extend(joined)
        out_times.extend(joined_times)
    # Consecutive pieces meet at cusps (same-direction neighbours are joined), so the
    # pieces removed are the cusps removed.
    return out, m - len(out), factors_used


def curve_pieces(start: tuple[float, float, float], goal: tuple[float, float, float],
                 radius_m: float, spacing_m: float) -> list[Piece] | None:
    """The shortest Reeds–Shepp curve from ``start`` to ``goal`` (x, y m; ψ rad) at
    ``radius_m``, sampled every ``spacing_m`` or less, as pieces of one direction each (with
    their exact curvature), or None when it has no length."""
    n, kinds, lengths, total = reeds_shepp.curve(*map(float, start), *map(float, goal),
                                                 radius_m)
    if total < _MIN_SEGMENT_M:
        return None
    x, y, yaw = map(float, start)
    runs: list[tuple[int, list[np.ndarray], list[np.ndarray], float]] = []
    for k in range(n):
        length = float(lengths[k])
        if abs(length) < _MIN_SEGMENT_M:
            continue
        direction = 1 if length > 0.0 else -1
        kind = int(kinds[k])
        steps = max(1, math.ceil(abs(length) / spacing_m))
        s = np.linspace(0.0, length, steps + 1)[1:]
        if kind == reeds_shepp.STRAIGHT:
            px, py, pyaw = x + s * math.cos(yaw), y + s * math.sin(yaw), np.full(steps, yaw)
        else:
            pyaw = yaw + kind * s / radius_m
            px = x + kind * radius_m * (np.sin(pyaw) - math.sin(yaw))
            py = y - kind * radius_m * (np.cos(pyaw) - math.cos(yaw))
        # The travelled curve's curvature: the yaw's per metre of arc, times the direction.
        kappa = np.full(steps, kind * direction / radius_m)
        if not runs or runs[-1][0] != direction:
            runs.append((direction, [np.array([[x, y]])], [np.array([kappa[0]])], yaw))
        runs[-1][1].append(np.column_stack([px, py]))
        runs[-1][2].append(kappa)
        x, y, yaw = float(px[-1]), float(py[-1]), float(pyaw[-1])
        runs[-1] = (*runs[-1][:3], yaw)
    out = []
    yaw_start = float(start[2])
    for direction, xys, kappas, yaw_end in runs:
        out.append(Piece(np.concatenate(xys), direction, yaw_start, yaw_end,
                         np.concatenate(kappas)))
        yaw_start = yaw_end
    return out


def _append(out: list[Piece], piece: Piece) -> None:
    """Append ``piece``, joined to the last one when both drive the same way (no cusp)."""
    if not out or out[-1].direction != piece.direction:
        out.append(piece)
        return
    last = out[-1]
    kappa = None
    if last.kappa_per_m is not None and piece.kappa_per_m is not None:
        kappa = np.concatenate([last.kappa_per_m, piece.kappa_per_m[1:]])
    out[-1] = Piece(np.concatenate([last.xy, piece.xy[1:]]), last.direction,
                    last.yaw_start_rad, piece.yaw_end_rad, kappa)
