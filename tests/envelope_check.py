"""An independent check of a path against the vehicle envelope, from the DTM alone.

It shares no code with the simulator: the DTM is interpolated with scipy's
``RegularGridInterpolator`` (bilinear between cell centres), the path is resampled every
0.1 m of travel, the four wheel contacts are placed from the pose, and pitch, roll, wheel
steps, lateral acceleration (from the steering angle by the bicycle model), the friction
demand (longitudinal force from the speed's own rate of change) and the wheel loads are
recomputed in numpy (the slope the centre of gravity climbs from the body's mean wheel
height along the path, the normal force from it and the roll). Used by the tests and by
``tests/benchmarks/bench_envelope.py``.

The longitudinal side (issue 37): from the same rows, the tyre force along the path,
f_x = m dv/dt + rolling + gravity along + drag, on the ground of each point (the map's
surface class, read from the layer's codes and class table: its c_rr and μ). The vehicle's
deceleration between rows must be within ``braking_decel_m_s2`` (the brakes, rolling
resistance and drag together, on level ground; gravity on top uphill; more only where
rolling resistance and drag alone give more); a braking f_x (< 0) within the grip on that
ground (μ times the normal force); a driving one within the drive torque, n T / r, and the
driven wheels' share of the grip: :func:`longitudinal_report`.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import RegularGridInterpolator


def dtm_interpolator(terrain):
    """Bilinear elevation at local (x, y), clamped to the outermost cell centres."""
    z = terrain.elevation_m
    res = terrain.resolution_m
    ys = (np.arange(z.shape[0]) + 0.5) * res
    xs = (np.arange(z.shape[1]) + 0.5) * res
    f = RegularGridInterpolator((ys, xs), z, method="linear")

    def elevation(x, y):
        xc = np.clip(x, xs[0], xs[-1])
        yc = np.clip(y, ys[0], ys[-1])
        return f(np.column_stack([yc, xc]))
    return elevation


def resample(result, step_m: float = 0.1) -> dict[str, np.ndarray]:
    """The path at every ``step_m`` of horizontal travel (poses, speed and the control held),
    with its time, interpolated linearly between the re-simulated rows."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(result.x), np.diff(result.y)))])
    keep = np.concatenate([[True], np.diff(s) > 1e-9])
    s_u = s[keep]
    grid = np.arange(0.0, s_u[-1], step_m)
    idx = np.clip(np.searchsorted(s_u, grid, side="right") - 1, 0, len(s_u) - 1)
    rows = np.flatnonzero(keep)
    out = {"s": grid}
    for name in ("t", "x", "y", "v"):
        out[name] = np.interp(grid, s_u, getattr(result, name)[keep])
    yaw = np.unwrap(result.yaw[keep])
    out["yaw"] = np.interp(grid, s_u, yaw)
    # The control in force over the interval ending at the next row.
    nxt = rows[np.clip(idx + 1, 0, len(rows) - 1)]
    out["steer"] = result.steer[nxt]
    out["torque"] = result.torque[nxt]
    return out


def wheel_heights(elev, vehicle, x: np.ndarray, y: np.ndarray, yaw: np.ndarray
                  ) -> dict[str, np.ndarray]:
    """The DTM's height under each wheel contact (``fl, fr, rl, rr``) of the poses."""
    c, s = np.cos(yaw), np.sin(yaw)
    lf = vehicle.wheelbase_m - vehicle.rear_to_cg_m
    lr = vehicle.rear_to_cg_m
    ht = vehicle.track_width_m / 2
    return {name: elev(x + ahead * c - left * s, y + ahead * s + left * c)
            for name, ahead, left in (("fl", lf, ht), ("fr", lf, -ht), ("rl", -lr, ht),
                                      ("rr", -lr, -ht))}


