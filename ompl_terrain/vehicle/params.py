"""Vehicle parameters: the source paper's Table 2 4WD car plus what the model needs beyond it."""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from ompl_terrain.errors import VehicleParamsError
from ompl_terrain.vehicle.layout import (
    ENV_BRAKING,
    ENV_EXACT_SLOPE,
    ENV_SIDE_FORCE,
    ENV_STEP,
    ENV_TIP_OVER,
    ENV_TRACTION,
    N_PARAMS,
    P_A_LAT_MAX,
    P_BRAKE,
    P_CG_HEIGHT,
    P_DRAG,
    P_ENVELOPE,
    P_FOOT_N,
    P_FOOT_R_IN,
    P_FOOT_R_OUT,
    P_FOOT_XY,
    P_GRAVITY,
    P_MASS,
    P_MAX_STEER,
    P_MAX_STEP,
    P_MU,
    P_REAR_TO_CG,
    P_ROLLING,
    P_SAFETY,
    P_TAN_PITCH_DOWN,
    P_TAN_PITCH_UP,
    P_TAN_ROLL,
    P_TORQUE,
    P_TRACK,
    P_VMAX,
    P_VREV_MAX,
    P_WHEEL_RADIUS,
    P_WHEEL_REACH,
    P_WHEELBASE,
    P_WHEELS,
)

MAX_SPEED_M_S = 60.0
"""Upper bound (m/s, 216 km/h) on the speed caps a VehicleParams accepts."""
MIN_STEERING_DEG = 0.01
"""Least maximum steering angle (deg) accepted: a turning radius of 8.6 km on a 1.5 m
wheelbase; a smaller one is a typo (a denormal one made the radius infinite)."""
PHYSICAL_RANGES = {
    "mass_kg": (1.0, 1.0e6),          # a toy rover to a loaded 400 t mining truck, with room
    "gravity_m_s2": (0.1, 30.0),      # small moons to Jupiter's 24.8
    "wheel_radius_m": (0.01, 5.0),    # a mining truck's tyre is 2 m in radius
    "wheelbase_m": (0.05, 30.0),
}
"""Ranges (inclusive) of the parameters whose products the model divides by: beyond them a
value is a typo, and a denormal one made m·g underflow to zero (found by fuzzing)."""
_INF = math.inf
#: The simple bounds ``(field, low, low is exclusive, high (inclusive), unit of the range)``,
#: checked in this order, so that a zero mass is told "must be > 0" before its physical range.
_BOUNDS: tuple[tuple[str, float, bool, float, str], ...] = (
    ("friction_coeff", 0.0, True, _INF, ""),
    ("track_width_m", 0.0, True, _INF, ""),
    ("max_step_m", 0.0, True, _INF, ""),
    ("cg_height_m", 0.0, False, _INF, ""),
    ("stability_safety_factor", 1.0, False, _INF, ""),
    # Beyond any ground vehicle off road; a typo like 1e6 made re-simulation step millions
    # of substeps per control (a hang with unbounded memory).
    ("max_speed_m_s", 0.0, True, MAX_SPEED_M_S, "m/s"),
    ("max_reverse_speed_m_s", 0.0, True, MAX_SPEED_M_S, "m/s"),
    *((name, 0.0, True, _INF, "") for name in
      ("mass_kg", "wheelbase_m", "wheel_radius_m", "gravity_m_s2", "braking_decel_m_s2")),
    *((name, lo, False, hi, "") for name, (lo, hi) in PHYSICAL_RANGES.items()),
    ("drive_torque_nm", 0.0, False, _INF, ""),
    ("rolling_resistance_m", 0.0, False, _INF, ""),
    ("drag_kg_per_m", 0.0, True, _INF, ""),  # the closed-form model needs drag
    ("body_length_m", 0.0, True, _INF, ""),
    ("body_width_m", 0.0, True, _INF, ""),
    ("body_rear_overhang_m", 0.0, False, _INF, ""),
)


