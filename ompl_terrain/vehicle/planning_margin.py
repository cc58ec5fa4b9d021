"""A planning margin: the vehicle a planner plans with, a little tighter than the real one.

RRT, KPIECE1 and EST plan with the simulator's limits exactly, and their random controls put
cusps anywhere, including a centimetre from an obstacle or on a kerb at 0.97 of the wheel
step limit (measured: RRT's 143 N·m hill path comes within 1 mm of an obstacle). A plan
valid to the millimetre is one no tracker can drive: the trajectory's closed-loop check
(:mod:`ompl_terrain.trajectory`) fails there, a degree or a centimetre off the line. Planning
with a margin and checking against the true limits is the usual remedy (Nav2's inflation
layer keeps paths off the lethal cost by a band its controllers use).

:class:`PlanningMargin` makes that vehicle: the body grown by ``clearance_m`` on every side
and the wheel step limit scaled by ``step_share``. The simulator is the same; only its
parameters differ. Paths are re-simulated with the true vehicle as always.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import shapely

from ompl_terrain.errors import VehicleParamsError
from ompl_terrain.vehicle.params import VehicleParams


@dataclass(frozen=True)
class PlanningMargin:
    """How much tighter than the vehicle a planner plans (see the module doc)."""

    clearance_m: float = 0.1
    """The body is grown by this on every side (m, >= 0): the clearance left to a tracker."""
    step_share: float = 0.75
    """The wheel step limit planned with, as a share of ``max_step_m`` (0, 1]."""

    def __post_init__(self) -> None:
        if not (isinstance(self.clearance_m, (int, float)) and math.isfinite(self.clearance_m)
                and self.clearance_m >= 0.0):
            raise VehicleParamsError(f"planning_margin.clearance_m must be a finite number "
                                     f">= 0 (m), got {self.clearance_m!r}")
        if not (isinstance(self.step_share, (int, float)) and 0.0 < self.step_share <= 1.0):
            raise VehicleParamsError(f"planning_margin.step_share must be in (0, 1], got "
                                     f"{self.step_share!r}")

    def tightened(self, vehicle: VehicleParams) -> VehicleParams:
        """``vehicle`` with the body grown by :attr:`clearance_m` on every side (a polygon
        footprint buffered with mitred corners, by shapely) and ``max_step_m`` scaled by
        :attr:`step_share`. (A vehicle checked at its reference point alone,
        ``footprint_check = False``, gets no clearance from it, and one with the step limit
        off no step margin.)"""
        c = float(self.clearance_m)
        changes: dict = {"max_step_m": vehicle.max_step_m * self.step_share}
        if vehicle.footprint_polygon_m:
            grown = shapely.Polygon(vehicle.footprint_polygon_m).buffer(
                c, join_style="mitre", mitre_limit=10.0)
            changes["footprint_polygon_m"] = tuple(
                (float(x), float(y)) for x, y in list(grown.exterior.coords)[:-1])
        else:
            changes.update(body_length_m=vehicle.body_length_m + 2.0 * c,
                           body_width_m=vehicle.body_width_m + 2.0 * c,
                           body_rear_overhang_m=vehicle.body_rear_overhang_m + c)
        return dataclasses.replace(vehicle, **changes)
