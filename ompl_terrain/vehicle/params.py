"""Vehicle parameters: the source paper's Table 2 4WD car plus what the model needs beyond it."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from ompl_terrain.errors import VehicleParamsError

# Indices into the float64 parameter vector that compiled kernels take (see ``as_array``).
P_MASS = 0
P_WHEELBASE = 1
P_REAR_TO_CG = 2
P_TORQUE = 3
P_WHEEL_RADIUS = 4
P_ROLLING = 5
P_DRAG = 6
P_GRAVITY = 7
P_MAX_STEER = 8
P_VMAX = 9
P_VREV_MAX = 10
P_BRAKE = 11
P_WHEELS = 12
N_PARAMS = 13


@dataclass(frozen=True)
class VehicleParams:
    """A 4WD car with bicycle kinematics and point-mass longitudinal dynamics.

    Defaults are the source paper's Table 2 vehicle; ``max_speed_m_s``,
    ``max_reverse_speed_m_s`` and ``braking_decel_m_s2`` are ours (the paper leaves them open).
    """

    mass_kg: float = 500.0
    """Vehicle mass m (kg)."""
    wheelbase_m: float = 1.5
    """Wheelbase l (m)."""
    rear_to_cg_m: float = 0.75
    """Rear axle to centre of gravity l_r (m), 0 <= l_r <= l."""
    drive_torque_nm: float = 65.0
    """Maximum driving torque M_m per wheel (N·m)."""
    wheel_radius_m: float = 0.2
    """Wheel radius r (m)."""
    rolling_resistance_m: float = 0.02
    """Rolling-resistance lever arm ξ (m): M_f = F_N ξ per wheel."""
    drag_kg_per_m: float = 50.0
    """Quadratic drag coefficient b (kg/m): F_b = b v²."""
    gravity_m_s2: float = 9.81
    """Gravitational acceleration g (m/s²)."""
    max_steering_deg: float = 40.0
    """Maximum front-wheel steering angle δ_max (deg), in (0, 90)."""
    max_speed_m_s: float = 5.0
    """Forward speed cap v_max (m/s): the vehicle brakes to hold it; heuristics divide by it.
    Above the default vehicle's flat-ground terminal speed (4.02 m/s), so it binds downhill."""
    max_reverse_speed_m_s: float = 5.0
    """Reverse speed cap (m/s); the same as forward by default (the paper treats both alike)."""
    braking_decel_m_s2: float = 3.0
    """Deceleration (m/s²) used when the vehicle must stop (direction change, goal stop)."""
    n_driven_wheels: int = 4
    """Driven wheels (4 for the paper's 4WD car); the drive force is n · M_m / r."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) \
                    or not math.isfinite(value):
                raise VehicleParamsError(f"vehicle.{f.name} must be a finite number, got {value!r}")
        positive = ("mass_kg", "wheelbase_m", "wheel_radius_m", "gravity_m_s2",
                    "max_speed_m_s", "max_reverse_speed_m_s", "braking_decel_m_s2")
        for name in positive:
            if getattr(self, name) <= 0:
                raise VehicleParamsError(f"vehicle.{name} must be > 0, got {getattr(self, name)}")
        for name in ("drive_torque_nm", "rolling_resistance_m", "drag_kg_per_m"):
            if getattr(self, name) < 0:
                raise VehicleParamsError(f"vehicle.{name} must be >= 0, got {getattr(self, name)}")
        if self.drag_kg_per_m <= 0:
            raise VehicleParamsError(
                f"vehicle.drag_kg_per_m must be > 0 (the closed-form model needs drag), "
                f"got {self.drag_kg_per_m}")
        if not 0 <= self.rear_to_cg_m <= self.wheelbase_m:
            raise VehicleParamsError(
                f"vehicle.rear_to_cg_m must be in [0, wheelbase_m={self.wheelbase_m}], "
                f"got {self.rear_to_cg_m}")
        if not 0 < self.max_steering_deg < 90:
            raise VehicleParamsError(
                f"vehicle.max_steering_deg must be in (0, 90), got {self.max_steering_deg}")
        if int(self.n_driven_wheels) != self.n_driven_wheels or not 1 <= self.n_driven_wheels <= 4:
            raise VehicleParamsError(
                f"vehicle.n_driven_wheels must be 1, 2, 3 or 4, got {self.n_driven_wheels}")

    # --- derived quantities ---------------------------------------------------------------
    @property
    def max_steering_rad(self) -> float:
        """δ_max in radians."""
        return math.radians(self.max_steering_deg)

    @property
    def drive_force_n(self) -> float:
        """Total drive force at full torque, n · M_m / r (N)."""
        return self.n_driven_wheels * self.drive_torque_nm / self.wheel_radius_m

    def rolling_force_n(self, slope_rad: float = 0.0) -> float:
        """Total rolling resistance 4 M_f / r = m g cos θ ξ / r (N) on a slope (rad).

        Rolling resistance acts on all four wheels whatever the drive layout.
        """
        return self.mass_kg * self.gravity_m_s2 * math.cos(slope_rad) * \
            self.rolling_resistance_m / self.wheel_radius_m

    def net_force_n(self, slope_rad: float) -> float:
        """A = drive − rolling − gravity (N) along the direction of travel at full torque."""
        return self.drive_force_n - self.rolling_force_n(slope_rad) - \
            self.mass_kg * self.gravity_m_s2 * math.sin(slope_rad)

    def terminal_speed_m_s(self, slope_rad: float = 0.0) -> float:
        """Steady-state speed sqrt(A/b) at full torque on a slope (m/s); 0 when A <= 0."""
        a = self.net_force_n(slope_rad)
        return math.sqrt(a / self.drag_kg_per_m) if a > 0 else 0.0

    def max_climbable_slope_rad(self) -> float:
        """Steepest slope (rad) the vehicle can climb at steady state: A(θ) = 0.

        Solves drive = m g (sin θ + (ξ/r) cos θ) in closed form.
        """
        mg = self.mass_kg * self.gravity_m_s2
        c = self.rolling_resistance_m / self.wheel_radius_m
        ratio = self.drive_force_n / (mg * math.hypot(1.0, c))
        if ratio >= 1.0:
            return math.pi / 2
        return math.asin(ratio) - math.atan(c)

    def turning_radius_m(self, steering_rad: float) -> float:
        """Radius r_N (m) of the centre of gravity's circle at steering δ (paper eqs. 2-3)."""
        if steering_rad == 0.0:
            return math.inf
        r_b = self.wheelbase_m / math.tan(abs(steering_rad))
        return math.hypot(self.rear_to_cg_m, r_b)

    @property
    def min_turning_radius_m(self) -> float:
        """r_N at full steering (m), e.g. for Reeds-Shepp curves."""
        return self.turning_radius_m(self.max_steering_rad)

    def replace(self, **changes: float) -> VehicleParams:
        """A copy with some fields changed (validated); unknown names raise."""
        known = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise VehicleParamsError(
                f"unknown vehicle parameter(s) {unknown}; allowed: {sorted(known)}")
        values = asdict(self)
        values.update(changes)
        return VehicleParams(**values)

    def as_array(self) -> np.ndarray:
        """The float64 vector compiled kernels take; indices are the ``P_*`` constants."""
        p = np.empty(N_PARAMS, dtype=np.float64)
        p[P_MASS] = self.mass_kg
        p[P_WHEELBASE] = self.wheelbase_m
        p[P_REAR_TO_CG] = self.rear_to_cg_m
        p[P_TORQUE] = self.drive_torque_nm
        p[P_WHEEL_RADIUS] = self.wheel_radius_m
        p[P_ROLLING] = self.rolling_resistance_m
        p[P_DRAG] = self.drag_kg_per_m
        p[P_GRAVITY] = self.gravity_m_s2
        p[P_MAX_STEER] = self.max_steering_rad
        p[P_VMAX] = self.max_speed_m_s
        p[P_VREV_MAX] = self.max_reverse_speed_m_s
        p[P_BRAKE] = self.braking_decel_m_s2
        p[P_WHEELS] = float(self.n_driven_wheels)
        return p