def _bound_text(lo: float, lo_open: bool, hi: float, unit: str = "") -> str:
    """``"> 0"``, ``">= 1"``, ``"in (0, 60] m/s"``-style text of one bound."""
    if hi == _INF:
        return f"{'>' if lo_open else '>='} {lo:g}"
    return f"in {'(' if lo_open else '['}{lo:g}, {hi:g}]" + (f" {unit}" if unit else "")


_LIMIT_FLAGS = (("traction_limit", ENV_TRACTION), ("braking_limit", ENV_BRAKING),
                ("side_force_limit", ENV_SIDE_FORCE), ("tip_over_limit", ENV_TIP_OVER),
                ("step_limit", ENV_STEP), ("exact_substep_slope", ENV_EXACT_SLOPE))

FRICTION_COEFFS = {
    "asphalt, dry": 0.8,
    "gravel": 0.6,
    "dirt, dry": 0.6,
    "grass, dry": 0.45,
    "grass, wet": 0.3,
    "mud": 0.25,
}
"""Typical peak tyre-ground friction coefficients μ (dimensionless). Sources: Wong, *Theory
of Ground Vehicles* (4th ed., 2008), Table 1.4 (asphalt dry 0.8-0.9, gravel 0.6, earth road
dry 0.68, wet 0.55); Gillespie, *Fundamentals of Vehicle Dynamics* (1992), ch. 10; grass and
mud from the ranges of Wong Table 2.6 (sandy loam, clay) and of tractive-performance tests
of small UGVs, e.g. Iagnemma & Dubowsky, *Mobile Robots in Rough Terrain* (2004). The
default, 0.6, is dry dirt or gravel."""


def _polygon_tuple(value: object) -> tuple:
    """``footprint_polygon_m`` as a tuple of ``(x, y)`` float pairs, or a clear error."""
    try:
        pairs = tuple((float(x), float(y)) for x, y in value)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise VehicleParamsError(
            f"vehicle.footprint_polygon_m must be a list of [x, y] pairs (m), got {value!r}"
        ) from None
    if not all(math.isfinite(c) for pair in pairs for c in pair):
        raise VehicleParamsError(f"vehicle.footprint_polygon_m has a non-finite vertex: {pairs}")
    return pairs


