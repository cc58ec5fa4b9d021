"""Analytic expansion (Dolgov et al.'s Hybrid-A*): a Reeds–Shepp shot from a search node to
the goal, driven with the dynamic model and checked against the terrain.

The curve comes from OMPL's ``ob.ReedsSheppStateSpace`` with the vehicle's turning radius at
full steering. The 2.0.1 wheel does not expose a path's segments (``ReedsSheppPathType``
has only its length), so :meth:`ReedsSheppShot.segments` samples the curve with
``interpolate`` every ``sample_m`` metres and reads the segments back: the direction of
travel from each step's displacement against the heading, the turn from its heading change.
Each segment is then one manoeuvre of the search's model: full torque at steering +δ_max
(left), 0 or −δ_max (right), forward or reverse, braking to rest first where the direction
changes. A shot is accepted when every manoeuvre drives (no collision, stall or map edge)
and it ends in the goal region.
"""

from __future__ import annotations

import math

import ompl.base as ob

from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle import dynamics
from ompl_terrain.vehicle.kinematics import curvature_per_m, wrap_angle
from ompl_terrain.vehicle.params import VehicleParams

Manoeuvre = tuple[int, int, float]
"""``(direction ±1, turn −1 / 0 / +1, arc length m)`` of one Reeds–Shepp segment."""


class ReedsSheppShot:
    """Reeds–Shepp curves of the vehicle's minimum turning radius over the map's extent."""

    def __init__(self, terrain: TerrainMap, vehicle: VehicleParams,
                 sample_m: float = 0.1) -> None:
        self.vehicle = vehicle
        self.radius_m = 1.0 / abs(curvature_per_m(vehicle.wheelbase_m, vehicle.rear_to_cg_m,
                                                  vehicle.max_steering_rad))
        self.sample_m = float(sample_m)
        self.space = ob.ReedsSheppStateSpace(self.radius_m)
        rows, cols = terrain.shape
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0, 0.0)
        bounds.setLow(1, 0.0)
        bounds.setHigh(0, cols * terrain.resolution_m)
        bounds.setHigh(1, rows * terrain.resolution_m)
        self.space.setBounds(bounds)
        self._from, self._to, self._at = (self.space.allocState() for _ in range(3))

    def segments(self, start: tuple[float, float, float], goal: tuple[float, float, float]
                 ) -> list[Manoeuvre]:
        """The shortest Reeds–Shepp curve from ``start`` to ``goal`` (x, y m; ψ rad) as
        manoeuvres, read back from samples of the curve (see the module docstring). Samples
        every ``sample_m``; the two sample steps around each change of segment are sampled
        again 20 times finer, because a boundary misplaced by 0.1 m turns the heading by
        0.05 rad, which a long straight after it turns into a metre off the goal."""
        for state, (x, y, yaw) in ((self._from, start), (self._to, goal)):
            state.setX(float(x))
            state.setY(float(y))
            state.setYaw(float(yaw))
        total = self.space.distance(self._from, self._to)
        n = max(2, math.ceil(total / self.sample_m))
        coarse = self._labels(start, [k / n for k in range(1, n + 1)], total / n)
        # Refine around each change of label, and any step whose heading change is not a
        # whole turn: it holds a piece of another segment (a tiny one hides that way).
        near_change = {k for k in range(1, n) if coarse[k][0] != coarse[k - 1][0]}
        near_change |= {k - 1 for k in near_change}
        near_change |= {k for k in range(n) if coarse[k][2] > 0.05}
        pieces: list[tuple[tuple[int, int], float]] = []
        for k in range(n):
            if k not in near_change:
                pieces.append(coarse[k][:2])
                continue
            t0 = k / n
            fine = [t0 + (i + 1) / (20 * n) for i in range(20)]
            pieces.extend(label[:2] for label in self._labels(
                self._pose_at(t0) if k else start, fine, total / (20 * n)))
        out: list[list] = []
        for (direction, turn), length in pieces:
            if out and out[-1][0] == direction and out[-1][1] == turn:
                out[-1][2] += length
            else:
                out.append([direction, turn, length])
        return [(int(d), int(t), float(s)) for d, t, s in out]

    def _pose_at(self, t: float) -> tuple[float, float, float]:
        self.space.interpolate(self._from, self._to, t, self._at)
        return self._at.getX(), self._at.getY(), self._at.getYaw()

    def _labels(self, pose: tuple[float, float, float], ts: list[float], step: float
                ) -> list[tuple[tuple[int, int], float, float]]:
        """``((direction, turn), step, misfit)`` of each step from ``pose`` through the
        curve's points at fractions ``ts``: the direction from the displacement against the
        heading, the turn from the heading change (κ·s = Δψ at curvature ±1/r or 0), and how
        far that change is from a whole turn (0 for a step within one segment)."""
        out = []
        px, py, pyaw = pose
        for t in ts:
            x, y, yaw = self._pose_at(t)
            ahead = (x - px) * math.cos(pyaw) + (y - py) * math.sin(pyaw)
            direction = 1 if ahead >= 0.0 else -1
            turns = wrap_angle(yaw - pyaw) * self.radius_m / (direction * step)
            turn = max(-1, min(1, round(turns)))
            out.append(((direction, turn), step, abs(turns - turn)))
            px, py, pyaw = x, y, yaw
        return out


