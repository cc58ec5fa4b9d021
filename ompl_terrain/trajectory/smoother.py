"""Smoothing a piece of path: a clearance-weighted Whittaker smoother, checked, with fallback.

Each piece (one direction of travel, :mod:`ompl_terrain.trajectory.geometry`) is smoothed as
the constrained least-squares problem

    min_p  Σ_i w_i |p_i − p0_i|²  +  λ Σ_i |p_{i−1} − 2 p_i + p_{i+1}|²

over its points ``p`` (a discrete curvature-change and length penalty against fidelity to
the search's path ``p0``), with the first two and last two points held fixed, so the ends,
and the headings there, stay where the search put them (cusps stay cusps). This is the
Whittaker–Henderson smoother (Whittaker 1923; Eilers, "A perfect smoother", Anal. Chem. 75,
2003) with per-point weights; the weights rise near obstacles, which plays the role of the
obstacle term of Dolgov, Thrun, Montemerlo and Diebel's Hybrid-A* smoother ("Path planning
for autonomous vehicles in unknown semi-structured environments", IJRR 29(5), 2010): where
the clearance left beyond the body is small, the path is held close to the one the search
checked. The normal equations are one sparse banded system (scipy's ``spsolve``).

A smoothed piece is accepted only if every point's curvature is within the steering's
limit and the body fits at every point (the simulator's own exact footprint check). If not,
λ is divided by 4, twice; then the piece falls back to the search's path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.trajectory.geometry import Piece, curvatures, headings, max_curvature_per_m
from ompl_terrain.vehicle import footprint
from ompl_terrain.vehicle.params import VehicleParams

_FIXED_WEIGHT = 1e9
_CURVATURE_SLACK = 1.02  # finite differences of a circle of the limit radius read up to ~1 % high


@dataclass
class SmoothedPiece:
    """A piece after smoothing: its points, and how they were obtained."""

    piece: Piece
    smoothed: bool
    """False when every smoothing failed its checks and the search's path is kept."""
    smoothing_weight: float
    """The λ accepted (0 for the fallback)."""
    reason: str
    """Why the last rejected attempt failed ("" when the first was accepted)."""


def smooth_piece(piece: Piece, terrain: TerrainMap, vehicle: VehicleParams,
                 smoothing_length_m: float = 3.0, attempts: int = 3) -> SmoothedPiece:
    """Smooth ``piece`` (see the module doc). ``smoothing_length_m`` sets λ: about the length
    over which the path's curvature is averaged (λ = (length / spacing)⁴)."""
    xy0 = piece.xy
    n = len(xy0)
    if n < 6:
        return SmoothedPiece(piece, False, 0.0, "too short to smooth")
    spacing = piece.length_m / (n - 1)
    lam = (smoothing_length_m / max(spacing, 1e-6)) ** 4
    weights = _clearance_weights(xy0, terrain, vehicle)
    weights[[0, 1, -2, -1]] = _FIXED_WEIGHT
    d2 = sp.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(n - 2, n))
    penalty = (d2.T @ d2).tocsc()
    w = sp.diags(weights)
    reason = ""
    for _ in range(attempts):
        a = (w + lam * penalty).tocsc()
        xy = np.column_stack([spsolve(a, weights * xy0[:, 0]), spsolve(a, weights * xy0[:, 1])])
        xy[[0, 1, -2, -1]] = xy0[[0, 1, -2, -1]]
        candidate = Piece(xy, piece.direction, piece.yaw_start_rad, piece.yaw_end_rad, None)
        reason = check_piece(candidate, terrain, vehicle)
        if not reason:
            return SmoothedPiece(candidate, True, lam, "")
        lam /= 4.0
    return SmoothedPiece(piece, False, 0.0, reason)


def check_piece(piece: Piece, terrain: TerrainMap, vehicle: VehicleParams) -> str:
    """"" when the piece is drivable geometrically: curvature within the steering's limit
    and the body clear at every point; else why not."""
    kappa_max = max_curvature_per_m(vehicle.wheelbase_m, vehicle.rear_to_cg_m,
                                    vehicle.max_steering_rad)
    kappa = curvatures(piece.xy)
    worst = float(np.max(np.abs(kappa))) if len(kappa) else 0.0
    if worst > kappa_max * _CURVATURE_SLACK:
        return f"curvature {worst:.3f} 1/m beyond the steering's {kappa_max:.3f} 1/m"
    elevation, obstacle, valid, res = terrain.grids()
    p = vehicle.as_array()
    yaw = headings(piece.xy, piece.direction)
    for (x, y), psi in zip(piece.xy, yaw, strict=True):
        status = footprint.pose_status(obstacle, valid, res, p, float(x), float(y), float(psi))
        if status != 0:
            return f"the body meets an obstacle, invalid cell or the map edge at ({x:.1f}, {y:.1f})"
    return ""


def _clearance_weights(xy: np.ndarray, terrain: TerrainMap, vehicle: VehicleParams
                       ) -> np.ndarray:
    """Fidelity weight per point: 1 in the open, rising as (1 m / margin)² where the
    clearance beyond the body's half width (``margin``) shrinks below a metre."""
    clearance = terrain.clearance_m()
    rows, cols = clearance.shape
    res = terrain.resolution_m
    i = np.clip((xy[:, 1] / res).astype(int), 0, rows - 1)
    j = np.clip((xy[:, 0] / res).astype(int), 0, cols - 1)
    half_width = 0.5 * vehicle.body_width_m if vehicle.footprint_check else 0.0
    margin = np.maximum(clearance[i, j] - half_width, 0.05)
    return 1.0 + np.where(margin < 1.0, (1.0 / margin) ** 2, 0.0)
