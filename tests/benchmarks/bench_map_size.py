#!/usr/bin/env python
"""Does the search kernel's rate fall with the map's size? The same terrain, start and goal
in maps of growing size, so that only the state table's spread changes.

Run: ``OMPL_TERRAIN_DATA=../shared/data python tests/benchmarks/bench_map_size.py
[--tiles 1,4,8] [--seconds 6] [--repeats 3]``. The 250 m crop of ``slovenia_hill`` is mirrored
into ``n x n`` tiles (its start and goal stay in the first tile); a plain eq. 16 search
(paper mode, the default vehicle) runs for ``--seconds`` of kernel time from the same start,
and the expanded nodes per second of kernel time and the search's bytes per stored node are
printed per run. Comparing different maps (the quarry against a real 1 km crop) mixes in how
much envelope work each terrain's nodes take.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_scale  # noqa: E402
from bench_search_kernel import cpu_model  # noqa: E402

from ompl_terrain.planners.search import HybridAStarSearch, SearchConfig  # noqa: E402
from ompl_terrain.terrain.map import TerrainMap  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tiles", default="1,4,8")
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    data = Path(os.environ.get("OMPL_TERRAIN_DATA", ""))
    if not (data / "slovenia_hill").is_dir():
        raise SystemExit("set OMPL_TERRAIN_DATA to the shared data folder")
    crop, vehicle, start, goal = bench_scale._case("crop250", data)
    config = SearchConfig(heuristic="eq16", dynamics="paper", fallback_integrated=False)
    print(f"cpu: {cpu_model()}; {args.seconds:g} s searches from {start[:2]} to {goal}")
    print("| map | runs | expanded nodes/s (median) | bytes per stored node (median) |")
    print("|---|---|---|---|")
    for n in (int(k) for k in args.tiles.split(",")):
        z = np.ascontiguousarray(bench_scale._tiled(crop.elevation_m, n))
        terrain = TerrainMap(z, np.zeros(z.shape, bool), np.ones(z.shape, bool), 1.0)
        HybridAStarSearch(terrain, vehicle, start, start[:2], config=config).run()  # warm-up
        rates, per_node = [], []
        for _ in range(args.repeats):
            search = HybridAStarSearch(terrain, vehicle, start, goal, config=config)
            t0 = time.perf_counter()
            search.run(should_stop=lambda t0=t0: time.perf_counter() - t0 > args.seconds)
            st = search.statistics()
            rates.append(st["expanded_nodes"] / search.search_time_s)
            per_node.append(st["search_memory_bytes"] / max(st["stored_nodes"], 1))
        print(f"| {z.shape[0]} x {z.shape[1]} | {args.repeats} | "
              f"{statistics.median(rates) / 1e3:.0f} k | {statistics.median(per_node):.1f} |",
              flush=True)


if __name__ == "__main__":
    main()