@dataclass(frozen=True)
class VehicleParams:
    """A 4WD car with bicycle kinematics and point-mass longitudinal dynamics.

    Defaults are the source paper's Table 2 vehicle; ``max_speed_m_s``,
    ``max_reverse_speed_m_s`` and ``braking_decel_m_s2`` are ours (the paper leaves them open).

    On top of the paper's model an *envelope* of physical limits is on by default: traction
    (friction circle), brakes that must hold the speed cap, a side-force speed cap on arcs,
    static tip-over over the four wheels with load transfer, a wheel step limit and exact
    per-substep slopes. :meth:`paper` switches all of it off. The body defaults (track
    1.2 m, centre of gravity 0.5 m high) are a small 500 kg utility UGV of the paper's 1.5 m
    wheelbase: e.g. Clearpath Warthog (track 1.1 m, 0.53 m tall CG class), Polaris Ranger
    class side-by-sides (track 1.2-1.3 m, CG about 0.5-0.6 m).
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
    max_reverse_speed_m_s: float = 2.0
    """Reverse speed cap (m/s). Slower than forward: a vehicle's sensors and its driver face
    forward, and robot stacks limit reverse the same way (Nav2's MPPI controller defaults to
    0.35 m/s back against 0.5 forward; its Smac planner and PythonRobotics' hybrid A* both
    penalise reverse 2x or more). The paper treats both alike (:meth:`paper`: 5 m/s)."""
    braking_decel_m_s2: float = 3.0
    """The vehicle's deceleration (m/s²) under full brakes: brakes, rolling resistance and
    drag together on level ground, the same downhill (the brakes hold gravity's share),
    gravity on top uphill; the brake force within the grip (:mod:`.brake_law`)."""
    n_driven_wheels: int = 4
    """Driven wheels (4 for the paper's 4WD car); the drive force is n · M_m / r."""

    # --- the envelope: what a real vehicle cannot do (each limit on, each switchable) ----
    friction_coeff: float = 0.6
    """Tyre-ground friction coefficient μ (friction circle: drive, brake and side force
    together at most μN). 0.6 is dry dirt or gravel; see :data:`FRICTION_COEFFS`."""
    track_width_m: float = 1.2
    """Track width t (m), wheel centre to wheel centre across the vehicle."""
    cg_height_m: float = 0.5
    """Height h of the centre of gravity above the ground (m)."""
    stability_safety_factor: float = 1.5
    """Divides the static tip-over angles and the roll-over lateral acceleration (>= 1)."""
    max_step_m: float = 0.2
    """Largest rise or drop (m) of one wheel's contact point over one substep (0.25 m of
    travel): about the wheel radius, the highest kerb a pushed rigid wheel can mount."""
    traction_limit: bool = True
    """Drive and brake forces limited by the friction circle; sliding sideways fails."""
    braking_limit: bool = True
    """Brakes within traction: a speed cap they cannot hold downhill (runaway: the grip, as
    holding asks no deceleration) or a stop they cannot make is infeasible; braking
    decelerates at ``braking_decel_m_s2``."""
    side_force_limit: bool = True
    """Speed on an arc of curvature κ at most sqrt(a_lat,max / κ), a_lat,max the smaller of
    μ g and the roll-over acceleration g (t/2) / h / safety factor."""
    tip_over_limit: bool = True
    """Pitch and roll of the plane through the four wheel contacts below the tip-over angles
    atan(l_r / h) (nose up), atan((l - l_r) / h) (nose down), atan((t/2) / h), each divided
    by the safety factor; and every wheel keeps a positive normal force under load transfer."""
    step_limit: bool = True
    """No wheel rises or drops more than ``max_step_m`` over one substep."""
    exact_substep_slope: bool = True
    """The slope a substep integrates is its exact height change (end elevations of the body),
    not the midpoint gradient, so no bench or stall hides between samples."""

    # --- the body's footprint: what must clear the obstacles (on, switchable) -------------
    footprint_check: bool = True
    """Check the whole body against obstacles, invalid cells and the map edge, swept between
    substeps (:mod:`ompl_terrain.vehicle.footprint`); False checks the reference point (the
    centre of gravity) alone, as the paper does."""
    body_length_m: float = 2.2
    """Body length (m), bumper to bumper: the paper's 1.5 m wheelbase with 0.35 m overhangs,
    the proportions of a small utility UGV (Clearpath Warthog 1.52 x 1.38 m on a shorter
    wheelbase; Polaris Ranger class side-by-sides, 0.4-0.5 m overhangs)."""
    body_width_m: float = 1.4
    """Body width (m): the 1.2 m track plus the tyres' width."""
    body_rear_overhang_m: float = 0.35
    """Rear axle to the rear of the body (m). The body rectangle spans
    ``[-body_rear_overhang_m, body_length_m - body_rear_overhang_m]`` along the vehicle from
    the rear axle, centred across it; the reference point is the centre of gravity,
    ``rear_to_cg_m`` ahead of the rear axle."""
    footprint_polygon_m: tuple = ()
    """A convex polygon ``((x, y), ...)`` (m) that replaces the body rectangle: the vehicle
    frame of the rear axle's centre (ROS base_link of a car), x forward, y left; 3 to
    ``MAX_FOOTPRINT_VERTICES`` vertices, either orientation, containing the centre of
    gravity. Empty: the rectangle above."""

    @classmethod
    def paper(cls, **changes: float) -> VehicleParams:
        """The source paper's model exactly: every envelope limit off and reverse as fast as
        forward (today's results bit for bit), with ``changes`` applied."""
        values: dict = {name: False for name, _ in _LIMIT_FLAGS}
        values["footprint_check"] = False
        values["max_reverse_speed_m_s"] = 5.0
        values.update(changes)
        return cls(**values)

    @property
    def profile(self) -> str:
        """``"paper"`` when every envelope limit and the footprint check are off,
        ``"envelope"`` when all are on, else ``"custom"``."""
        flags = self.envelope_flags
        if flags == 0 and not self.footprint_check:
            return "paper"
        all_on = flags == sum(bit for _, bit in _LIMIT_FLAGS) and self.footprint_check
        return "envelope" if all_on else "custom"

    @property
    def envelope_flags(self) -> int:
        """Bit mask of the envelope limits that are on (``ENV_*``)."""
        return sum(bit for name, bit in _LIMIT_FLAGS if getattr(self, name))

    def __post_init__(self) -> None:
        flags = {name for name, _ in _LIMIT_FLAGS} | {"footprint_check"}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "footprint_polygon_m":
                object.__setattr__(self, f.name, _polygon_tuple(value))
                continue
            if f.name in flags:
                if not isinstance(value, (bool, np.bool_)):
                    raise VehicleParamsError(
                        f"vehicle.{f.name} must be true or false, got {value!r}")
                continue
            if not isinstance(value, (int, float, np.integer, np.floating)) \
                    or isinstance(value, (bool, np.bool_)) or not math.isfinite(value):
                raise VehicleParamsError(f"vehicle.{f.name} must be a finite number, got {value!r}")
        for name, lo, lo_open, hi, unit in _BOUNDS:
            value = getattr(self, name)
            if not ((value > lo if lo_open else value >= lo) and value <= hi):
                raise VehicleParamsError(
                    f"vehicle.{name} must be {_bound_text(lo, lo_open, hi, unit)}, got {value}")
        if not 0 <= self.rear_to_cg_m <= self.wheelbase_m:
            raise VehicleParamsError(
                f"vehicle.rear_to_cg_m must be in [0, wheelbase_m={self.wheelbase_m}], "
                f"got {self.rear_to_cg_m}")
        if not MIN_STEERING_DEG <= self.max_steering_deg < 90:
            # (A denormal angle made the turning radius infinite: found by fuzzing.)
            raise VehicleParamsError(
                f"vehicle.max_steering_deg must be in [{MIN_STEERING_DEG:g}, 90), got "
                f"{self.max_steering_deg}")
        if int(self.n_driven_wheels) != self.n_driven_wheels or not 1 <= self.n_driven_wheels <= 4:
            raise VehicleParamsError(
                f"vehicle.n_driven_wheels must be 1, 2, 3 or 4, got {self.n_driven_wheels}")
        rolling_n = self.mass_kg * self.gravity_m_s2 * self.rolling_resistance_m \
            / self.wheel_radius_m
        if not self.drive_force_n > rolling_n:
            # (A vehicle that cannot leave rest on flat ground plans nothing, and its
            # steepest climbable slope comes out negative.)
            need = rolling_n * self.wheel_radius_m / self.n_driven_wheels
            raise VehicleParamsError(
                f"vehicle.drive_torque_nm = {self.drive_torque_nm} N·m cannot overcome rolling "
                f"resistance on flat ground: it needs more than {need:.3g} N·m per driven "
                f"wheel with mass_kg = {self.mass_kg} and rolling_resistance_m = "
                f"{self.rolling_resistance_m}")
        # The polygon's own checks (convex, contains the centre of gravity) are geometry's.
        # (Imported here, not at the top: the footprint's kernels import numba, which a
        # VehicleParams alone, e.g. for the CLI's checks of a scenario, does not need.)
        from ompl_terrain.vehicle.footprint import body_polygon_m

        body_polygon_m(self)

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
        """A copy with some fields changed (validated); unknown names raise.

        ``profile="paper"`` first switches every envelope limit off and sets the paper's
        reverse cap, ``profile="envelope"`` restores the envelope defaults; the other changes
        then apply on top (so a scenario can say ``profile = "paper"`` and change one key).
        """
        changes = dict(changes)
        profile = changes.pop("profile", None)
        known = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise VehicleParamsError(
                f"unknown vehicle parameter(s) {unknown}; allowed: {sorted(known | {'profile'})}")
        values = asdict(self)
        if profile is not None:
            if profile == "paper":
                values.update({name: False for name, _ in _LIMIT_FLAGS})
                values["footprint_check"] = False
                values["max_reverse_speed_m_s"] = 5.0
            elif profile == "envelope":
                defaults = VehicleParams()
                values.update({name: True for name, _ in _LIMIT_FLAGS})
                values["footprint_check"] = True
                values["max_reverse_speed_m_s"] = defaults.max_reverse_speed_m_s
            else:
                raise VehicleParamsError(
                    f"vehicle.profile must be 'paper' or 'envelope', got {profile!r}")
        values.update(changes)
        return VehicleParams(**values)

    def as_array(self) -> np.ndarray:
        """The float64 vector compiled kernels take; indices are the ``P_*`` constants (a
        fresh copy: callers may fill in a surface table)."""
        return self._kernel_vector.copy()

    @functools.cached_property
    def _kernel_vector(self) -> np.ndarray:
        # Built once per parameter set (the footprint polygon and the envelope's angles take
        # a quarter of a millisecond, and a trajectory asks a dozen times).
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
        flags = self.envelope_flags
        p[P_ENVELOPE] = float(flags)
        p[P_MU] = self.friction_coeff if flags & ENV_TRACTION else math.inf
        p[P_TRACK] = self.track_width_m
        p[P_CG_HEIGHT] = self.cg_height_m
        up, down, roll = self.tip_over_angles_rad()
        s = self.stability_safety_factor
        on = bool(flags & ENV_TIP_OVER)
        p[P_TAN_PITCH_UP] = math.tan(up / s) if on else math.inf
        p[P_TAN_PITCH_DOWN] = math.tan(down / s) if on else math.inf
        p[P_TAN_ROLL] = math.tan(roll / s) if on else math.inf
        p[P_A_LAT_MAX] = self.max_lateral_accel_m_s2() if flags & ENV_SIDE_FORCE else math.inf
        p[P_MAX_STEP] = self.max_step_m if flags & ENV_STEP else math.inf
        p[P_SAFETY] = s
        p[P_WHEEL_REACH] = math.hypot(max(self.wheelbase_m - self.rear_to_cg_m,
                                          self.rear_to_cg_m), 0.5 * self.track_width_m)
        p[P_FOOT_N:] = 0.0  # (the footprint, and no surface layer: P_SURF_N = 0)
        if self.footprint_check:
            from ompl_terrain.vehicle.footprint import body_polygon_m, inscribed_radius_m

            poly = body_polygon_m(self)
            p[P_FOOT_N] = len(poly)
            p[P_FOOT_R_IN] = inscribed_radius_m(poly)
            p[P_FOOT_R_OUT] = float(np.max(np.hypot(poly[:, 0], poly[:, 1])))
            p[P_FOOT_XY:P_FOOT_XY + 2 * len(poly)] = poly.ravel()
        p.setflags(write=False)
        return p

    # --- the envelope's derived limits -------------------------------------------------
    def tip_over_angles_rad(self) -> tuple[float, float, float]:
        """Static tip-over angles (rad), no safety factor: nose up ``atan(l_r / h)`` (the
        front wheels unload), nose down ``atan((l - l_r) / h)``, roll ``atan((t/2) / h)``."""
        h = self.cg_height_m
        if h == 0.0:
            return math.pi / 2, math.pi / 2, math.pi / 2
        return (math.atan2(self.rear_to_cg_m, h),
                math.atan2(self.wheelbase_m - self.rear_to_cg_m, h),
                math.atan2(0.5 * self.track_width_m, h))

    def max_lateral_accel_m_s2(self) -> float:
        """a_lat,max (m/s²): the smaller of the tyres' μ g (when the traction limit is on) and
        the roll-over threshold g (t/2) / h divided by the safety factor."""
        g = self.gravity_m_s2
        traction = self.friction_coeff * g if self.traction_limit else math.inf
        h = self.cg_height_m
        rollover = g * 0.5 * self.track_width_m / h / self.stability_safety_factor \
            if h > 0 else math.inf
        return min(traction, rollover)

    def arc_speed_cap_m_s(self, steering_rad: float, reverse: bool = False) -> float:
        """Speed cap (m/s) on the arc of steering δ: the direction's cap, and with the
        side-force limit on, sqrt(a_lat,max / κ)."""
        cap = self.max_reverse_speed_m_s if reverse else self.max_speed_m_s
        r_n = self.turning_radius_m(steering_rad)
        if self.side_force_limit and math.isfinite(r_n):
            cap = min(cap, math.sqrt(self.max_lateral_accel_m_s2() * r_n))
        return cap