def envelope_report(terrain, vehicle, result, step_m: float = 0.1) -> dict[str, float]:
    """Extremes of the envelope quantities along the path, recomputed from the DTM."""
    elev = dtm_interpolator(terrain)
    r = resample(result, step_m)
    x, y, yaw, v = r["x"], r["y"], r["yaw"], r["v"]
    lr = vehicle.rear_to_cg_m
    wheels = wheel_heights(elev, vehicle, x, y, yaw)
    tan_pitch = (wheels["fl"] + wheels["fr"] - wheels["rl"] - wheels["rr"]) / (
        2 * vehicle.wheelbase_m)
    tan_roll = (wheels["fl"] + wheels["rl"] - wheels["fr"] - wheels["rr"]) / (
        2 * vehicle.track_width_m)
    direction = np.where(v < 0, -1.0, np.where(v > 0, 1.0, np.sign(r["torque"]) + (
        r["torque"] == 0)))
    pitch_travel = np.degrees(np.arctan(tan_pitch * direction))
    roll = np.degrees(np.arctan(tan_roll))
    # Wheel steps: each wheel's height change over 0.25 m of travel (the simulator's substep).
    k = max(1, int(round(0.25 / step_m)))
    steps = max(float(np.abs(w[k:] - w[:-k]).max()) if len(w) > k else 0.0
                for w in wheels.values())
    # Lateral acceleration from the steering angle (bicycle model, paper eqs. 2-3).
    delta = r["steer"]
    with np.errstate(divide="ignore"):
        r_b = vehicle.wheelbase_m / np.tan(np.abs(delta))
    kappa = np.where(delta == 0, 0.0, np.sign(delta) / np.hypot(lr, r_b))
    a_lat = v ** 2 * kappa
    # Friction demand over each 0.1 m interval: longitudinal force from the speed's rate.
    g, m, b = vehicle.gravity_m_s2, vehicle.mass_kg, vehicle.drag_kg_per_m
    speed = np.abs(v)
    dt = np.diff(r["t"])
    ok = dt > 1e-9
    dvdt = np.where(ok, np.diff(speed) / np.where(ok, dt, 1.0), 0.0)
    mid = slice(0, len(speed) - 1)
    # The slope the centre of gravity climbs: the body's mean wheel height along the path
    # (the plane's pitch leads it where the front wheels meet a bench edge first).
    z_body = 0.25 * (wheels["fl"] + wheels["fr"] + wheels["rl"] + wheels["rr"])
    ds = np.diff(r["s"])
    tan_path = np.diff(z_body) / np.where(ds > 0, ds, 1.0)
    cos_t = 1 / np.sqrt(1 + tan_path ** 2)
    sin_t = tan_path * cos_t
    sec_r = np.sqrt(1 + tan_roll[mid] ** 2)
    f_z = g * cos_t / sec_r
    g_lat = g * tan_roll[mid] / sec_r
    v_mid = 0.5 * (speed[1:] + speed[:-1])
    rolling = m * f_z * vehicle.rolling_resistance_m / vehicle.wheel_radius_m
    f_x = m * dvdt + rolling + m * g * sin_t + b * v_mid ** 2
    f_y = m * (v_mid ** 2 * kappa[mid] + g_lat)
    use = np.hypot(f_x, f_y) / (vehicle.friction_coeff * m * f_z)
    h = vehicle.cg_height_m
    fx_heading = direction[mid] * (f_x - rolling) / m
    front = lr / vehicle.wheelbase_m - fx_heading * h / (vehicle.wheelbase_m * f_z)
    rear = 1 - lr / vehicle.wheelbase_m + fx_heading * h / (vehicle.wheelbase_m * f_z)
    side = 0.5 - np.abs(f_y / m) * h / (vehicle.track_width_m * f_z)
    load = 4 * np.minimum(front, rear) * side
    return {
        "max_pitch_up_deg": float(pitch_travel.max()),
        "max_pitch_down_deg": float(pitch_travel.min()),
        "max_roll_deg": float(np.abs(roll).max()),
        "max_step_m": steps,
        "max_lateral_accel_m_s2": float(np.abs(a_lat).max()),
        "max_friction_use": float(use[ok].max()) if ok.any() else 0.0,
        "max_friction_use_at_m": float(r["s"][:-1][ok][np.argmax(use[ok])]) if ok.any()
        else 0.0,
        "p99_friction_use": float(np.percentile(use[ok], 99)) if ok.any() else 0.0,
        "min_wheel_load_fraction": float(load[ok].min()) if ok.any() else 1.0,
        "max_reverse_speed_m_s": float(max(0.0, -v.min())),
        "reverse_share": float(np.mean(v < 0)),
    }


def limits(vehicle) -> dict[str, float]:
    """The envelope's limits, from the parameters by their definitions."""
    h = vehicle.cg_height_m
    s = vehicle.stability_safety_factor
    return {
        "pitch_up_deg": math.degrees(math.atan2(vehicle.rear_to_cg_m, h)) / s,
        "pitch_down_deg": math.degrees(math.atan2(vehicle.wheelbase_m - vehicle.rear_to_cg_m,
                                                  h)) / s,
        "roll_deg": math.degrees(math.atan2(vehicle.track_width_m / 2, h)) / s,
        "step_m": vehicle.max_step_m,
        "lateral_accel_m_s2": min(vehicle.friction_coeff * vehicle.gravity_m_s2,
                                  vehicle.gravity_m_s2 * vehicle.track_width_m / 2 / h / s),
    }


