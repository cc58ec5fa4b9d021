"""The simulator's outcome codes: why a motion failed (the first failing reason), or ``OK``.

The one set of codes every kernel returns (the simulator, the envelope's checks, the body's
footprint check, the search) and every caller names through :data:`STATUS_NAMES`.
"""

from __future__ import annotations

OK = 0
STALL = 1
"""The vehicle comes to rest (or cannot leave it) under a drive command."""
OBSTACLE = 2
OFF_MAP = 3
INVALID_CELL = 4
"""A cell without data (nodata in the DTM)."""
CANNOT_STOP = 5
"""The brakes cannot bring the vehicle to rest (downhill too steep)."""
RUNAWAY = 6
"""The brakes cannot hold the speed cap within traction (downhill too steep)."""
LATERAL = 7
"""The side force exceeds traction, or the vehicle is faster than the arc's speed cap."""
TIP_OVER = 8
"""Pitch or roll past the tip-over limit, or a wheel unloaded by load transfer."""
STEP = 9
"""A wheel rises or drops more than ``max_step_m`` over one substep."""
SURFACE_CAP = 10
"""The vehicle enters a surface class faster than its speed cap: it could not brake down to
it in time (:mod:`ompl_terrain.vehicle.surface_ahead`)."""

STATUS_NAMES = ("ok", "stall", "obstacle", "off-map", "invalid cell", "cannot stop",
                "runaway (brakes cannot hold the speed cap)",
                "side force (beyond traction or the arc's speed cap)",
                "tip-over (pitch, roll or wheel load)", "step (a wheel rises or drops too far)",
                "surface cap (entered a slower surface class too fast to brake for it)")
"""Each code's name, indexed by the code."""
