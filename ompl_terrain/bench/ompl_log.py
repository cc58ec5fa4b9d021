"""OMPL benchmark logs of a campaign, and the Planner Arena database built from them.

One log per scenario variant (an OMPL "experiment"), in the exact text format of OMPL's
``Benchmark::saveResultsToStream`` (``src/ompl/tools/benchmark/src/Benchmark.cpp``): header,
experiment properties, host, date, setup and CPU blocks, seed, time and memory limits, run
count, the PlannerStatus enum, then per planner its common properties (settings), the sorted
per-run property names with their SQL types, one line of ``"; "``-terminated values per run,
and ``.``. ``ompl.tools.Benchmark`` itself runs every planner serially in one process and,
in the 2.0.1 wheel, drops properties a Python post-run event adds (it receives a copy of the
run's properties), so the campaign writes the format itself from its records.

:func:`build_planner_arena_db` then runs OMPL's own ``readBenchmarkLog`` (and
``computeViews``, as ``ompl_benchmark_statistics.py`` does) to make ``planner_arena.db``,
which loads in Planner Arena unchanged.

Per-run properties (OMPL's standard names first; "—" where OMPL has no such property):

=================================  ======================================================
``time REAL``                      planner compute time (s)
``memory REAL``                    peak resident memory of the worker process during the run (MB)
``status ENUM``                    OMPL PlannerStatus (7 "Crash" for a run that errored)
``solved BOOLEAN``                 **checked** success: drivable (an exact solution whose
                                   re-simulation is valid and ends in the goal region, and
                                   whose trajectory passed the closed-loop check; with
                                   smoothing off, the found path)
``found BOOLEAN``                  the re-simulated path ends in the goal region
``drivable BOOLEAN``               its trajectory passed the closed-loop check
``approximate solution BOOLEAN``   the planner returned an approximate solution
``solution difference REAL``       distance of an approximate solution from the goal (0 exact)
``solution length REAL``           OMPL's control-path length: the sum of control durations (s)
``solution clearance REAL``        OMPL's geometric clearance of the path
``solution segments INTEGER``      number of controls of the path
``correct solution BOOLEAN``       OMPL's ``PathControl::check()`` of the path
``valid segment fraction REAL``    the motion validator's valid-motion fraction
``graph states INTEGER``           planner data vertices
``graph motions INTEGER``          planner data edges
``planner_solved BOOLEAN``         the planner itself claimed an exact solution (OMPL's solved)
``travel_time REAL``               re-simulated travel time of the path (s)
``planner_travel_time REAL``       travel time the planner reports (s)
``path_length_2d REAL``            horizontal length of the re-simulated path (m)
``path_length_3d REAL``            length over the terrain surface (m)
``max_pitch_up REAL``              largest body pitch uphill along travel, four wheels (deg)
``max_pitch_down REAL``            largest body pitch downhill along travel, signed (deg, <= 0)
``max_roll REAL``                  largest |body roll| over the four wheels (deg)
``max_lateral_accel REAL``         largest |v² κ| (m/s²)
``min_traction_margin REAL``       smallest 1 - tyre force / μN (traction limit on)
``min_wheel_load REAL``            smallest wheel normal force / equal share (load transfer)
``min_clearance REAL``             least distance body - obstacle or invalid cell (m)
``goal_distance REAL``             distance of the re-simulated end from the goal centre (m)
``resim_valid BOOLEAN``            the path re-simulated without collision, stall or slope breach
``resim_max_deviation REAL``       largest planner-vs-re-simulation position difference (m)
``expanded_nodes INTEGER``         nodes expanded (Hybrid-A* only)
``seed INTEGER``                   the run's random seed
``run_index INTEGER``              the run's index (0-based) within its planner
``time_limit REAL``                the run's time limit (s)
``wall_time REAL``                 wall-clock time of the whole run in the worker (s)
``attempts INTEGER``               attempts it took (2 when its first worker died)
=================================  ======================================================

A planner whose runs recorded their improvements (Hybrid-A*'s anytime mode: its
``solutions``) also gets OMPL's progress block, ``best cost REAL`` (travel time, s) against
``time REAL`` (s since ``solve`` began), which ``readBenchmarkLog`` loads into the Planner
Arena ``progress`` table.
"""