def ground_along(terrain, vehicle, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per point, the rolling-resistance lever arm ξ (m) and the friction coefficient μ of
    the ground under it: the surface layer's class (its codes and table, not the simulator's
    parameter vector), the vehicle's own without a layer or for a class without values."""
    xi = np.full(x.shape, vehicle.rolling_resistance_m)
    mu = np.full(x.shape, vehicle.friction_coeff if vehicle.traction_limit else np.inf)
    layer = getattr(terrain, "surfaces", None)
    if layer is None:
        return xi, mu
    res = terrain.resolution_m
    i = np.clip((y / res).astype(int), 0, layer.codes.shape[0] - 1)
    j = np.clip((x / res).astype(int), 0, layer.codes.shape[1] - 1)
    codes = layer.codes[i, j]
    for k, c in enumerate(layer.classes):
        here = codes == k
        if c.rolling_resistance_coeff is not None:
            xi[here] = c.rolling_resistance_coeff * vehicle.wheel_radius_m
        if c.friction_coeff is not None and vehicle.traction_limit:
            mu[here] = c.friction_coeff
    return xi, mu


def _control_boundary_rows(result) -> np.ndarray:
    """Indices of the rows at which a control of the path starts or ends (from its
    ``durations``; every row when the result has none)."""
    n = len(result.t)
    durations = getattr(result, "durations", None)
    if durations is None or len(durations) == 0:
        return np.arange(n)
    times = np.concatenate([[0.0], np.cumsum(durations)])
    rows = np.searchsorted(result.t, times - 1e-9)
    rows = rows[(rows < n)]
    rows = rows[np.abs(result.t[rows] - times[: len(rows)]) < 1e-6]
    return np.unique(np.concatenate([[0], rows, [n - 1]]))


