"""Plotting writes real PNGs of the expected size without touching pyplot state."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ompl_terrain.errors import OmplTerrainError
from ompl_terrain.outputs.plot import hillshade, plot_paths, plot_terrain, save_figure
from ompl_terrain.terrain import synthetic as S


def png_size(path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])
    return width, height


def test_hillshade_range_and_light_direction():
    east = S.tilted_plane(width_m=40, height_m=30, slope_x_deg=20.0)  # faces west
    west = S.tilted_plane(width_m=40, height_m=30, slope_x_deg=-20.0)  # faces east
    north = S.tilted_plane(width_m=40, height_m=30, slope_y_deg=20.0)  # faces south
    south = S.tilted_plane(width_m=40, height_m=30, slope_y_deg=-20.0)  # faces north
    shades = {k: hillshade(t.elevation_m, t.resolution_m)
              for k, t in (("e", east), ("w", west), ("n", north), ("s", south))}
    for h in shades.values():
        assert h.shape == (30, 40) and h.min() >= 0.0 and h.max() <= 1.0
    # default light from the north-west: west- and north-facing slopes are brighter
    assert shades["e"].mean() > shades["w"].mean() + 0.1
    assert shades["s"].mean() > shades["n"].mean() + 0.1
    # not stretched: flat ground is sin(altitude) whatever else is on the map
    flat = S.flat(width_m=10, height_m=10)
    assert np.allclose(hillshade(flat.elevation_m, 1.0), np.sin(np.radians(45.0)))
    assert np.allclose(hillshade(flat.elevation_m, 1.0, altitude_deg=90.0), 1.0)
    with pytest.raises(OmplTerrainError):
        hillshade(np.zeros(5), 1.0)


def test_plot_terrain_axes_in_local_metres():
    m = S.smoke()
    ax = plot_terrain(m)
    assert isinstance(ax, Axes) and isinstance(ax.figure, Figure)
    assert ax.get_xlim() == (0.0, 60.0) and ax.get_ylim() == (0.0, 60.0)
    extents = [tuple(im.get_extent()) for im in ax.get_images()]
    assert extents and all(e == (0.0, 60.0, 0.0, 60.0) for e in extents)
    assert all(im.origin == "lower" for im in ax.get_images())


def test_plot_paths_writes_png_of_the_right_size(tmp_path):
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    m = S.quarry(seed=0)
    p = S.quarry_poses()
    xy = p["ramp_centreline_xy"]
    speed = np.linspace(0.5, 4.0, len(xy))
    out = tmp_path / "quarry.png"
    fig = plot_paths(m, [{"x": xy[:, 0], "y": xy[:, 1], "label": "ramp", "speed": speed},
                         {"x": [10, 50, 90], "y": [10, 40, 20], "label": "plain"}],
                     start=p["start"], goal=p["goal"],
                     expanded_xy=np.random.default_rng(0).uniform(0, 300, (500, 2)), path=out)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 2  # map + speed colourbar
    assert out.stat().st_size > 10_000
    w, h = png_size(out)
    assert (w, h) == (800, 650)
    out2 = tmp_path / "again.png"
    save_figure(fig, out2, dpi=50)
    assert png_size(out2) == (400, 325)
    assert plt.get_fignums() == before  # no pyplot figure was created


def test_plot_paths_rejects_mismatched_arrays(tmp_path):
    m = S.smoke()
    with pytest.raises(OmplTerrainError, match="speed"):
        plot_paths(m, [{"x": [0, 1, 2], "y": [0, 1, 2], "speed": [1, 2]}])
    with pytest.raises(OmplTerrainError, match="differ"):
        plot_paths(m, [{"x": [0, 1, 2], "y": [0, 1]}])
    fig = plot_paths(m, [], start=(8, 30), goal=(52, 30), path=tmp_path / "s.png")
    assert len(fig.axes) == 1
    assert png_size(tmp_path / "s.png") == (800, 650)