from __future__ import annotations

import contextlib
import io
import math
import re
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ompl_terrain.bench.campaign import experiment_name
from ompl_terrain.bench.store import ResultStore

LOG_DIR = "ompl"
ARENA_DB = "planner_arena.db"
#: OMPL's PlannerStatus strings by code (what ``PlannerStatus(i).asString()`` gives in the
#: 2.0.1 wheel; ABORT and INFEASIBLE print as "Unknown status" there).
STATUS_STRINGS = ("Unknown status", "Invalid start", "Invalid goal", "Unrecognized goal type",
                  "Timeout", "Approximate solution", "Exact solution", "Crash",
                  "Unknown status", "Unknown status")

#: (property "name TYPE", record key or callable, kind)
_PROPERTIES: tuple[tuple[str, Any, str], ...] = (
    ("time REAL", "compute_time_s", "real"),
    ("memory REAL", "peak_memory_mb", "real"),
    ("status ENUM", "status_code", "int"),
    ("solved BOOLEAN", "success", "bool"),
    ("found BOOLEAN", "found", "bool"),
    ("drivable BOOLEAN", "drivable", "bool"),
    ("approximate solution BOOLEAN", "approximate_solution", "bool"),
    ("solution difference REAL", "solution_difference", "real"),
    ("solution length REAL", "solution_length", "real"),
    ("solution clearance REAL", "solution_clearance", "real"),
    ("solution segments INTEGER", "n_controls", "int"),
    ("correct solution BOOLEAN", "correct_solution", "bool"),
    ("valid segment fraction REAL", "valid_segment_fraction", "real"),
    ("graph states INTEGER", "graph_vertices", "int"),
    ("graph motions INTEGER", "graph_edges", "int"),
    ("planner_solved BOOLEAN", "planner_solved", "bool"),
    ("travel_time REAL", "travel_time_s", "real"),
    ("planner_travel_time REAL", "planner_travel_time_s", "real"),
    ("path_length_2d REAL", "path_length_2d_m", "real"),
    ("path_length_3d REAL", "path_length_3d_m", "real"),
    ("max_pitch_up REAL", "max_pitch_up_deg", "real"),
    ("max_pitch_down REAL", "max_pitch_down_deg", "real"),
    ("max_roll REAL", "max_roll_deg", "real"),
    ("max_lateral_accel REAL", "max_lateral_accel_m_s2", "real"),
    ("min_traction_margin REAL", "min_traction_margin", "real"),
    ("min_wheel_load REAL", "min_wheel_load_fraction", "real"),
    ("min_clearance REAL", "min_clearance_m", "real"),
    ("trajectory_time REAL", "trajectory_travel_time_s", "real"),
    ("tracking_passed BOOLEAN", "tracking_passed", "bool"),
    ("tracking_max_cross_track REAL", "max_cross_track_m", "real"),
    ("goal_distance REAL", "goal_distance_m", "real"),
    ("resim_valid BOOLEAN", "valid", "bool"),
    ("resim_max_deviation REAL", "max_deviation_m", "real"),
    ("expanded_nodes INTEGER", "expanded_nodes", "int"),
    ("seed INTEGER", "seed", "int"),
    ("run_index INTEGER", "run_index", "int"),
    ("time_limit REAL", "time_limit_s", "real"),
    ("wall_time REAL", "wall_time_s", "real"),
    ("attempts INTEGER", "attempts", "int"),
)
#: Properties every run line has, even a run that errored before planning.
_ALWAYS = {"time REAL", "memory REAL", "status ENUM", "solved BOOLEAN", "seed INTEGER",
           "run_index INTEGER", "time_limit REAL", "attempts INTEGER", "planner_solved BOOLEAN"}


def _fmt(value: Any, kind: str) -> str:
    if value is None:
        return ""
    if kind == "bool":
        return "1" if value else "0"
    if kind == "int":
        try:
            return str(int(value))
        except (TypeError, ValueError):
            return ""
    try:
        f = float(value)
    except (TypeError, ValueError):
        return ""
    if math.isnan(f):
        return "nan"
    if math.isinf(f):
        return "inf"
    return format(f, ".10g")


