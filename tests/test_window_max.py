"""The compiled window maximum (``terrain/window_max.py``) is scipy's ``maximum_filter``
with ``mode="nearest"``, value for value, on grids of every small shape and windows wider
than the grid, and more than one strip of columns."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import ndimage

from ompl_terrain.terrain.window_max import STRIP, window_max


@settings(max_examples=80, deadline=None)
@given(st.integers(1, 12).flatmap(lambda rows: st.integers(1, STRIP + 9).flatmap(
    lambda cols: arrays(np.float32, (rows, cols),
                        elements=st.floats(0.0, 1e4, width=32)))),
       st.integers(0, 12))
def test_window_max_is_scipys_maximum_filter(a, half):
    a.setflags(write=False)  # (as the map's own grids: the kernel's one signature)
    size = 2 * half + 1
    np.testing.assert_array_equal(window_max(a, size),
                                  ndimage.maximum_filter(a, size=size, mode="nearest"))


def test_window_max_on_a_large_random_grid():
    """Three strips and a part strip, windows of 3 to 17 cells, and ties (rounded values)."""
    rng = np.random.default_rng(3)
    a = rng.gamma(0.5, 1.0, (300, 3 * STRIP + 17)).astype(np.float32)
    a[::3] = np.round(a[::3])
    a.setflags(write=False)
    assert not np.array_equal(window_max(a, 3), a)  # (a real filter: values change)
    for size in (3, 9, 11, 17):
        np.testing.assert_array_equal(window_max(a, size),
                                      ndimage.maximum_filter(a, size=size, mode="nearest"))
