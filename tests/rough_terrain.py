"""A rough synthetic map for the kernels' exactness tests (not a test module)."""

from __future__ import annotations

import numpy as np

from ompl_terrain.terrain.map import TerrainMap

_MAPS: dict[int, TerrainMap] = {}


def rough_map(seed: int) -> TerrainMap:
    """40 m x 40 m at 0.25 m: rolling ground up to ~25°, a 0.3 m kerb (steps), and a few
    blocked cells, so that motions end on every outcome (rest, a cap, an obstacle, a step,
    a tilt, a slope the brakes cannot hold). Built once per seed."""
    if seed not in _MAPS:
        rng = np.random.default_rng(seed)
        res = 0.25
        n = 160
        c = (np.arange(n) + 0.5) * res
        x, y = np.meshgrid(c, c)
        z = np.zeros_like(x)
        for _ in range(4):
            k = rng.uniform(0.1, 0.6, size=2)
            z += rng.uniform(0.3, 1.5) * np.sin(k[0] * x + rng.uniform(0, 6)) \
                * np.cos(k[1] * y + rng.uniform(0, 6))
        z += np.where(x > rng.uniform(15.0, 25.0), 0.3, 0.0)
        obstacle = rng.random(z.shape) < 0.002
        _MAPS[seed] = TerrainMap(elevation_m=z, obstacle=obstacle,
                                 valid=np.ones(z.shape, bool), resolution_m=res)
    return _MAPS[seed]
