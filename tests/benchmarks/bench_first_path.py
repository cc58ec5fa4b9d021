#!/usr/bin/env python
"""The default Hybrid-A* scheme, old checkout against this one: CPU to the first path and to
the whole plan, first and final travel times and path length, on every bundled scenario,
the real-data examples, ``slovenia_hill`` corner to corner and PythonRobotics' hybrid A*
demo, interleaved, each plan in its own process; PythonRobotics itself beside them.

Run: ``OMPL_TERRAIN_DATA=/work/shared/data python tests/benchmarks/bench_first_path.py
OLD_CHECKOUT [--rounds 3] [--cases bundled,examples,slovenia,pythonrobotics]
[--pythonrobotics DIR]``, where ``OLD_CHECKOUT`` is a worktree of the code to compare
against (``git worktree add --detach /tmp/old main``) and ``DIR`` a checkout of
PythonRobotics (the folder holding ``PathPlanning/`` and ``utils/``; never committed here).
Without ``DIR`` its column is left out; without ``OMPL_TERRAIN_DATA`` the real maps are.

Every plan uses each side's planner defaults plus the scenario's own
``[planners.hybrid_astar]`` table, seed 1 and a 600 s limit that none reaches: each scheme
runs its searches to their end, so the figures do not depend on the machine's speed. CPU
is ``time.process_time()`` of the worker process after a warm-up plan on another map (the
kernels loaded, no heuristic grid cached): "first" is the first path's ``cpu_s`` in the
stats (the grids included), "plan" all of ``plan()`` (every anytime step and the
re-simulation, smoothing off). Medians over the rounds, and new/old ratios.

PythonRobotics' demo, recreated (``pythonrobotics_problem``): 61 x 61 m, walls at x = 20 m
(y < 40) and x = 40 m (y > 20), start (10, 10, 90 deg), goal (50, 50, -90 deg) within 2 m
and 15 deg; a flat DTM at 0.5 m with 0.5 m thick, 2 m tall walls in the DSM; its car
(``car.py``): wheelbase 3 m, body 4.3 x 2.0 m with 1 m behind the rear axle, steering
0.6 rad, the centre of gravity mid-wheelbase. The map's edge stands for its boundary walls.
PythonRobotics runs ``hybrid_a_star_planning`` with the demo's own settings (2 m grid, 15 deg
yaw bins, heuristic weight 5); its length is the sum of its path's 0.1 m steps. For our
planner the demo also reports the first path's length, from a second plan with
``anytime = false`` (the first search alone).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
NEW = HERE.parent.parent
sys.path.insert(0, str(HERE))
from bench_search_kernel import cpu_model  # noqa: E402

LIMIT_S = 600.0
PR_WALL_HEIGHT_M = 2.0


def _api():
    """``(TerrainProblem, plan, load_scenario)`` of whichever checkout PYTHONPATH names: this
    layout, or the flat one of 751021c (the code before issue 38, before the packages were
    split; its ``load_scenario`` finds ``examples/NAME`` by path)."""
    try:
        from ompl_terrain.ompl_glue.problem import TerrainProblem
        from ompl_terrain.run.plan import plan
        from ompl_terrain.scenario.files import load_scenario
    except ModuleNotFoundError:
        from ompl_terrain.planning import plan
        from ompl_terrain.problem import TerrainProblem

        from ompl_terrain.scenario import bundled_dir
        from ompl_terrain.scenario import load_scenario as load_flat

        def load_scenario(name: str):
            path = bundled_dir() / f"{name}.toml"
            return load_flat(path if path.is_file() else name)
    return TerrainProblem, plan, load_scenario


def pythonrobotics_problem():
    """PythonRobotics' hybrid A* demo (``PathPlanning/HybridAStar``) as a TerrainProblem."""
    from ompl_terrain.terrain.map import TerrainMap
    from ompl_terrain.vehicle.params import VehicleParams

    TerrainProblem = _api()[0]
    res_m = 0.5
    n = int(61.0 / res_m)
    centre_m = (np.arange(n) + 0.5) * res_m
    obstacle = np.zeros((n, n), bool)  # rows are y, columns x
    obstacle[centre_m < 40.0, int(20.0 / res_m)] = True
    obstacle[centre_m > 20.0, int(40.0 / res_m)] = True
    dtm = np.zeros((n, n))
    terrain = TerrainMap(dtm, obstacle, np.ones((n, n), bool), res_m,
                         surface_m=dtm + PR_WALL_HEIGHT_M * obstacle, name="pythonrobotics")
    car = VehicleParams(wheelbase_m=3.0, rear_to_cg_m=1.5, body_length_m=4.3,
                        body_width_m=2.0, body_rear_overhang_m=1.0,
                        max_steering_deg=math.degrees(0.6), track_width_m=1.6)
    return TerrainProblem(terrain, car, (10.0, 10.0, math.radians(90.0)),
                          (50.0, 50.0, math.radians(-90.0)),
                          goal_heading_tolerance_rad=math.radians(15.0))