def drive_shot(shot: ReedsSheppShot, terrain: TerrainMap,
               state: tuple[float, float, float, float, int, float],
               goal: tuple[float, float, float], mode: int, substep_m: float,
               min_speed_m_s: float, piece_m: float, max_curves: int = 8
               ) -> list[tuple[str, float, int, float, float, tuple]] | None:
    """Drive the Reeds–Shepp curve from ``state = (x, y, ψ, speed ≥ 0, direction, steering
    rad)`` to the pose ``goal`` with the search's dynamics ``mode``, each segment in equal
    pieces of at most ``piece_m`` (the search's primitive length: the paper's model takes one
    slope per piece, which over a 30 m segment would be no model of the terrain at all).

    Braking to rest before a change of direction carries the vehicle past the curve's cusp
    (the curve turns on the spot there), and braking to a sharper arc's side-force cap carries
    it past the segment's end, so after each the curve is computed again from where the
    vehicle stands, at most ``max_curves`` times in all. Returns ``[(kind,
    steering_rad, direction, arc_m, duration_s, end_state)]`` (kind ``"stop"``, ``"brake"``
    (to the speed in the arc_m slot) or ``"drive"``, end_state ``(x, y, ψ, signed v)``), or
    None when a manoeuvre collides, leaves the map or stalls."""
    elev, obst, valid, res = terrain.grids()
    vehicle = shot.vehicle
    p = vehicle.as_array()
    x, y, yaw, v, d, steer = state
    out: list[tuple[str, float, int, float, float, tuple]] = []
    for _ in range(max_curves):
        manoeuvres = shot.segments((x, y, yaw), goal)
        for i, (direction, turn, arc_m) in enumerate(manoeuvres):
            if v > 0.0 and direction != d:
                st, x, y, yaw, t = dynamics.simulate_stop(elev, obst, valid, res, p, x, y,
                                                          yaw, v, d, steer, substep_m)
                if st != dynamics.OK:
                    return None
                out.append(("stop", steer, d, 0.0, t, (x, y, yaw, 0.0)))
                v = 0.0
                if i > 0:
                    break  # past the cusp: a new curve from here
            new_steer = turn * vehicle.max_steering_rad
            cap = dynamics.arc_speed_cap_of(p, direction, new_steer)
            if v > cap:
                # Slow to the next arc's side-force cap along the current one first.
                st, x, y, yaw, t = dynamics.simulate_brake(elev, obst, valid, res, p, x, y,
                                                           yaw, v, d, steer, substep_m, cap)
                if st != dynamics.OK:
                    return None
                out.append(("brake", steer, d, cap, t, (x, y, yaw, cap * d)))
                v = cap
                if i > 0:
                    break  # braking carried it along the last segment: a new curve from here
            steer, d = new_steer, direction
            n_pieces = max(1, math.ceil(arc_m / piece_m - 1e-9))
            for _ in range(n_pieces):
                st, x, y, yaw, v, t, _ = dynamics.simulate_arc(
                    elev, obst, valid, res, p, x, y, yaw, v, d, steer, arc_m / n_pieces,
                    substep_m, mode)
                if st != dynamics.OK or v < min_speed_m_s:
                    return None
                out.append(("drive", steer, d, arc_m / n_pieces, t, (x, y, yaw, v * d)))
        else:
            return out
    return None
