"""A record's row written in a kernel, one value at a time.

``out[n] = (t, x, y)`` in a numba kernel compiles numba's broadcasting shape checks, about
2 s of compile per process for a write that needs none; :func:`put_row` is the same write
as a loop over the tuple.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def put_row(out: np.ndarray, n: int, values: tuple[float, ...]) -> None:
    """``out[n, :len(values)] = values`` (``out`` two-dimensional, float)."""
    for k in range(len(values)):
        out[n, k] = values[k]
