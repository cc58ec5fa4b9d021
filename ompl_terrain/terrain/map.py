"""The terrain model every planner reads: one regular grid of elevation, obstacles, validity."""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from affine import Affine

from ompl_terrain.errors import TerrainError
from ompl_terrain.terrain import queries
from ompl_terrain.terrain.gradient_patch import patch_gradient_bound
from ompl_terrain.terrain.gradient_window import CellWindow, gradient_bound_block, window_size
from ompl_terrain.terrain.grid_cache import GridCache
from ompl_terrain.terrain.surface_layer import SurfaceLayer
from ompl_terrain.terrain.window_max import window_max

GradientSource = Callable[["TerrainMap", float], "np.ndarray | None"]
"""``source(map, radius_m)``: a map's gradient bound for ``radius_m`` from elsewhere, or None."""

WHOLE_MAP_SHARE = 0.5
"""A window of :meth:`TerrainMap.max_gradient_within` larger than this share of the map gets
the whole map's bound instead: nearly as cheap, and cached for every later caller."""


@dataclass(frozen=True, eq=False)
class TerrainMap:
    """Elevation grid with obstacle and validity masks, in the map's projected CRS.

    Arrays are stored **south-up**: row 0 is the southern edge (see
    :mod:`ompl_terrain.terrain.queries` for the exact cell convention). Two coordinate
    frames are offered and every method says which it takes:

    * **local** metres from the grid's lower-left (south-west) corner; planners use these;
    * **world** metres in the map's CRS (``crs``); ``x = origin_x_m + local_x``.

    Invalid cells (nodata, outside the data) hold a finite elevation (filled from the nearest
    valid cell) so interpolation stays finite; ``valid`` says which cells are real.
    """

    elevation_m: np.ndarray
    obstacle: np.ndarray
    valid: np.ndarray
    resolution_m: float
    origin_x_m: float = 0.0
    origin_y_m: float = 0.0
    crs: Any = None
    surface_m: np.ndarray | None = None
    name: str = "terrain"
    surfaces: SurfaceLayer | None = None
    """What the ground of each cell is made of: a
    :class:`~ompl_terrain.terrain.surface_layer.SurfaceLayer` (the vehicle's ξ, μ and a speed cap
    per class), or None for one surface everywhere (the vehicle's own, the paper's)."""
    gradient_source: GradientSource | None = field(default=None, compare=False, repr=False)
    """Where :meth:`max_gradient_within` gets a radius's bound before computing it, or None:
    a callable ``(map, radius_m) -> bound or None`` that must return exactly the computed
    array (:mod:`ompl_terrain.terrain.tile_grids` assembles it from per-tile caches)."""
    # Derived data, computed once per map (a map never changes). init=False: a map made with
    # dataclasses.replace gets its own, not the original's.
    grid_cache: GridCache = field(default_factory=GridCache, init=False, repr=False,
                                  compare=False)
    """Grids derived from this map by the planners (heuristic grids), shared by every
    planner and ``plan()`` call on it, within a byte budget (``grid_cache.max_bytes``)."""
    _fingerprint: list[str] = field(default_factory=list, init=False, repr=False,
                                    compare=False)
    _clearance: list[np.ndarray] = field(default_factory=list, init=False, repr=False,
                                         compare=False)
    _gradient_bounds: dict = field(default_factory=dict, init=False, repr=False,
                                   compare=False)
    _gradient_patch: list[np.ndarray] = field(default_factory=list, init=False, repr=False,
                                              compare=False)
    _ground: list[np.ndarray] = field(default_factory=list, init=False, repr=False,
                                      compare=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.resolution_m) and self.resolution_m > 0):
            raise TerrainError(f"{self.name}: resolution must be > 0 m, got {self.resolution_m}")
        elev = np.ascontiguousarray(self.elevation_m, dtype=np.float64)
        if elev.ndim != 2 or elev.shape[0] < 2 or elev.shape[1] < 2:
            raise TerrainError(f"{self.name}: elevation must be a 2-D grid of at least 2x2 cells, "
                               f"got shape {elev.shape}")
        obstacle = np.ascontiguousarray(self.obstacle, dtype=np.bool_)
        valid = np.ascontiguousarray(self.valid, dtype=np.bool_)
        for label, arr in (("obstacle", obstacle), ("valid", valid)):
            if arr.shape != elev.shape:
                raise TerrainError(f"{self.name}: {label} mask shape {arr.shape} does not match "
                                   f"elevation shape {elev.shape}")
        if not valid.any():
            raise TerrainError(f"{self.name}: no valid cell (nodata everywhere)")
        finite = np.isfinite(elev)
        if not finite.all():  # (the common case, every cell finite, needs no masked copy)
            if not finite[valid].all():
                raise TerrainError(f"{self.name}: NaN or infinite elevation in a valid cell")
            elev = _fill_from_nearest(elev, valid)
        surface = self.surface_m
        if surface is not None:
            surface = np.ascontiguousarray(surface, dtype=np.float64)
            if surface.shape != elev.shape:
                raise TerrainError(f"{self.name}: surface (DSM) shape {surface.shape} does not "
                                   f"match elevation shape {elev.shape}")
            surface.setflags(write=False)
            object.__setattr__(self, "surface_m", surface)
        if self.surfaces is not None:
            if not isinstance(self.surfaces, SurfaceLayer):
                raise TerrainError(f"{self.name}: surfaces must be a SurfaceLayer, got "
                                   f"{type(self.surfaces).__name__}")
            if self.surfaces.codes.shape != elev.shape:
                raise TerrainError(f"{self.name}: surface layer shape "
                                   f"{self.surfaces.codes.shape} does not match elevation "
                                   f"shape {elev.shape}")
        grids: tuple[np.ndarray, ...] = (elev, obstacle, valid)
        for grid in grids:
            grid.setflags(write=False)
        object.__setattr__(self, "elevation_m", elev)
        object.__setattr__(self, "obstacle", obstacle)
        object.__setattr__(self, "valid", valid)
        object.__setattr__(self, "resolution_m", float(self.resolution_m))

    # --- geometry -------------------------------------------------------------------------
    def __repr__(self) -> str:
        """One line: name, size, resolution, CRS, origin and obstacle share (no arrays)."""
        rows, cols = self.shape
        epsg = self.epsg
        crs = f"EPSG:{epsg}" if epsg else ("no CRS" if self.crs is None else "a CRS")
        return (f"TerrainMap({self.name!r}, {cols} x {rows} cells of {self.resolution_m:g} m, "
                f"{crs}, origin ({self.origin_x_m:g}, {self.origin_y_m:g}), "
                f"{100.0 * self.obstacle_fraction():.1f} % obstacles)")

    @property
    def epsg(self) -> int | None:
        """The CRS's EPSG code, or None (no CRS, or one without a code)."""
        try:
            return self.crs.to_epsg() if self.crs is not None else None
        except Exception:
            return None

    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape ``(rows, cols)``."""
        rows, cols = self.elevation_m.shape
        return rows, cols

    @property
    def width_m(self) -> float:
        """East-west extent (m)."""
        return self.shape[1] * self.resolution_m

    @property
    def height_m(self) -> float:
        """North-south extent (m)."""
        return self.shape[0] * self.resolution_m

    @property
    def bounds_world(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` in the map's CRS (m)."""
        return (self.origin_x_m, self.origin_y_m,
                self.origin_x_m + self.width_m, self.origin_y_m + self.height_m)

    @property
    def transform(self) -> Affine:
        """North-up affine transform (world x, y of pixel corners) for exporting as GeoTIFF."""
        res = self.resolution_m
        return Affine(res, 0.0, self.origin_x_m, 0.0, -res, self.origin_y_m + self.height_m)

    def world_to_local(self, x_world: float, y_world: float) -> tuple[float, float]:
        """World metres (map CRS) -> local metres from the lower-left corner."""
        return x_world - self.origin_x_m, y_world - self.origin_y_m

    def local_to_world(self, x_local: float, y_local: float) -> tuple[float, float]:
        """Local metres from the lower-left corner -> world metres (map CRS)."""
        return x_local + self.origin_x_m, y_local + self.origin_y_m

    def cell_of_local(self, x_local: float, y_local: float) -> tuple[int, int]:
        """Cell ``(row, col)`` of a local point; row 0 is the south edge. May be off the grid."""
        return queries.cell_of(self.resolution_m, float(x_local), float(y_local))

    def cell_centre_local(self, row: int, col: int) -> tuple[float, float]:
        """Local ``(x, y)`` (m) of the centre of cell ``(row, col)``."""
        return (col + 0.5) * self.resolution_m, (row + 0.5) * self.resolution_m

    # --- queries (local metres) -----------------------------------------------------------
    def inside(self, x_local: float, y_local: float) -> bool:
        """Whether a local point lies inside the grid extent."""
        rows, cols = self.shape
        return bool(queries.inside_map(rows, cols, self.resolution_m,
                                       float(x_local), float(y_local)))

    def elevation_at(self, x_local: float, y_local: float) -> float:
        """Bilinear bare-ground elevation (m) at a local point."""
        return float(queries.elevation_at(self.elevation_m, self.resolution_m,
                                          float(x_local), float(y_local)))

    def elevations_at(self, x_local: np.ndarray, y_local: np.ndarray) -> np.ndarray:
        """:meth:`elevation_at` (m) at each of the local points ``(x_local[k], y_local[k])``
        (m), in one compiled loop."""
        return queries.elevations_at(self.elevation_m, self.resolution_m,
                                     np.ascontiguousarray(x_local, dtype=np.float64),
                                     np.ascontiguousarray(y_local, dtype=np.float64))

    def gradient_at(self, x_local: float, y_local: float) -> tuple[float, float]:
        """Terrain gradient ``(dz/dx, dz/dy)`` (m/m) at a local point."""
        gx, gy = queries.gradient_at(self.elevation_m, self.resolution_m,
                                     float(x_local), float(y_local))
        return float(gx), float(gy)

    def slope_along_rad(self, x_local: float, y_local: float, heading_rad: float) -> float:
        """Slope (rad, uphill positive) along a heading (rad, counter-clockwise from east)."""
        return float(queries.directional_slope_rad(self.elevation_m, self.resolution_m,
                                                   float(x_local), float(y_local),
                                                   float(heading_rad)))

    def slope_along_deg(self, x_local: float, y_local: float, heading_rad: float) -> float:
        """Slope in degrees (uphill positive) along a heading (rad)."""
        return math.degrees(self.slope_along_rad(x_local, y_local, heading_rad))

    def max_slope_rad(self, x_local: float, y_local: float) -> float:
        """Steepest slope (rad) at a local point."""
        return float(queries.max_slope_rad(self.elevation_m, self.resolution_m,
                                           float(x_local), float(y_local)))

    def is_free(self, x_local: float, y_local: float) -> bool:
        """Whether a local point is inside the map, on a valid cell and not on an obstacle."""
        return bool(queries.is_free(self.obstacle, self.grids()[2], self.resolution_m,
                                    float(x_local), float(y_local)))

    def is_obstacle(self, x_local: float, y_local: float) -> bool:
        """Whether a local point lies on an obstacle cell (False outside the map)."""
        if not self.inside(x_local, y_local):
            return False
        i, j = self.cell_of_local(x_local, y_local)
        return bool(self.obstacle[i, j])

    def is_valid(self, x_local: float, y_local: float) -> bool:
        """Whether a local point lies on a valid (data-covered) cell (False outside)."""
        if not self.inside(x_local, y_local):
            return False
        i, j = self.cell_of_local(x_local, y_local)
        return bool(self.valid[i, j])

    # --- statistics -----------------------------------------------------------------------
    def slope_grid_deg(self) -> np.ndarray:
        """Steepest slope (deg) of every cell from central differences (edges one-sided)."""
        gy, gx = np.gradient(self.elevation_m, self.resolution_m)
        return np.degrees(np.arctan(np.hypot(gx, gy)))

    def slope_fraction_above(self, slope_deg: float) -> float:
        """Fraction of valid cells whose steepest slope exceeds ``slope_deg`` (deg)."""
        slopes = self.slope_grid_deg()[self.valid]
        return float(np.mean(slopes > slope_deg)) if slopes.size else 0.0

    def obstacle_fraction(self) -> float:
        """Fraction of valid cells that are obstacles."""
        return float(np.mean(self.obstacle[self.valid]))

    def statistics(self) -> dict[str, Any]:
        """A plain summary for reports: size, resolution, CRS, elevation range, fractions."""
        z = self.elevation_m[self.valid]
        return {
            "name": self.name,
            "rows": self.shape[0],
            "cols": self.shape[1],
            "resolution_m": self.resolution_m,
            "width_m": self.width_m,
            "height_m": self.height_m,
            "crs": str(self.crs) if self.crs is not None else None,
            "bounds_world": list(self.bounds_world),
            "elevation_min_m": float(z.min()),
            "elevation_max_m": float(z.max()),
            "valid_fraction": float(self.valid.mean()),
            "obstacle_fraction": self.obstacle_fraction(),
            "slope_fraction_above_deg": {
                str(d): self.slope_fraction_above(d) for d in (5.0, 10.0, 15.0, 20.0, 30.0)
            },
        }

    def fingerprint(self) -> str:
        """A content hash of the grids and geometry, used to key heuristic caches."""
        if not self._fingerprint:
            h = hashlib.blake2b(digest_size=16)
            for arr in (self.elevation_m, self.obstacle, self.valid):
                h.update(arr.tobytes())
            if self.surfaces is not None:
                h.update(self.surfaces.codes.tobytes())
                h.update(repr(self.surfaces.classes).encode())
            h.update(np.array([self.resolution_m, self.origin_x_m, self.origin_y_m]).tobytes())
            h.update(str(self.crs).encode())
            self._fingerprint.append(h.hexdigest())
        return self._fingerprint[0]

    def clearance_m(self) -> np.ndarray:
        """Distance (m, ``float32`` per cell) from each cell's centre to the nearest obstacle,
        invalid or off-map cell centre (:func:`ompl_terrain.terrain.obstacles.clearance_m`);
        computed once per map."""
        if not self._clearance:
            from ompl_terrain.terrain.obstacles import clearance_m

            self._clearance.append(clearance_m(self.obstacle, self.valid, self.resolution_m))
        return self._clearance[0]

    def max_gradient_within(self, radius_m: float, window: CellWindow | None = None
                            ) -> np.ndarray:
        """Per cell, an upper bound on |∇z| (m/m) of the bilinear surface anywhere within
        ``radius_m`` (m) of any point of the cell (``float32``; cached per radius).

        Within a patch between four cell centres the bilinear gradient's components are
        bounded by the patch's larger edge differences (the clamped outer half cell is flatter
        still), so the bound is the maximum of those patch bounds over a square window that
        covers the disc: conservative, never below the true value.

        With ``window`` (``(row0, row1, col0, col1)``, cells), a caller that reads only those
        cells gets the same values there and ``inf`` (no bound known) elsewhere, computed
        over the window alone (:mod:`~ompl_terrain.terrain.gradient_window`; cached per
        radius and window) unless the whole map's bound is at hand or the window holds more
        than ``WHOLE_MAP_SHARE`` of the map (then the whole map's, computed and cached).
        """
        key = round(float(radius_m), 6)
        if window is not None and key not in self._gradient_bounds \
                and self.gradient_source is None and min(self.shape) >= 2:
            r0, r1, c0, c1 = window
            if (r1 - r0) * (c1 - c0) <= WHOLE_MAP_SHARE * self.elevation_m.size:
                return self._gradient_window(key, radius_m, window)
        if key not in self._gradient_bounds and self.gradient_source is not None:
            given = self.gradient_source(self, radius_m)
            if given is not None:
                given.setflags(write=False)
                self._gradient_bounds[key] = given
        if key not in self._gradient_bounds:
            z = self.elevation_m
            if min(z.shape) < 2:
                bound = np.zeros(z.shape, dtype=np.float32)
            else:
                # padded[i, j] is patch (i-1, j-1): cell (i, j) touches padded[i..i+1, j..j+1]
                # (scipy's maximum_filter, mode "nearest", exactly: terrain/window_max)
                bound = window_max(self._patch_gradient_bound(),
                                   window_size(radius_m, self.resolution_m))
                bound = np.ascontiguousarray(bound[: z.shape[0], : z.shape[1]])
            bound.setflags(write=False)
            self._drop_windows(key)
            self._gradient_bounds[key] = bound
        return self._gradient_bounds[key]

    def _drop_windows(self, key: float) -> None:
        """Forget the windowed bounds of radius ``key``: one map-sized array per radius at
        most stays cached (4 bytes per cell each)."""
        for cached in [k for k in self._gradient_bounds if isinstance(k, tuple) and k[0] == key]:
            del self._gradient_bounds[cached]

    def _gradient_window(self, key: float, radius_m: float, window: CellWindow
                         ) -> np.ndarray:
        """:meth:`max_gradient_within` of ``radius_m`` (m; ``key`` rounded) over ``window``,
        ``inf`` elsewhere (cached per radius and window)."""
        if (key, window) not in self._gradient_bounds:
            r0, r1, c0, c1 = window
            bound = np.full(self.shape, np.inf, dtype=np.float32)
            bound[r0:r1, c0:c1] = gradient_bound_block(
                self.elevation_m, self.resolution_m, window_size(radius_m, self.resolution_m),
                window)
            bound.setflags(write=False)
            self._drop_windows(key)  # (a wider corridor's window replaces a narrower one's)
            self._gradient_bounds[(key, window)] = bound
        return self._gradient_bounds[(key, window)]

    def _patch_gradient_bound(self) -> np.ndarray:
        """The bound on |∇z| per patch between four cell centres, padded by one patch on
        each side (edge values), ``float32``: computed once per map for every radius of
        :meth:`max_gradient_within`. (Rounding to float32 before the maximum filter gives
        the same bound as after it: rounding is monotone.)"""
        if not self._gradient_patch:
            # (one compiled pass instead of numpy's six over the map)
            patch = patch_gradient_bound(self.elevation_m, float(self.resolution_m))
            patch.setflags(write=False)
            self._gradient_patch.append(patch)
        return self._gradient_patch[0]

    def grids(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """``(elevation_m, obstacle, valid, resolution_m)``: the plain arrays kernels take.

        The third grid is ``uint8`` and carries the surface class too (0 invalid, ``1 +
        class code`` valid, so 1 on every valid cell of a map without a layer; see
        :mod:`ompl_terrain.vehicle.surface`): the kernels test it as validity and look the
        class up in the parameter vector. Python code that needs the boolean mask uses
        :attr:`valid`."""
        if not self._ground:
            if self.surfaces is None:
                # The mask's own bytes (0/1: class 0 everywhere): one array type for every
                # map, so the kernels are compiled once, layer or not.
                ground = self.valid.view(np.uint8)
            else:
                ground = np.where(self.valid, self.surfaces.codes.astype(np.uint8) + 1, 0)
                ground = np.ascontiguousarray(ground, dtype=np.uint8)
            ground.setflags(write=False)
            self._ground.append(ground)
        return self.elevation_m, self.obstacle, self._ground[0], self.resolution_m

    def with_surfaces(self, surfaces: SurfaceLayer | None) -> TerrainMap:
        """This map with a surface layer (or None: without one); the grids are shared."""
        return TerrainMap(self.elevation_m, self.obstacle, self.valid, self.resolution_m,
                          self.origin_x_m, self.origin_y_m, self.crs, self.surface_m,
                          self.name, surfaces)


def _fill_from_nearest(elevation_m: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Replace non-finite / invalid cells with the elevation of the nearest valid cell."""
    from scipy import ndimage

    good = valid & np.isfinite(elevation_m)
    _, (ii, jj) = ndimage.distance_transform_edt(~good, return_indices=True)
    return np.ascontiguousarray(elevation_m[ii, jj], dtype=np.float64)