def _token(text: str) -> str:
    """One whitespace-free token (OMPL's parser reads names and hosts as the last word)."""
    return re.sub(r"\s+", "_", str(text).strip()) or "UNKNOWN"


def _setup_text(meta: dict[str, str], scenario: str, variant: str, spec_text: str,
                spec_path: str) -> str:
    lines = [f"ompl_terrain benchmark campaign {meta.get('name', '?')} "
             f"(id {meta.get('fingerprint', '?')[:16]})",
             f"scenario {scenario}, variant {variant}, from {spec_path}",
             "--- scenario file ---"]
    lines += [("  " + ln) if ln.startswith("|>>>") else ln for ln in spec_text.splitlines()]
    return "\n".join(lines) + "\n"


def planner_log_name(registry_name: str, ompl_name: str | None) -> str:
    """OMPL's planner name in logs: ``control_<OMPL name>`` (``control_RRT`` ...)."""
    return "control_" + _token(ompl_name or registry_name)


def experiment_log(meta: dict[str, str], specs: list, records: list[dict[str, Any]]) -> str:
    """The OMPL log text of one experiment (one scenario variant): its specs and records."""
    first = specs[0]
    by_id = {r["run_id"]: r for r in records}
    planners: list[str] = []
    for s in specs:
        if s.planner not in planners:
            planners.append(s.planner)
    ompl_names = {}
    for p in planners:
        names = [by_id[s.run_id].get("ompl_planner") for s in specs
                 if s.planner == p and s.run_id in by_id]
        ompl_names[p] = next((n for n in names if n), None)
    log_names: dict[str, str] = {}
    for p in planners:
        name = planner_log_name(p, ompl_names[p])
        if name in log_names.values():  # two registry names of one OMPL planner
            name = planner_log_name(p, p)
        log_names[p] = name

    recorded = [by_id[s.run_id] for s in specs if s.run_id in by_id]
    starts = [r["started_at"] for r in recorded if r.get("started_at")]
    start = min(starts) if starts else float(meta.get("created_at", time.time()))
    hosts = sorted({r.get("host") for r in recorded if r.get("host")})
    host = hosts[0] if len(hosts) == 1 else (f"{len(hosts)}_hosts" if hosts
                                             else meta.get("host", "UNKNOWN"))
    total = sum(float(r.get("wall_time_s") or 0.0) for r in recorded)
    max_time = max(s.time_limit_s for s in specs)
    mem = first.memory_limit_mb or 0.0
    runs_per_planner = max(sum(1 for s in specs if s.planner == p) for p in planners)
    exp_props = {
        "campaign VARCHAR(128)": _token(meta.get("name", "")),
        "campaign_id VARCHAR(64)": meta.get("fingerprint", ""),
        "scenario VARCHAR(128)": _token(first.scenario),
        "variant VARCHAR(128)": _token(first.variant),
        "scenario_sha256 VARCHAR(64)": first.scenario_sha256,
    }
    out = io.StringIO()
    w = out.write
    import json

    version = json.loads(meta.get("versions", "{}")).get("ompl", "unknown")
    w(f"OMPL version {version}\n")
    w(f"Experiment {experiment_name(first.scenario, first.variant)}\n")
    w(f"{len(exp_props)} experiment properties\n")
    for k in sorted(exp_props):
        w(f"{k} = {exp_props[k]}\n")
    w(f"Running on {_token(host)}\n")
    w(f"Starting at {time.strftime('%Y-%m-%d %H:%M:%S', time.localtime(start))}\n")
    w("<<<|\n" + _setup_text(meta, first.scenario, first.variant, first.scenario_text,
                             first.scenario_path) + "|>>>\n")
    cpu = meta.get("cpu_info", "") or "\n"
    w("<<<|\n" + cpu + ("" if cpu.endswith("\n") else "\n") + "|>>>\n")
    w(f"{first.seed} is the random seed\n")
    w(f"{_fmt(max_time, 'real')} seconds per run\n")
    w(f"{_fmt(mem, 'real')} MB per run\n")
    w(f"{runs_per_planner} runs per planner\n")
    w(f"{_fmt(total, 'real')} seconds spent to collect the data\n")
    w("1 enum type\n")
    w("status|" + "|".join(STATUS_STRINGS) + "\n")
    w(f"{len(planners)} planners\n")
    for p in planners:
        runs = [by_id[s.run_id] for s in specs if s.planner == p and s.run_id in by_id]
        w(log_names[p] + "\n")
        settings: dict[str, str] = {}
        for r in runs:
            if r.get("planner_settings"):
                settings = r["planner_settings"]
                break
        w(f"{len(settings)} common properties\n")
        for k in sorted(settings):
            w(f"{_token(k)} = {settings[k]}\n")
        rows = []
        seen: set[str] = set()
        for r in runs:
            row = {}
            for prop, key, kind in _PROPERTIES:
                v = r.get(key)
                if v is not None or prop in _ALWAYS:
                    row[prop] = _fmt(v, kind)
                    seen.add(prop)
            rows.append(row)
        props = sorted(seen)
        w(f"{len(props)} properties for each run\n")
        for prop in props:
            w(prop + "\n")
        w(f"{len(rows)} runs\n")
        for row in rows:
            w("".join(f"{row.get(prop, '')}; " for prop in props) + "\n")
        progress = [(r.get("stats") or {}).get("solutions") for r in runs]
        if any(progress):
            # OMPL's progress block (Benchmark.cpp): property names sorted, then per run
            # "v1,v2,;" per time point; here the anytime mode's best cost over time.
            w("2 progress properties for each run\nbest cost REAL\ntime REAL\n")
            w(f"{len(runs)} runs\n")
            for points in progress:
                w("".join(f"{_fmt(pt['travel_time_s'], 'real')},{_fmt(pt['elapsed_s'], 'real')},;"
                          for pt in points or []) + "\n")
        w(".\n")
    return out.getvalue()