def _problem(case: str, data: Path | None):
    """``(problem, scenario planner params)`` of a case name."""
    TerrainProblem, _, load_scenario = _api()
    kind, _, rest = case.partition(":")
    if kind == "pythonrobotics":
        return pythonrobotics_problem(), {}
    if kind == "slovenia":
        from bench_scale import _case

        terrain, vehicle, start, goal = _case("slovenia", data)
        return TerrainProblem(terrain, vehicle, start, goal), {}
    path, _, variant = rest.rpartition("/")
    scenario = load_scenario(path)
    spec = scenario.case(variant or None, planners=["hybrid_astar"])
    return scenario.problem(spec), dict(spec.planners[0].params)


def _warm_up() -> None:
    """One plan on a small flat map of its own: the kernels load, no grid of a case caches."""
    from ompl_terrain.terrain.map import TerrainMap

    TerrainProblem, plan, _ = _api()

    n = 40
    flat = TerrainMap(np.zeros((n, n)), np.zeros((n, n), bool), np.ones((n, n), bool), 1.0,
                      name="warm-up")
    plan(TerrainProblem(flat, None, (8.0, 8.0, 0.0), (30.0, 30.0)), "hybrid_astar",
         time_limit_s=LIMIT_S, seed=1, smooth=False)


def run_ours(case: str, data: Path | None) -> dict:
    """One case with this process's ``ompl_terrain`` (whichever checkout PYTHONPATH names)."""
    plan = _api()[1]
    _warm_up()
    problem, params = _problem(case, data)
    t0 = time.process_time()
    result = plan(problem, "hybrid_astar", time_limit_s=LIMIT_S, seed=1,
                  planner_params=params, smooth=False)
    cpu_s = time.process_time() - t0
    stats = result.stats
    solutions = stats.get("solutions") or []
    out = {"status": result.status, "plan_cpu_s": cpu_s,
           "first_cpu_s": solutions[0]["cpu_s"] if solutions else None,
           "first_travel_s": solutions[0]["travel_time_s"] if solutions else None,
           "travel_s": result.resim_travel_time_s, "length_m": result.path_length_2d_m,
           "steps": [(s["heuristic"], s["weight"], round(s["cpu_s"], 3),
                      round(s["travel_time_s"], 3)) for s in solutions],
           "bound": stats.get("suboptimality_bound"),
           "expanded": stats.get("anytime_expanded_nodes", result.expanded_nodes)}
    if case.startswith("pythonrobotics"):
        first = plan(problem, "hybrid_astar", time_limit_s=LIMIT_S, seed=1,
                     planner_params={**params, "anytime": False}, smooth=False)
        out["first_length_m"] = first.path_length_2d_m
    return out


def run_pythonrobotics(folder: Path) -> dict:
    """PythonRobotics' own demo (its ``main()`` without the plots): CPU and path length."""
    sys.path[:0] = [str(folder / "PathPlanning" / "HybridAStar"), str(folder / "PathPlanning"),
                    str(folder)]
    import hybrid_a_star as pr  # the fetched checkout's module

    pr.show_animation = False
    ox, oy = [], []
    for i in range(60):
        ox.append(i), oy.append(0.0)
        ox.append(60.0), oy.append(i)
    for i in range(61):
        ox.append(i), oy.append(60.0)
        ox.append(0.0), oy.append(i)
    for i in range(40):
        ox.append(20.0), oy.append(i)
        ox.append(40.0), oy.append(60.0 - i)
    start = [10.0, 10.0, math.radians(90.0)]
    goal = [50.0, 50.0, math.radians(-90.0)]
    t0 = time.process_time()
    path = pr.hybrid_a_star_planning(start, goal, ox, oy, pr.XY_GRID_RESOLUTION,
                                     pr.YAW_GRID_RESOLUTION)
    cpu_s = time.process_time() - t0
    length_m = float(np.hypot(np.diff(path.x_list), np.diff(path.y_list)).sum())
    return {"status": "exact" if path.x_list else "none", "plan_cpu_s": cpu_s,
            "first_cpu_s": cpu_s, "length_m": length_m, "first_length_m": length_m}


