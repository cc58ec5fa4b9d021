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

* **plan** (``--plan-sizes``, default 2, 5, 10 and 20 km): the out-of-core planner
  (``run/mosaic_plan.py``, defaults, first path: ``anytime = false``) corner to corner with
  an empty tile-statistics cache; then **prepare** (``bench/prepare.py``, serial: the view's
  statistics, cached by the first plan, and the per-tile gradient bounds of
  ``terrain/tile_grids.py`` for the default car's radii); then across the other diagonal on
  the prepared mosaic, and again with the per-tile grids off (``tile_grids=False``: what the
  windows compute themselves) for comparison, with the largest distance between the two
  paths (0: the grids are the same arrays). On the 2 and 5 km mosaics the whole-map planner
  too (the mosaic loaded whole), with the largest distance between the two paths. Each end
  is moved to the nearest cell flat enough to start on. ``--no-view`` skips the steps
  above.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

TILE = "slovenia_hill/TM1_564_146.tif"
TILE_CELLS = 1000
FIRST_PATH = {"anytime": False}
"""Planner parameters of every plan measured: the first path (Hybrid-A*'s weighted first
search) is the figure, not the anytime improvements that would fill the time limit."""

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
    "plan": textwrap.dedent("""
        import math, time
        import numpy as np
        from ompl_terrain.run.mosaic_plan import MosaicSettings, plan_mosaic
        from ompl_terrain.terrain.memory_limit import memory_limit_bytes
        from ompl_terrain.terrain.mosaic import open_mosaic
        from ompl_terrain.vehicle.params import VehicleParams
        m = open_mosaic(SRC, "DTM")
        (sx, sy), (gx, gy) = ENDS
        yaw = math.atan2(gy - sy, gx - sx)
        settings = MosaicSettings(memory_limit_bytes(LIMIT_MB), force_legs=FORCE,
                                  tile_grids=GRIDS)
        mp = plan_mosaic(m, (sx, sy, yaw), (gx, gy), VehicleParams(), settings,
                         cache_dir=CACHE, time_limit_s=300.0, seed=1, planner_params=PARAMS)
        r = mp.result
        if r.x is not None:
            f = mp.frame
            np.save(OUT, np.column_stack([r.x + f.origin_x_m, r.y + f.origin_y_m]))
        NOTE = (f"{r.status}, {r.resim_travel_time_s or 0:.1f} s of travel, "
                f"{'one window' if mp.single_window else f'{len(mp.legs)} legs'}, "
                f"{mp.tiles_read} tiles read, largest window {mp.peak_window_cells / 1e6:.1f} M "
                f"cells; CPU view {mp.view_cpu_s:.1f}, coarse {mp.coarse_cpu_s:.1f}, "
                f"fine {mp.fine_cpu_s:.1f} s; budget {mp.memory_limit_bytes / 2**30:.1f} GiB; "
                f"{mp.grid_tiles_assembled} cached tile grids assembled")
        if r.status != "exact":
            NOTE += "; " + r.reason
    """),
    "prepare": textwrap.dedent("""
        from pathlib import Path
        from ompl_terrain.bench.prepare import prepare_tiles
        from ompl_terrain.run.gradient_radii import search_radii
        from ompl_terrain.run.mosaic_plan import grids_folder
        from ompl_terrain.terrain.mosaic import open_mosaic
        from ompl_terrain.terrain.tile_products import tile_tasks
        from ompl_terrain.vehicle.params import VehicleParams
        radii = search_radii(VehicleParams(), open_mosaic(SRC).resolution_m)
        r = prepare_tiles(tile_tasks(SRC, cache_dir=CACHE, grid_radii_m=radii,
                                     grids_dir=grids_folder(CACHE)))
        NOTE = (f"{r.tiles} tile products, {r.computed} computed (radii "
                f"{', '.join(f'{x:.2f}' for x in radii)} m)")
    """),
    "whole": textwrap.dedent("""
        import math
        import numpy as np
        from ompl_terrain.ompl_glue.problem import TerrainProblem
        from ompl_terrain.run.plan import plan
        from ompl_terrain.terrain.raster import load_geotiff
        from ompl_terrain.vehicle.params import VehicleParams
        t = load_geotiff(SRC, max_cells=10**9)
        (sx, sy), (gx, gy) = ENDS
        yaw = math.atan2(gy - sy, gx - sx)
        p = TerrainProblem(t, VehicleParams(), (sx - t.origin_x_m, sy - t.origin_y_m, yaw),
                           (gx - t.origin_x_m, gy - t.origin_y_m))
        r = plan(p, "hybrid_astar", time_limit_s=300.0, seed=1, smooth=False,
                 planner_params=PARAMS)
        if r.x is not None:
            np.save(OUT, np.column_stack([r.x + t.origin_x_m, r.y + t.origin_y_m]))
        NOTE = f"{r.status}, {r.resim_travel_time_s or 0:.1f} s of travel (whole-map planner)"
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


def measure(step: str, checkout: Path | None = None, **values: object) -> dict[str, object]:
    """Run ``step`` in a fresh process (with ``checkout``'s ``ompl_terrain`` first on the
    path, when given): its wall time, CPU time (user + system) and peak RSS."""
    code = "".join(f"{k} = {v!r}\n" for k, v in values.items()) + "NOTE = ''\n" \
        + STEPS[step] + "\nimport json; print(json.dumps(NOTE))\n"
    env = None if checkout is None else {**os.environ, "PYTHONPATH": str(checkout)}
    # (In an empty folder: ``python -c`` puts the current folder first on sys.path, where a
    # checkout's own ompl_terrain would shadow PYTHONPATH's.)
    empty = tempfile.mkdtemp(prefix="bench_mosaic_cwd_")
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, cwd=empty)
    _pid, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    out, err = proc.stdout.read(), proc.stderr.read()  # (small: one line)
    proc.returncode = os.waitstatus_to_exitcode(status)
    os.rmdir(empty)
    if proc.returncode != 0:
        raise SystemExit(f"{step} failed:\n{err}")
    return {"wall_s": wall, "cpu_s": usage.ru_utime + usage.ru_stime,
            "rss_mb": usage.ru_maxrss / 1024, "note": json.loads(out.strip().splitlines()[-1])}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", default="10,20", help="mosaic sides (km), comma-separated")
    parser.add_argument("--work", type=Path, default=Path("/tmp/ompl_terrain_bench_mosaic"))
    parser.add_argument("--plan-sizes", default="2,5,10,20",
                        help="mosaic sides (km) to plan across, comma-separated ('' for none)")
    parser.add_argument("--memory-limit", type=float, default=None, metavar="MB",
                        help="the planner's byte budget (default: its own, a share of the "
                             "available memory)")
    parser.add_argument("--no-view", action="store_true",
                        help="skip the open/read/view steps (plans only)")
    parser.add_argument("--second-plan-vs", type=Path, metavar="OLD_CHECKOUT",
                        help="only the second plan on the 10 km mosaic (prepared by an "
                             "earlier --plan-sizes 10 run), OLD_CHECKOUT and this checkout "
                             "alternating, --rounds times")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    data = Path(os.environ.get("OMPL_TERRAIN_DATA", ""))
    if not (data / TILE).is_file():
        raise SystemExit("set OMPL_TERRAIN_DATA to the shared data folder")
    cores = os.cpu_count()
    mem_gb = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    print(f"machine: {platform.processor() or platform.machine()}, {cores} cores, "
          f"{mem_gb:.0f} GiB; wall times are noisy when the machine is shared, CPU and RSS "
          "are the figures to compare")
    if args.second_plan_vs is not None:
        second_plan_side_by_side(args.work, 10, args.second_plan_vs, args.rounds)
        return
    base = measure("import")
    print(f"a process importing the terrain modules: {base['cpu_s']:.2f} s CPU, "
          f"{base['rss_mb']:.0f} MB peak RSS\n")
    print("| mosaic | step | wall s | CPU s | peak RSS MB | what |")
    print("|---|---|---|---|---|---|")
    for km in (() if args.no_view else (int(s) for s in args.sizes.split(","))):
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
    plans = [int(v) for v in args.plan_sizes.split(",") if v.strip()]
    if plans:
        print("\n| mosaic | plan | wall s | CPU s | peak RSS MB | what |")
        print("|---|---|---|---|---|---|")
    for km in plans:
        plan_rows(data, args.work, km, args.memory_limit)


def second_plan_side_by_side(work: Path, km: int, old: Path, rounds: int) -> None:
    """The second plan's step alone on the prepared ``km`` mosaic, the ``old`` checkout and
    this one alternating: each round's CPU, the medians and their ratio."""
    import statistics

    folder, cache = work / f"{km}km", work / f"cache_plan_{km}km"
    if not cache.is_dir():
        raise SystemExit(f"{cache}: not prepared; run --plan-sizes {km} first")
    ends = _ends(folder, km)["second plan, other corners"]
    sides = {"old": old.resolve(), "new": Path(__file__).resolve().parents[2]}
    cpu: dict[str, list[float]] = {name: [] for name in sides}
    print("| round | code | CPU s | peak RSS MB | what |\n|---|---|---|---|---|")
    for n in range(rounds):
        for name, checkout in sides.items():
            r = measure("plan", checkout, SRC=str(folder), CACHE=str(cache), ENDS=ends,
                        OUT=str(work / f"path_{km}km_second_plan_{name}.npy"), LIMIT_MB=None,
                        FORCE=False, PARAMS=FIRST_PATH, GRIDS=True)
            cpu[name].append(r["cpu_s"])
            print(f"| {n + 1} | {name} ({checkout}) | {r['cpu_s']:.2f} | {r['rss_mb']:.0f} | "
                  f"{r['note']} |", flush=True)
    old_s, new_s = (statistics.median(cpu[k]) for k in ("old", "new"))
    print(f"\nmedians: old {old_s:.2f} s, new {new_s:.2f} s CPU: {new_s / old_s:.2f}x; "
          f"load {os.getloadavg()[0]:.1f}")


def _ends(folder: Path, km: int) -> dict[str, tuple[tuple[float, float], tuple[float, float]]]:
    """Each plan's start and goal on the ``km`` mosaic: corner to corner, and the other
    diagonal for the second plan, 50 m in, each moved to the nearest standable cell."""
    import rasterio

    side = km * TILE_CELLS * 1.0
    with rasterio.open(folder / "tile_000_000.tif") as ds:
        west, north = ds.bounds.left, ds.bounds.top  # (of the north-west tile)
    south, east = north - side, west + side
    inset = 50.0
    ends = {"corner to corner": ((west + inset, south + inset), (east - inset, north - inset)),
            "second plan, other corners": ((west + inset, north - inset),
                                           (east - inset, south + inset))}
    return {k: tuple(standable(folder, *p) for p in pair) for k, pair in ends.items()}


def standable(folder: Path, x: float, y: float, radius_m: float = 60.0) -> tuple[float, float]:
    """The cell centre nearest ``(x, y)`` whose 5 x 5 neighbourhood is flatter than 7 degrees
    (the default car starts on at most 9.6): a corner of the mirrored tiles may be steep."""
    import numpy as np
    from scipy import ndimage

    from ompl_terrain.terrain.raster import load_geotiff

    t = load_geotiff(folder, window=(x - radius_m, y - radius_m, x + radius_m, y + radius_m))
    gy, gx = np.gradient(t.elevation_m, t.resolution_m)
    steep = ndimage.maximum_filter(np.degrees(np.arctan(np.hypot(gx, gy))), size=5) > 7.0
    rows, cols = np.nonzero(~steep)
    cx = t.origin_x_m + (cols + 0.5) * t.resolution_m
    cy = t.origin_y_m + (rows + 0.5) * t.resolution_m
    k = int(np.argmin(np.hypot(cx - x, cy - y)))
    return float(cx[k]), float(cy[k])


def path_gap(a: object, b: object) -> float:
    """The largest distance (m) from a point of either path to the other."""
    from scipy.spatial import cKDTree

    return float(max(cKDTree(b).query(a)[0].max(), cKDTree(a).query(b)[0].max()))


def plan_rows(data: Path, work: Path, km: int, limit_mb: float | None) -> None:
    """Corner to corner across the ``km`` mosaic with a cold tile-statistics cache, then
    another start and goal with it warm; on the small mosaics, the whole-map planner too."""
    import numpy as np

    folder = build_mosaic(data / TILE, work / f"{km}km", km, False)
    cache = work / f"cache_plan_{km}km"
    shutil.rmtree(cache, ignore_errors=True)
    ends = _ends(folder, km)
    paths = {}
    runs = [("corner to corner", "cold tile cache", True),
            ("second plan, other corners", "prepared", True),
            ("second plan, other corners", "prepared, per-tile grids off", False)]
    for label, cache_state, grids in runs:
        if cache_state == "prepared" and grids:
            r = measure("prepare", SRC=str(folder), CACHE=str(cache))
            print(f"| {km} km | prepare (serial) | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | "
                  f"{r['rss_mb']:.0f} | {r['note']} |", flush=True)
        out = work / (f"path_{km}km_{label.split(',')[0].replace(' ', '_')}"
                      f"{'' if grids else '_nogrids'}.npy")
        out.unlink(missing_ok=True)
        r = measure("plan", SRC=str(folder), CACHE=str(cache), ENDS=ends[label], OUT=str(out),
                    LIMIT_MB=limit_mb, FORCE=False, PARAMS=FIRST_PATH, GRIDS=grids)
        note = r["note"]
        if not grids and out.is_file() and paths[label][0].is_file():
            note += f"; {path_gap(np.load(paths[label][0]), np.load(out)):.2f} m from the " \
                    "path with the grids"
        print(f"| {km} km | {label} ({cache_state}) | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | "
              f"{r['rss_mb']:.0f} | {note} |", flush=True)
        paths.setdefault(label, (out, r))
    if km > 5:
        return
    out = work / f"path_{km}km_whole.npy"
    out.unlink(missing_ok=True)
    pair = ends["corner to corner"]
    r = measure("whole", SRC=str(folder), ENDS=pair, OUT=str(out), PARAMS=FIRST_PATH)
    mine, _ = paths["corner to corner"]
    note = r["note"]
    if out.is_file() and mine.is_file():
        gap = path_gap(np.load(mine), np.load(out))
        note += f"; the two paths are at most {gap:.2f} m apart"
    print(f"| {km} km | corner to corner, whole-map planner | {r['wall_s']:.1f} | "
          f"{r['cpu_s']:.1f} | {r['rss_mb']:.0f} | {note} |", flush=True)


if __name__ == "__main__":
    main()
