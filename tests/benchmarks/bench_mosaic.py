#!/usr/bin/env python
"""What a country-scale mosaic costs today: open it, read a window, build its decimated view.

Run: ``OMPL_TERRAIN_DATA=/work/shared/data python tests/benchmarks/bench_mosaic.py
[--sizes 10,20] [--work /tmp/ompl_terrain_bench_mosaic]``. The 1 km tile ``slovenia_hill``
(1000 x 1000 cells at 1 m) is mirrored into ``n x n`` tiles (every other tile flipped east-west,
every other row of tiles north-south, so that each seam is continuous) written as tiled, deflated
float32 GeoTIFFs under ``--work`` (built once, reused; never in the repository); a second copy of
the 10 km mosaic carries overviews (2, 4, 8). Each step runs in a process of its own, whose
CPU time and peak RSS (``wait4``) are reported:

* **open**: the mosaic's tiles' headers checked (``open_mosaic``) and the planner's loader asked
  for the whole mosaic, which the cell budget refuses (its message suggests ``terrain.crop``);
* **read** and **map**: a 2 x 2 km and a 5 x 5 km window across tile seams (a 2 km route's
  corridor box, and the size of the whole-map planner's largest map so far), read from the
  mosaic's VRT alone, and loaded as a planning map (``load_geotiff(window=...)``: the read, the
  implausible-cell check, the south-up arrays);
* **view**: ``decimated_view`` at 8 m (the corridor's coarse cell), cold (empty cache) and warm
  (every tile from the cache), from block statistics, and on the copy with overviews.

First-path planning on the full mosaic (the hierarchical planner) is not built yet; it is the
next part of issue 40, and this benchmark will gain its figures then.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

TILE = "slovenia_hill/TM1_564_146.tif"
TILE_CELLS = 1000

STEPS = {
    "import": "import ompl_terrain.terrain.raster, ompl_terrain.terrain.overview",
    "open": textwrap.dedent("""
        from ompl_terrain.terrain.mosaic import open_mosaic
        from ompl_terrain.terrain.raster import load_geotiff
        from ompl_terrain.errors import TerrainError
        m = open_mosaic(SRC, "DTM")
        with m.open() as ds:
            assert (ds.width, ds.height) == (m.width, m.height)
        try:
            load_geotiff(SRC)
            NOTE = "loaded whole (budget allowed it)"
        except TerrainError as exc:
            NOTE = "whole mosaic refused by the cell budget, which suggests terrain.crop" \
                if "terrain.crop" in str(exc) else "refused: " + str(exc)
        NOTE = f"{len(m.tiles)} tiles; " + NOTE
    """),
    "window": textwrap.dedent("""
        from ompl_terrain.terrain.raster import load_geotiff
        from ompl_terrain.terrain.mosaic import open_mosaic
        xmin, ymin, xmax, ymax = open_mosaic(SRC).bounds
        x0, y0 = xmin + 500.0, ymax - 500.0 - SIDE   # across the seams of the tiles
        m = load_geotiff(SRC, window=(x0, y0, x0 + SIDE, y0 + SIDE))
        NOTE = f"{m.shape[0]} x {m.shape[1]} cells"
    """),
    "read": textwrap.dedent("""
        from rasterio.windows import Window
        from ompl_terrain.terrain.mosaic import open_mosaic
        m = open_mosaic(SRC)
        with m.open() as ds:
            a = ds.read(1, window=Window(500, 500, int(SIDE), int(SIDE)), masked=True)
        NOTE = f"{a.shape[0]} x {a.shape[1]} cells, {a.nbytes / 1e6:.0f} MB"
    """),
    "view": textwrap.dedent("""
        from ompl_terrain.terrain.overview import decimated_view
        v = decimated_view(SRC, cell_m=8.0, cache_dir=CACHE)
        NOTE = (f"{v.shape[0]} x {v.shape[1]} cells of 8 m; {v.tiles_computed} tiles "
                f"reduced, {v.tiles_cached} cached; "
                f"{int(v.from_overviews.sum())} cells from overviews")
    """),
}


def build_mosaic(source: Path, folder: Path, n: int, overviews: bool) -> Path:
    """``n x n`` mirrored copies of the tile ``source`` in ``folder`` (reused when complete)."""
    import numpy as np
    import rasterio
    from affine import Affine
    from rasterio.enums import Resampling

    done = folder / "COMPLETE"
    if done.is_file():
        return folder
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    with rasterio.open(source) as ds:
        z = ds.read(1)
        t, crs = ds.transform, ds.crs
    assert z.shape == (TILE_CELLS, TILE_CELLS)
    res = t.a
    for i in range(n):          # rows of tiles, north to south
        for j in range(n):      # columns, west to east
            tile = z[::-1] if i % 2 else z
            tile = tile[:, ::-1] if j % 2 else tile
            dst_t = Affine(res, 0.0, t.c + j * TILE_CELLS * res, 0.0, t.e,
                           t.f + i * TILE_CELLS * t.e)
            with rasterio.open(folder / f"tile_{i:03d}_{j:03d}.tif", "w", driver="GTiff",
                               width=TILE_CELLS, height=TILE_CELLS, count=1, dtype="float32",
                               crs=crs, transform=dst_t, tiled=True, blockxsize=256,
                               blockysize=256, compress="deflate", predictor=3) as dst:
                dst.write(np.ascontiguousarray(tile, dtype=np.float32), 1)
                if overviews:
                    dst.build_overviews([2, 4, 8], Resampling.average)
    done.write_text("built by bench_mosaic.py\n")
    return folder


def measure(step: str, **values: object) -> dict[str, object]:
    """Run ``step`` in a fresh process: its wall time, CPU time (user + system) and peak RSS."""
    code = "".join(f"{k} = {v!r}\n" for k, v in values.items()) + "NOTE = ''\n" \
        + STEPS[step] + "\nimport json; print(json.dumps(NOTE))\n"
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    _pid, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    out, err = proc.stdout.read(), proc.stderr.read()  # (small: one line)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"{step} failed:\n{err}")
    return {"wall_s": wall, "cpu_s": usage.ru_utime + usage.ru_stime,
            "rss_mb": usage.ru_maxrss / 1024, "note": json.loads(out.strip().splitlines()[-1])}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", default="10,20", help="mosaic sides (km), comma-separated")
    parser.add_argument("--work", type=Path, default=Path("/tmp/ompl_terrain_bench_mosaic"))
    args = parser.parse_args()
    data = Path(os.environ.get("OMPL_TERRAIN_DATA", ""))
    if not (data / TILE).is_file():
        raise SystemExit("set OMPL_TERRAIN_DATA to the shared data folder")
    cores = os.cpu_count()
    mem_gb = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    print(f"machine: {platform.processor() or platform.machine()}, {cores} cores, "
          f"{mem_gb:.0f} GiB; wall times are noisy when the machine is shared, CPU and RSS "
          "are the figures to compare")
    base = measure("import")
    print(f"a process importing the terrain modules: {base['cpu_s']:.2f} s CPU, "
          f"{base['rss_mb']:.0f} MB peak RSS\n")
    print("| mosaic | step | wall s | CPU s | peak RSS MB | what |")
    print("|---|---|---|---|---|---|")
    for km in (int(s) for s in args.sizes.split(",")):
        variants = [(f"{km} km", False)] + ([(f"{km} km, overviews", True)] if km == 10 else [])
        for label, overviews in variants:
            t0 = time.perf_counter()
            folder = build_mosaic(data / TILE, args.work / f"{km}km{'_ov' if overviews else ''}",
                                  km, overviews)
            built = time.perf_counter() - t0
            if built > 1.0:
                print(f"| {label} | build tiles | {built:.1f} | | | {km * km} tiles |")
            cache = args.work / f"cache_{km}km{'_ov' if overviews else ''}"
            shutil.rmtree(cache, ignore_errors=True)
            rows = []
            if not overviews:
                rows.append(("open", measure("open", SRC=str(folder))))
                for side in (2000.0, 5000.0):
                    rows.append((f"read {side / 1000:g} km",
                                 measure("read", SRC=str(folder), SIDE=side)))
                    rows.append((f"map {side / 1000:g} km",
                                 measure("window", SRC=str(folder), SIDE=side)))
            rows.append(("view, cold", measure("view", SRC=str(folder), CACHE=str(cache))))
            rows.append(("view, warm", measure("view", SRC=str(folder), CACHE=str(cache))))
            for step, r in rows:
                print(f"| {label} | {step} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | "
                      f"{r['rss_mb']:.0f} | {r['note']} |", flush=True)
    print("\nfirst path on the full mosaic: not built yet (the hierarchical planner of "
          "issue 40's next part); a plan today needs terrain.crop / --crop within the budget")


if __name__ == "__main__":
    main()