def _worker(side: str, case: str, checkout: Path | None) -> dict:
    """Run one measurement in a fresh process: ``side`` is "old", "new" or "pythonrobotics"."""
    env = dict(os.environ)
    if side != "pythonrobotics":
        env["PYTHONPATH"] = str(checkout)
    target = f"pythonrobotics={checkout}" if side == "pythonrobotics" else case
    proc = subprocess.run([sys.executable, __file__, "--worker", target], env=env,
                          capture_output=True, text=True, timeout=LIMIT_S * 4)
    if proc.returncode != 0:
        return {"status": "error: " + " ".join(proc.stderr.strip().splitlines()[-1:])}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _cases(groups: list[str], data: Path | None) -> list[str]:
    from ompl_terrain.scenario.files import bundled_scenarios, load_scenario

    out = []
    if "bundled" in groups:
        for name in bundled_scenarios():
            scenario = load_scenario(name)
            if "terrain" not in scenario.raw:
                continue  # (a campaign file)
            out += [f"bundled:{name}/{case.variant}"
                    for case in scenario.cases(planners=["hybrid_astar"])]
    if "examples" in groups and data is not None:
        out += [f"example:{name}/{case.variant}" for name in bundled_scenarios("examples")
                for case in load_scenario(name).cases(planners=["hybrid_astar"])]
    if "slovenia" in groups and data is not None:
        out.append("slovenia:corner-to-corner")
    if "pythonrobotics" in groups:
        out.append("pythonrobotics:demo")
    return out


def _median(rows: list[dict], key: str) -> float | None:
    values = [r[key] for r in rows if r.get(key) is not None]
    return statistics.median(values) if values else None


def _fmt(value: float | None, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("old", nargs="?", type=Path, help="checkout of the code to compare")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--cases", default="bundled,examples,slovenia,pythonrobotics")
    parser.add_argument("--skip", default="", help="comma-separated parts of case names to "
                        "leave out (hill-torque-sweep/low-torque: 20-40 s of CPU a side)")
    parser.add_argument("--pythonrobotics", type=Path, help="a PythonRobotics checkout")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args()
    data_env = os.environ.get("OMPL_TERRAIN_DATA")
    data = Path(data_env) if data_env and Path(data_env).is_dir() else None
    if args.worker:
        if args.worker.startswith("pythonrobotics="):
            result = run_pythonrobotics(Path(args.worker.split("=", 1)[1]))
        else:
            result = run_ours(args.worker, data)
        print(json.dumps(result))
        return 0
    if args.old is None:
        parser.error("give the old checkout")
    sides = {"old": args.old.resolve(), "new": NEW}
    skip = [part for part in args.skip.split(",") if part]
    cases = [c for c in _cases(args.cases.split(","), data) if not any(p in c for p in skip)]
    print(f"cpu: {cpu_model()}; {args.rounds} interleaved rounds; load {os.getloadavg()}",
          flush=True)
    rows: dict[tuple[str, str], list[dict]] = {}
    for round_ in range(args.rounds):
        for case in cases:
            for side, checkout in sides.items():
                r = _worker(side, case, checkout)
                rows.setdefault((case, side), []).append(r)
                print(f"round {round_ + 1} {case} {side}: {json.dumps(r)}", flush=True)
            if case.startswith("pythonrobotics") and args.pythonrobotics is not None:
                r = _worker("pythonrobotics", case, args.pythonrobotics.resolve())
                rows.setdefault((case, "pythonrobotics"), []).append(r)
                print(f"round {round_ + 1} {case} pythonrobotics: {json.dumps(r)}",
                      flush=True)
    print(f"\ncpu: {cpu_model()}; medians of {args.rounds} rounds; load {os.getloadavg()}")
    print("| case | side | status | first path CPU (s) | plan CPU (s) | first travel (s) "
          "| final travel (s) | length (m) | new/old first CPU | new/old plan CPU |\n"
          "|---|---|---|---|---|---|---|---|---|---|")
    for case in cases:
        old = rows[(case, "old")]
        for side in ("old", "new", "pythonrobotics"):
            got = rows.get((case, side))
            if got is None:
                continue
            ratios = ["", ""]
            if side == "new":
                for k, key in enumerate(("first_cpu_s", "plan_cpu_s")):
                    # Each round's two runs are neighbours in time: the median of their
                    # ratios cancels the host's drift.
                    pairs = [n[key] / o[key] for n, o in zip(got, old, strict=True)
                             if n.get(key) and o.get(key)]
                    ratios[k] = _fmt(statistics.median(pairs), 3) if pairs else "-"
            if side == "pythonrobotics":
                ours = _median(rows[(case, "new")], "first_cpu_s")
                theirs = _median(got, "first_cpu_s")
                ratios[0] = f"new/PR {_fmt(ours / theirs, 3)}" if ours and theirs else "-"
            length = _fmt(_median(got, "length_m"), 1)
            if _median(got, "first_length_m") is not None and side != "pythonrobotics":
                length = f"{_fmt(_median(got, 'first_length_m'), 1)} -> {length}"
            print(f"| {case} | {side} | {got[-1].get('status')} | "
                  f"{_fmt(_median(got, 'first_cpu_s'), 3)} | {_fmt(_median(got, 'plan_cpu_s'))} "
                  f"| {_fmt(_median(got, 'first_travel_s'))} | {_fmt(_median(got, 'travel_s'))} "
                  f"| {length} | {ratios[0]} | {ratios[1]} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
