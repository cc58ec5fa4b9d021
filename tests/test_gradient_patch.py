"""The compiled patch gradient bound (``terrain/gradient_patch.py``) against numpy's
formula (the one ``TerrainMap`` used before), element by element: the same float32 values,
bit for bit, on random grids of every small shape, and the map's gradient bounds built on it
on the real ``slovenia_hill`` DTM."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import ndimage

from ompl_terrain.terrain.gradient_patch import patch_gradient_bound
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.terrain.raster import load_geotiff


def _numpy_bound(z: np.ndarray, res: float) -> np.ndarray:
    """The bound as numpy computes it: the larger x and the larger y edge difference of each
    patch over the resolution, their hypotenuse, float32, padded by one patch (edge mode)."""
    dx = np.abs(np.diff(z, axis=1)) / res
    dy = np.abs(np.diff(z, axis=0)) / res
    gx = np.maximum(dx[:-1], dx[1:])
    gy = np.maximum(dy[:, :-1], dy[:, 1:])
    return np.pad(np.hypot(gx, gy).astype(np.float32), 1, mode="edge")


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 9).flatmap(lambda rows: st.integers(2, 9).flatmap(
    lambda cols: arrays(np.float64, (rows, cols),
                        elements=st.floats(-3000.0, 3000.0, allow_subnormal=False)))),
       st.sampled_from([0.1, 0.5, 1.0, 2.0, 3.7]))
def test_the_kernel_is_numpys_formula(z, res):
    z.setflags(write=False)  # (as the map's own grid: the kernel's one signature)
    got = patch_gradient_bound(z, res)
    assert got.dtype == np.float32 and got.shape == (z.shape[0] + 1, z.shape[1] + 1)
    np.testing.assert_array_equal(got, _numpy_bound(z, res))


def test_the_map_bound_on_real_data_is_numpys(data_dir):
    hill = load_geotiff(data_dir / "slovenia_hill" / "TM1_564_146.tif")
    z = hill.elevation_m[:400, :300]  # (not square: rows and columns kept apart)
    terrain = TerrainMap(z, np.zeros(z.shape, bool), np.ones(z.shape, bool),
                         hill.resolution_m)
    patch = _numpy_bound(terrain.elevation_m, terrain.resolution_m)
    assert (patch > 0.5).sum() > 1000  # (a hill: steep patches there are)
    for radius_m in (0.0, 1.3, 2.5):
        half = int(np.ceil(radius_m / terrain.resolution_m)) + 1
        want = ndimage.maximum_filter(patch, size=2 * half + 3, mode="nearest")
        np.testing.assert_array_equal(terrain.max_gradient_within(radius_m),
                                      want[: z.shape[0], : z.shape[1]])


def test_the_fast_hypotenuse_rounds_as_numpy_on_a_million_patches():
    """1 M random patches over twelve orders of magnitude of slope, and exact ties (flat
    patches, one flat direction): the kernel's float32 hypotenuse is numpy's everywhere."""
    rng = np.random.default_rng(7)
    z = rng.normal(0.0, 1.0, (1000, 1000)) * 10.0 ** rng.uniform(-6, 6, (1000, 1000))
    z[::7] = 0.0  # flat rows
    z[:, ::5] = z[:, ::5].round()  # repeated values
    z.setflags(write=False)
    np.testing.assert_array_equal(patch_gradient_bound(z, 0.5), _numpy_bound(z, 0.5))
