"""Synthetic tile sets for the mosaic tests: a raster, and tiles cut from it (known data)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import rasterio
from affine import Affine

CRS_UTM32 = "EPSG:32632"
RES_M = 2.0
X0, Y0 = 512_000.0, 5_403_000.0  # north-west corner of the source raster (m)


def north_up(res: float = RES_M, x0: float = X0, y0: float = Y0) -> Affine:
    return Affine(res, 0.0, x0, 0.0, -res, y0)


def write_tif(path: Path, data: np.ndarray, transform: Affine, *, crs: str | None = CRS_UTM32,
              nodata: float | None = None, dtype: str = "float32",
              overviews: Sequence[int] = ()) -> Path:
    """``data`` (file orientation) as a GeoTIFF, with average overviews when asked."""
    with rasterio.open(path, "w", driver="GTiff", width=data.shape[1], height=data.shape[0],
                       count=1, dtype=dtype, crs=crs, transform=transform,
                       nodata=nodata) as dst:
        dst.write(data.astype(dtype), 1)
        if overviews:
            dst.build_overviews(list(overviews), rasterio.enums.Resampling.average)
    return path


def rough_dtm(rows: int, cols: int, seed: int = 1) -> np.ndarray:
    """A rough random-walk surface (m): every cell differs, so a misplaced tile shows."""
    rng = np.random.default_rng(seed)
    return (300.0 + np.cumsum(rng.normal(size=(rows, cols)), axis=1) * 0.2
            + np.cumsum(rng.normal(size=(rows, 1)), axis=0) * 0.3).astype(np.float32)


def cut_tiles(folder: Path, data: np.ndarray, row_edges: Sequence[int],
              col_edges: Sequence[int], *, transform: Affine | None = None,
              skip: Sequence[tuple[int, int]] = (), nodata: float | None = None,
              overviews: Sequence[int] = (), prefix: str = "tile") -> list[Path]:
    """Cut ``data`` at the given row and column edges into tiles of differing sizes written
    to ``folder`` (tiles ``(i, j)`` in ``skip`` are left out, making gaps)."""
    folder.mkdir(parents=True, exist_ok=True)
    t = transform or north_up()
    paths = []
    for i, (r0, r1) in enumerate(zip(row_edges[:-1], row_edges[1:], strict=True)):
        for j, (c0, c1) in enumerate(zip(col_edges[:-1], col_edges[1:], strict=True)):
            if (i, j) in skip:
                continue
            paths.append(write_tif(folder / f"{prefix}_{i}_{j}.tif", data[r0:r1, c0:c1],
                                   t @ Affine.translation(c0, r0), nodata=nodata,
                                   overviews=overviews))
    return paths