def longitudinal_report(terrain, vehicle, result, window_m: float = 2.0) -> dict[str, float]:
    """The largest deceleration along the path's own rows against the vehicle's braking
    deceleration, and the brakes' and the drive's share of the tyre force against their
    limits (ratios: 1 is at the limit), recomputed from the rows and the DTM.

    ``max_decel_m_s2``: -(v[k+1] − v[k]) / (t[k+1] − t[k]) over consecutive rows (what a
    path.csv shows). ``max_decel_ratio``: that over what the vehicle may decelerate at there,
    max(``braking_decel_m_s2``, what rolling resistance and drag alone give at the faster
    end) plus g sin θ uphill (θ the interval's own slope of the body's mean wheel height,
    the kinder of the two ends' ground): on level ground ``braking_decel_m_s2`` itself
    (the brakes, rolling resistance and drag together), downhill too (the brakes hold
    gravity's share). The tyre force over each stretch of ``window_m`` (m) of travel from a
    row, by the work it does (so the slope's shape inside the stretch does not matter:
    gravity's work is m g Δz): f_x = [m Δ(v²)/2 + m g Δz + rolling and drag work] / Δs, Δs
    the slope length, z the body's mean wheel height (the centre of gravity's climb).
    ``max_brake_ratio``: −f_x / m over min(``braking_decel_m_s2`` + g sin θ downhill, μ f_z)
    (the brake force within the grip, and within what the vehicle's deceleration and
    gravity's share downhill ask of it);
    ``max_drive_ratio``: f_x over min(n T / r, n/4 μ m f_z). The stretches start and end at
    the rows where a control of the path starts or ends (at least ``window_m`` apart): the
    simulator takes each 0.25 m substep at its chord's slope, exact at the substep's ends,
    and a row recorded inside a control (Hybrid-A*'s rows every 0.1 s within a primitive)
    may sit inside a substep, where the DTM lies off the chord (a bench edge: millimetres),
    so a stretch ending there reads a height change the motion's energy never had (the
    quarry: 1.020 of the drive limit over 1 m from any row, 1.016 over 2 m, 1.008 over 4 m,
    halving with the stretch; from control boundaries 1.0006, 1.0005, 1.0005). Averages
    over a stretch: a limit broken on average is seen; the rows' own deceleration is
    ``max_decel_m_s2`` and ``max_decel_ratio``.
    """
    t, x, y, v = result.t, result.x, result.y, np.abs(result.v)
    dt = np.diff(t)
    keep = dt > 1e-9
    dec = -np.diff(v)[keep] / dt[keep]
    elev = dtm_interpolator(terrain)
    w = wheel_heights(elev, vehicle, x, y, np.unwrap(result.yaw))
    z = sum(w.values()) / 4.0
    # The roll takes its share of the normal force off the rolling resistance (cos φ).
    tan_roll = (w["fl"] + w["rl"] - w["fr"] - w["rr"]) / (2 * vehicle.track_width_m)
    cos_roll = 1 / np.sqrt(1 + tan_roll ** 2)
    g, m, b = vehicle.gravity_m_s2, vehicle.mass_kg, vehicle.drag_kg_per_m
    run = np.hypot(np.diff(x), np.diff(y))
    ds = np.hypot(run, np.diff(z))
    # The ground at both ends of each interval, the kinder of the two for each limit: the
    # layer changes within a cell and the simulator reads the class under each substep's
    # end, which an interval between rows need not share.
    xi, mu = ground_along(terrain, vehicle, x, y)
    mu = np.maximum(mu[1:], mu[:-1])
    lever = np.stack([np.minimum(xi[1:], xi[:-1]), np.maximum(xi[1:], xi[:-1])])
    rolling_work = m * g * run * np.maximum(cos_roll[1:], cos_roll[:-1]) * lever / \
        vehicle.wheel_radius_m
    v_mid = 0.5 * (v[1:] + v[:-1])
    cum = np.concatenate([[0.0], np.cumsum(run)])
    # Stretches from control boundary to control boundary (the rows where a control of the
    # path starts or ends): a row inside a control may sit inside one of the simulator's
    # substeps, which it takes at its chord's slope, so the DTM under such a row is off the
    # height the motion's energy has there (see the docstring).
    anchors = _control_boundary_rows(result)
    end = anchors[np.minimum(np.searchsorted(cum[anchors], cum[anchors] + window_m),
                             len(anchors) - 1)]
    keep_w = cum[end] - cum[anchors] >= window_m
    start, end = anchors[keep_w], end[keep_w]

    def over(per_interval: np.ndarray) -> np.ndarray:  # a sum over each stretch
        c = np.concatenate([[0.0], np.cumsum(per_interval)])
        return c[end] - c[start]

    span = over(ds)
    cos_t = over(run) / span
    work = 0.5 * m * (v[end] ** 2 - v[start] ** 2) + m * g * (z[end] - z[start]) + \
        over(b * v_mid ** 2 * ds)
    f_brake = (work + over(rolling_work[1])) / span
    f_drive = (work + over(rolling_work[0])) / span
    mu_w = np.array([mu[i:j].max() for i, j in zip(start, end, strict=True)]) \
        if len(start) else mu[:0]
    f_z = g * cos_t
    sin_w = (z[end] - z[start]) / span
    brake_limit = np.minimum(vehicle.braking_decel_m_s2 + g * np.maximum(-sin_w, 0.0),
                             mu_w * f_z)
    drive_limit = np.minimum(vehicle.n_driven_wheels * vehicle.drive_torque_nm
                             / vehicle.wheel_radius_m,
                             0.25 * vehicle.n_driven_wheels * mu_w * m * f_z)
    brake = np.where(f_brake < 0, -f_brake / m / brake_limit, 0.0)
    drive = np.where(f_drive > 0, f_drive / drive_limit, 0.0)
    # The deceleration each row interval may have (the docstring): on its own slope, with
    # the kinder ground and the faster end's drag.
    sin_k = (np.diff(z) / np.where(ds > 0, ds, 1.0))[keep]
    resist = (g * np.maximum(xi[1:], xi[:-1]) / vehicle.wheel_radius_m / np.sqrt(
        1 + (np.diff(z) / np.where(run > 0, run, 1.0)) ** 2) + b / m * np.maximum(
        v[1:], v[:-1]) ** 2)[keep]
    may = np.maximum(vehicle.braking_decel_m_s2, resist) + g * np.maximum(sin_k, 0.0)
    return {
        "max_decel_m_s2": float(dec.max(initial=0.0)),
        "max_decel_ratio": float((dec / may).max(initial=0.0)),
        "max_decel_ratio_at_m": float(cum[:-1][keep][np.argmax(dec / may)]) if dec.size
        else 0.0,
        "max_brake_ratio": float(brake.max(initial=0.0)),
        "max_brake_ratio_at_m": float(cum[start][np.argmax(brake)]) if brake.size else 0.0,
        "max_drive_ratio": float(drive.max(initial=0.0)),
        "max_drive_ratio_at_m": float(cum[start][np.argmax(drive)]) if drive.size else 0.0,
    }
