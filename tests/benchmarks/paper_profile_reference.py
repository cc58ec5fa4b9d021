"""Record what Hybrid-A* returns on every bundled scenario with the paper's vehicle model.

Run with any checkout on ``PYTHONPATH``: before the vehicle envelope the default vehicle *is*
the paper's model; after it, ``VehicleParams.paper()`` (``profile = "paper"``) is meant to give
the same results bit for bit. ``tests/data/paper_profile_reference.json`` was written by this
script from commit abea762 (the last commit before the envelope):

    PYTHONPATH=<checkout of abea762> python tests/benchmarks/paper_profile_reference.py \
        --out tests/data/paper_profile_reference.json

and ``tests/test_envelope_paper_profile.py`` compares today's code against it, with tolerances
(the hashes differ across CPUs and library builds). To check two codes bit for bit, run this
script on both, on one machine, and compare the outputs whole.

``--vehicle default`` keeps each scenario's own vehicle (today's default profile) instead of
the paper's, and ``--all-scenarios`` runs every bundled scenario (those of
``ompl_terrain/scenarios/`` with a ``[terrain]`` table) instead of the four above. Together
they check that a refactoring leaves the default vehicle's results unchanged: run both
checkouts on the same machine and compare::

    PYTHONPATH=<old checkout> python tests/benchmarks/paper_profile_reference.py \
        --vehicle default --all-scenarios --out /tmp/old.json
    python tests/benchmarks/paper_profile_reference.py \
        --vehicle default --all-scenarios --out /tmp/new.json

(the ``module`` entry names the checkout; every case must match).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

CASES = ("smoke", "quarry-floor-to-rim", "two-pits-passage", "hill-torque-sweep")


def paper_vehicle(vehicle):
    """The paper's model in whichever code is imported."""
    return vehicle.replace(profile="paper") if hasattr(type(vehicle), "paper") else vehicle


def run_case(name: str, variant: str, time_limit_s: float = 300.0,
             vehicle: str = "paper") -> dict:
    """One Hybrid-A* run; ``vehicle`` is ``"paper"`` (the paper's model) or ``"default"`` (the
    scenario's own vehicle, unchanged)."""
    import ompl_terrain as ot

    scenario = ot.load_scenario(name)
    case = scenario.case(variant, planners=["hybrid_astar"])
    if vehicle == "paper":
        case = dataclasses.replace(case, vehicle=paper_vehicle(case.vehicle))
    # The Hybrid-A*'s defaults when the reference was recorded (the momentum guidance, one
    # unweighted search), under the scenario's own settings.
    params = {"heuristic": "momentum", "anytime": False, "weight": 1.0,
              **case.planners[0].params}
    result = ot.plan(scenario.problem(case), "hybrid_astar", time_limit_s=time_limit_s,
                     seed=1, planner_params=params)
    path = result.path_array()
    return {
        "status": result.status,
        "travel_time_s": result.travel_time_s,
        "resim_travel_time_s": result.resim_travel_time_s,
        "expanded_nodes": result.expanded_nodes,
        "n_controls": result.n_controls,
        # The path itself (columns t, x, y, z, yaw, v, steer, torque), for comparisons with a
        # tolerance on any machine, and its bytes' hash, for a bit-for-bit comparison of two
        # codes run on one machine.
        "path": None if path is None else path.tolist(),
        "path_sha256": None if path is None else hashlib.sha256(
            np.ascontiguousarray(path).tobytes()).hexdigest(),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--vehicle", choices=("paper", "default"), default="paper",
                        help="the paper's vehicle model (default) or each scenario's own vehicle")
    parser.add_argument("--all-scenarios", action="store_true",
                        help="every bundled scenario instead of the four paper cases")
    args = parser.parse_args(argv)
    import ompl_terrain as ot
    try:
        from ompl_terrain.scenario.files import bundled_scenarios
    except ImportError:  # a checkout from before the package layout (e.g. abea762)
        from ompl_terrain.scenario import bundled_scenarios

    names = sorted(bundled_scenarios()) if args.all_scenarios else CASES
    out = {"module": ot.__file__, "vehicle": args.vehicle, "cases": {}}
    for name in names:
        for variant in ot.load_scenario(name).variant_names():
            key = f"{name}/{variant}"
            out["cases"][key] = run_case(name, variant, vehicle=args.vehicle)
            print(key, {k: v for k, v in out["cases"][key].items() if k != "path"},
                  file=sys.stderr)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
