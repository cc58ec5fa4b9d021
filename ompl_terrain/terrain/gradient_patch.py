"""The bound on the bilinear surface's gradient per patch between four cell centres, the
base of :meth:`~ompl_terrain.terrain.map.TerrainMap.max_gradient_within`.

Why a kernel: numpy's version (``np.diff``, ``np.abs``, two ``np.maximum``, ``np.hypot``,
the cast and ``np.pad``) makes six passes over float64 temporaries of the map's size, on
every first path over a real map (``docs/benchmarks/first-path.md`` has the figures). One
pass gives the same float32 values, bit for bit (the same operations in the same order on
each element, and the hypotenuse rounded as numpy's; ``tests/test_gradient_patch.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _float32_hypot(x: float, y: float) -> np.float32:
    """``float32(hypot(x, y))`` for ``x, y >= 0``, exactly, mostly without ``hypot``.

    Why: libm's ``hypot`` (numpy's too) is most of the pass's time. ``s = sqrt(x² + y²)``
    and ``hypot`` are both within 3e-16 relative of the true length when the squares
    neither underflow nor overflow, so both lie within 1e-15 of ``s``; when rounding to
    float32 (monotone) sends both ends of that interval to one value, it sends ``hypot``'s
    result there too. Otherwise (the interval straddles a float32 rounding boundary, about
    one patch in 10⁷, or the magnitudes are extreme) ``hypot`` decides."""
    m = max(x, y)
    if m == 0.0:
        return np.float32(0.0)
    if 1e-140 < m < 1e140:
        s = math.sqrt(x * x + y * y)
        lo = np.float32(s * (1.0 - 1e-15))
        if lo == np.float32(s * (1.0 + 1e-15)):
            return lo
    return np.float32(math.hypot(x, y))


@njit(cache=True)
def patch_gradient_bound(elevation_m: np.ndarray, resolution_m: float) -> np.ndarray:
    """``float32`` ``(rows + 1, cols + 1)``: entry ``[i + 1, j + 1]`` bounds |∇z| (m/m) on
    the patch between the centres of cells ``(i, j)``, ``(i + 1, j + 1)``: the hypotenuse of
    the patch's larger x and larger y edge differences over ``resolution_m`` (m); the outer
    ring repeats its nearest patch (numpy's ``pad`` in ``"edge"`` mode). ``elevation_m`` has
    at least two rows and two columns."""
    rows, cols = elevation_m.shape
    out = np.empty((rows + 1, cols + 1), np.float32)
    for i in range(rows - 1):
        for j in range(cols - 1):
            z00 = elevation_m[i, j]
            z01 = elevation_m[i, j + 1]
            z10 = elevation_m[i + 1, j]
            z11 = elevation_m[i + 1, j + 1]
            gx = max(abs(z01 - z00) / resolution_m, abs(z11 - z10) / resolution_m)
            gy = max(abs(z10 - z00) / resolution_m, abs(z11 - z01) / resolution_m)
            out[i + 1, j + 1] = _float32_hypot(gx, gy)
    for i in range(1, rows):  # the padding: the nearest patch's value
        out[i, 0] = out[i, 1]
        out[i, cols] = out[i, cols - 1]
    for j in range(cols + 1):
        out[0, j] = out[1, j]
        out[rows, j] = out[rows - 1, j]
    return out