def write_ompl_logs(out_dir: str | Path) -> list[Path]:
    """Write ``DIR/ompl/<experiment>.log`` for every scenario variant of the campaign in
    ``DIR`` (recorded runs only; experiments without any are skipped). Returns the paths."""
    out_dir = Path(out_dir)
    with ResultStore(out_dir) as store:
        meta = store.meta()
        specs = store.specs()
        records = store.records()
    log_dir = out_dir / LOG_DIR
    log_dir.mkdir(exist_ok=True)
    recorded = {r["run_id"] for r in records}
    groups: dict[tuple[str, str], list] = {}
    for s in specs:
        groups.setdefault((s.scenario, s.variant), []).append(s)
    written = []
    for (scenario, variant), group in groups.items():
        if not any(s.run_id in recorded for s in group):
            continue
        text = experiment_log(meta, group, [r for r in records
                                            if (r["scenario"], r["variant"]) ==
                                            (scenario, variant)])
        name = experiment_name(scenario, variant).replace("/", "--")
        path = log_dir / f"{name}.log"
        tmp = path.with_suffix(".log.tmp")
        tmp.write_text(text)
        tmp.replace(path)
        written.append(path)
    keep = {p.name for p in written}
    for old in log_dir.glob("*.log"):
        if old.name not in keep:
            old.unlink()
    return written


def build_planner_arena_db(logs: Iterable[str | Path], db_path: str | Path) -> Path:
    """``readBenchmarkLog`` (OMPL's own converter) + ``computeViews`` into a fresh
    ``db_path``, as ``ompl_benchmark_statistics.py -d db_path logs...`` does."""
    from ompl.tools import computeViews, readBenchmarkLog

    db_path = Path(db_path)
    tmp = db_path.with_suffix(".db.tmp")
    if tmp.exists():
        tmp.unlink()
    logs = [str(p) for p in logs]
    with contextlib.redirect_stdout(io.StringIO()):  # it prints a line per log and planner
        readBenchmarkLog(str(tmp), logs, False)
        computeViews(str(tmp), False)
    tmp.replace(db_path)
    return db_path


def export_ompl(out_dir: str | Path) -> tuple[list[Path], Path | None]:
    """The OMPL logs of the campaign in ``out_dir`` and its ``planner_arena.db``."""
    logs = write_ompl_logs(out_dir)
    if not logs:
        return [], None
    return logs, build_planner_arena_db(logs, Path(out_dir) / ARENA_DB)
