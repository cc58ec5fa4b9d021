"""Benchmark campaigns: expansion, the bench command, SQLite rows, OMPL logs, resume, bad input.

Small on purpose: the smoke scenario, two planners, two runs, 2 s limits, two local workers.
"""

from __future__ import annotations

import contextlib
import io
import re
import shutil
import socket
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from ompl_terrain.bench.campaign import BenchError, Campaign, RunSpec
from ompl_terrain.bench.ompl_log import STATUS_STRINGS
from ompl_terrain.cli.main import main
from ompl_terrain.scenario.files import bundled_dir

SMOKE = ["smoke", "--planners", "hybrid_astar,rrt", "--runs", "2", "--time-limit", "2"]


def bench(*args: str) -> tuple[int, str, str]:
    """``ompl-terrain bench ...`` in-process: (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["bench", *args])
    return rc, out.getvalue(), err.getvalue()


def rows(out_dir: Path) -> list[sqlite3.Row]:
    conn = sqlite3.connect(out_dir / "results.db")
    conn.row_factory = sqlite3.Row
    try:
        return conn.execute("SELECT * FROM runs ORDER BY run_id").fetchall()
    finally:
        conn.close()


def slow_scenario(folder: Path) -> Path:
    """The smoke field with a 1 cm goal: sampling planners use their whole time limit."""
    text = (bundled_dir() / "smoke.toml").read_text()
    text = text.replace('name = "smoke"', 'name = "slow-smoke"')
    text = re.sub(r"tolerance_m = [0-9.]+", "tolerance_m = 0.01", text)
    path = folder / "slow-smoke.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def smoke_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("bench") / "smoke"
    rc, stdout, stderr = bench(*SMOKE, "--workers", "2", "--out", str(out))
    assert rc == 0, stderr
    assert "recorded 4 runs" in stdout
    return out


# --- campaign definitions -------------------------------------------------------------------
def test_campaign_expands_scenarios_variants_planners_runs() -> None:
    plan = Campaign(["smoke"], planners=["hybrid_astar", "rrt"], runs=2,
                    time_limit_s=2.0).build()
    assert plan.total == 4
    assert [s.run_id for s in plan.specs] == [
        "smoke/default/hybrid_astar/0", "smoke/default/hybrid_astar/1",
        "smoke/default/rrt/0", "smoke/default/rrt/1"]
    assert [s.seed for s in plan.specs] == [1, 2, 1, 2]  # the same seeds for every planner
    assert {s.time_limit_s for s in plan.specs} == {2.0}
    spec = plan.specs[0]
    assert RunSpec.from_task(spec.to_task()) == spec
    assert "[terrain]" in spec.scenario_text and Path(spec.scenario_path).is_file()
    # Deterministic fingerprint; any change of the runs changes it.
    assert Campaign(["smoke"], planners=["hybrid_astar", "rrt"], runs=2,
                    time_limit_s=2.0).build().fingerprint == plan.fingerprint
    assert Campaign(["smoke"], planners=["hybrid_astar", "rrt"], runs=3,
                    time_limit_s=2.0).build().fingerprint != plan.fingerprint
    hill = Campaign(["hill-torque-sweep"], planners=["rrt"], runs=2, seed=7).build()
    assert hill.total == 3 * 2
    assert {s.variant for s in hill.specs} == {"low-torque", "paper-torque", "high-torque"}
    assert {s.seed for s in hill.specs} == {7, 8}
    only = Campaign(["hill-torque-sweep"], planners=["rrt"], runs=1,
                    variants=["paper-torque"]).build()
    assert [s.variant for s in only.specs] == ["paper-torque"]


def test_committed_campaign_file() -> None:
    campaign = Campaign.load("campaign-paper")
    plan = campaign.build()
    assert campaign.planners == ["hybrid_astar", "rrt", "kpiece", "est"]
    assert {s.scenario for s in plan.specs} == {"quarry-floor-to-rim", "two-pits-passage",
                                                "hill-torque-sweep"}
    assert len({s.time_limit_s for s in plan.specs}) == 1  # equal time limits
    assert plan.total == (1 + 1 + 3) * 4 * campaign.runs
    # Scenario listing does not mistake the campaign file for a scenario.
    from ompl_terrain.scenario.files import bundled_scenarios

    assert "campaign-paper" not in bundled_scenarios()


@pytest.mark.parametrize("kwargs, message", [
    ({"scenarios": ["no-such-scenario"]}, "no such scenario"),
    ({"scenarios": ["smoke"], "planners": ["warp_drive"]}, "unknown planner"),
    ({"scenarios": ["smoke"], "runs": 0}, "runs must be >= 1"),
    ({"scenarios": ["smoke"], "variants": ["nope"]}, "no scenario has variant"),
    ({"scenarios": ["smoke", "smoke"]}, "listed twice"),
])
def test_campaign_bad_input(kwargs: dict, message: str) -> None:
    with pytest.raises(BenchError, match=message):
        Campaign(**kwargs).build()


# --- the bench command ----------------------------------------------------------------------
def test_bench_writes_a_row_per_run(smoke_dir: Path) -> None:
    got = rows(smoke_dir)
    assert [r["run_id"] for r in got] == [
        "smoke/default/hybrid_astar/0", "smoke/default/hybrid_astar/1",
        "smoke/default/rrt/0", "smoke/default/rrt/1"]
    for r in got:
        assert r["status"] in ("exact", "approximate", "none", "invalid")
        assert r["seed"] == 1 + r["run_index"]
        assert r["time_limit_s"] == 2.0
        assert r["compute_time_s"] is not None and r["compute_time_s"] <= 2.0 + 1.0
        assert r["peak_memory_mb"] is not None and r["peak_memory_mb"] > 10
        assert r["attempts"] == 1
        if r["success"]:
            assert r["valid"] == 1
            assert r["travel_time_s"] > 0 and r["path_length_2d_m"] > 40.0
            assert r["path_length_3d_m"] >= r["path_length_2d_m"]
            assert r["max_roll_deg"] is not None and r["max_pitch_down_deg"] <= 0.0
            assert 0.0 < r["min_wheel_load_fraction"] <= 1.5
    hybrid = [r for r in got if r["planner"] == "hybrid_astar"]
    assert all(r["success"] for r in hybrid)  # the smoke field is easy
    assert all(r["expanded_nodes"] > 0 for r in hybrid)
    rrt = [r for r in got if r["planner"] == "rrt"]
    assert all(r["expanded_nodes"] is None and r["graph_vertices"] > 0 for r in rrt)
    for name in ("report.html", "report.md", "planner_arena.db", "ompl/smoke.log"):
        assert (smoke_dir / name).is_file(), name


def test_ompl_logs_load_with_readBenchmarkLog(smoke_dir: Path, tmp_path: Path) -> None:
    from ompl.tools import readBenchmarkLog

    logs = sorted((smoke_dir / "ompl").glob("*.log"))
    assert [p.name for p in logs] == ["smoke.log"]
    for db in (smoke_dir / "planner_arena.db", tmp_path / "again.db"):
        if not db.exists():
            with contextlib.redirect_stdout(io.StringIO()):
                readBenchmarkLog(str(db), [str(p) for p in logs], False)
        conn = sqlite3.connect(db)
        try:
            assert conn.execute("SELECT COUNT(*) FROM experiments").fetchone()[0] == 1
            assert sorted(r[0] for r in conn.execute("SELECT name FROM plannerConfigs")) == \
                ["control_HybridAStar", "control_RRT"]
            assert conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 4
            cols = {r[1] for r in conn.execute("PRAGMA table_info(runs)")}
            assert {"time", "memory", "status", "solved", "graph_states", "travel_time",
                    "path_length_2d", "path_length_3d", "max_pitch_up", "max_pitch_down",
                    "max_roll", "max_lateral_accel", "min_traction_margin", "min_wheel_load",
                    "resim_valid", "expanded_nodes", "seed", "found", "drivable",
                    "trajectory_time", "tracking_passed"} <= cols
            exp = conn.execute("SELECT name, timelimit, runcount, scenario, campaign_id "
                               "FROM experiments").fetchone()
            assert exp[:4] == ("smoke", 2.0, 2, "smoke")
            assert len(exp[4]) == 64
            solved = conn.execute(
                "SELECT plannerConfigs.name, SUM(solved), SUM(travel_time IS NOT NULL), "
                "SUM(expanded_nodes IS NOT NULL) FROM runs JOIN plannerConfigs "
                "ON plannerConfigs.id = runs.plannerid GROUP BY plannerConfigs.name "
                "ORDER BY plannerConfigs.name").fetchall()
            assert solved[0] == ("control_HybridAStar", 2, 2, 2)
            assert solved[1][0] == "control_RRT" and solved[1][3] == 0
        finally:
            conn.close()
    views = sqlite3.connect(smoke_dir / "planner_arena.db")
    try:  # computeViews ran, as ompl_benchmark_statistics.py does
        assert views.execute("SELECT COUNT(*) FROM bestPlannerConfigs").fetchone()[0] == 2
    finally:
        views.close()


_BENCHMARK_SCRIPT = textwrap.dedent("""
    import sys
    import ompl.tools as ot
    from ompl_terrain.planners.registry import make_planner
    from ompl_terrain.scenario.files import load_scenario
    problem = load_scenario("smoke").problem()
    b = ot.Benchmark(problem.simple_setup, "reference")
    b.addPlanner(make_planner("rrt", problem.space_information, problem))
    req = ot.Request()
    req.maxTime, req.maxMem, req.runCount, req.displayProgress = 0.5, 1000.0, 1, False
    req.saveConsoleOutput = False  # else it writes ompl_<host>_<date>.console into the cwd
    b.benchmark(req)
    b.saveResultsToFile(sys.argv[1])
""")

_HEADER = [r"OMPL version \S+", r"Experiment \S+", r"\d+ experiment properties",
           r"Running on \S+", r"Starting at \d{4}-\d\d-\d\d \d\d:\d\d:\d\d", r"<<<\|",
           r"\|>>>", r"<<<\|", r"\|>>>", r"\d+ is the random seed", r"[0-9.]+ seconds per run",
           r"[0-9.]+ MB per run", r"\d+ runs per planner",
           r"[0-9.e+-]+ seconds spent to collect the data", r"1 enum type", r"status\|.*",
           r"\d+ planners", r"control_\w+", r"\d+ common properties"]


def _header_lines(text: str) -> list[str]:
    """The lines of a log the header patterns match, in order (multi-line blocks skipped)."""
    lines = text.splitlines()
    out, i = [], 0
    for pattern in _HEADER:
        while i < len(lines) and not re.fullmatch(pattern, lines[i]):
            i += 1
        assert i < len(lines), f"no line matches {pattern!r}"
        out.append(lines[i])
        i += 1
    return out


def test_log_format_matches_ompl_benchmark(smoke_dir: Path, tmp_path: Path) -> None:
    """Our log has the structure of one ompl.tools.Benchmark writes, and every standard OMPL
    run column."""
    from ompl.tools import readBenchmarkLog

    ref = tmp_path / "reference.log"
    subprocess.run([sys.executable, "-c", _BENCHMARK_SCRIPT, str(ref)], check=True,
                   capture_output=True, timeout=120, cwd=tmp_path)
    ours = (smoke_dir / "ompl" / "smoke.log").read_text()
    theirs = ref.read_text()
    a, b = _header_lines(ours), _header_lines(theirs)
    enum = "status|" + "|".join(STATUS_STRINGS)
    assert a[15] == b[15] == enum
    assert ours.rstrip().endswith("\n.") and theirs.rstrip().endswith("\n.")
    db_ref, db_ours = tmp_path / "ref.db", tmp_path / "ours.db"
    with contextlib.redirect_stdout(io.StringIO()):
        readBenchmarkLog(str(db_ref), [str(ref)], False)
        readBenchmarkLog(str(db_ours), [str(smoke_dir / "ompl" / "smoke.log")], False)

    def columns(db: Path) -> set[str]:
        conn = sqlite3.connect(db)
        try:
            return {r[1] for r in conn.execute("PRAGMA table_info(runs)")}
        finally:
            conn.close()

    assert columns(db_ref) <= columns(db_ours)


def test_hybrid_astar_parameters_reach_planner_arena(smoke_dir: Path, tmp_path: Path) -> None:
    """Hybrid-A*'s parameters (every SearchConfig field, with its value) are the planner's
    common properties in the log, and OMPL's readBenchmarkLog files them in the
    ``plannerConfigs`` table Planner Arena shows (``ompl.tools.Benchmark`` cannot: the
    2.0.1 wheel's ``params()`` fails on a Python planner)."""
    import dataclasses

    from ompl.tools import readBenchmarkLog

    from ompl_terrain.planners.hybrid_astar import default_config
    from ompl_terrain.planners.search import SearchConfig

    db = tmp_path / "arena.db"
    with contextlib.redirect_stdout(io.StringIO()):
        readBenchmarkLog(str(db), [str(smoke_dir / "ompl" / "smoke.log")], False)
    conn = sqlite3.connect(db)
    try:
        configs = dict(conn.execute("SELECT name, settings FROM plannerConfigs").fetchall())
    finally:
        conn.close()
    (name,) = [n for n in configs if "HybridAStar" in n or "hybrid" in n.lower()]
    settings = configs[name]
    lines = {line.lstrip(";").split(" = ")[0]: line.lstrip(";").split(" = ", 1)[1]
             for line in settings.splitlines() if " = " in line}
    defaults = default_config()  # the planner's: SearchConfig's, its first search's weight
    for f in dataclasses.fields(SearchConfig):
        assert lines.get(f.name) == str(getattr(defaults, f.name)), (f.name, settings)


def test_resume_of_a_finished_campaign_does_nothing(smoke_dir: Path) -> None:
    before = [dict(r) for r in rows(smoke_dir)]
    mtime = (smoke_dir / "results.db").stat().st_mtime_ns
    rc, out, err = bench(*SMOKE, "--workers", "2", "--out", str(smoke_dir), "--resume")
    assert rc == 0, err
    assert "nothing to do" in out and "4 runs" in out
    assert [dict(r) for r in rows(smoke_dir)] == before
    assert (smoke_dir / "results.db").stat().st_mtime_ns == mtime


def test_resume_completes_only_the_missing_runs(smoke_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "partial"
    shutil.copytree(smoke_dir, out)
    conn = sqlite3.connect(out / "results.db")
    with conn:
        conn.execute("DELETE FROM runs WHERE run_index = 1")
    kept = {r[0]: r[1] for r in conn.execute("SELECT run_id, finished_at FROM runs")}
    conn.close()
    assert len(kept) == 2
    rc, stdout, err = bench(*SMOKE, "--workers", "1", "--out", str(out), "--resume")
    assert rc == 0, err
    assert "resuming: 2 of 4 runs recorded, 2 to run" in stdout
    after = rows(out)
    assert len(after) == 4 and len({r["run_id"] for r in after}) == 4
    for r in after:
        if r["run_id"] in kept:
            assert r["finished_at"] == kept[r["run_id"]]  # not re-run


def test_output_folder_holding_another_campaign_is_refused(smoke_dir: Path) -> None:
    before = [dict(r) for r in rows(smoke_dir)]
    for extra in ([], ["--resume"]):
        rc, out, err = bench("smoke", "--planners", "rrt", "--runs", "2", "--time-limit", "2",
                             "--out", str(smoke_dir), *extra)
        assert rc == 2
        assert "different campaign" in err and "planners" in err
        assert len(err.strip().splitlines()) == 1
    rc, out, err = bench(*SMOKE, "--out", str(smoke_dir))  # the same one, without --resume
    assert rc == 2 and "--resume" in err and len(err.strip().splitlines()) == 1
    assert [dict(r) for r in rows(smoke_dir)] == before


@pytest.mark.parametrize("args, message", [
    (["no-such-scenario"], "no such scenario"),
    (["smoke", "--planners", "warp_drive"], "unknown planner"),
    (["smoke", "--runs", "0"], "--runs must be >= 1"),
    (["smoke", "--workers", "0"], "--workers must be >= 1"),
    (["smoke", "--time-limit", "0"], "--time-limit must be > 0"),
    (["smoke", "campaign-paper"], "must be the only"),
])
def test_bad_input_is_one_line_and_exit_2(args: list[str], message: str,
                                          tmp_path: Path) -> None:
    out = tmp_path / "out"
    rc, stdout, err = bench(*args, "--out", str(out))
    assert rc == 2
    assert message in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_unreachable_scheduler_fails_fast_and_writes_nothing(tmp_path: Path) -> None:
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "out"
    t0 = time.monotonic()
    rc, stdout, err = bench(*SMOKE, "--scheduler", f"tcp://127.0.0.1:{port}",
                            "--connect-timeout", "2", "--out", str(out))
    elapsed = time.monotonic() - t0
    assert rc == 2
    assert "cannot reach the Dask scheduler" in err and len(err.strip().splitlines()) == 1
    assert elapsed < 15.0
    assert not out.exists()
    rc, _, err = bench(*SMOKE, "--scheduler", "localhost:8786", "--out", str(out))
    assert rc == 2 and "tcp://" in err


def test_python_api_matches_the_command(tmp_path: Path) -> None:
    from ompl_terrain.bench import run_campaign

    seen = []
    outcome = run_campaign(Campaign(["smoke"], planners=["rrt"], runs=1, time_limit_s=1.0),
                           tmp_path / "api", workers=1,
                           on_record=lambda rec, done, total: seen.append((done, total)),
                           report=False)
    assert outcome.complete and outcome.ran == 1 and outcome.errors == 0
    assert seen == [(1, 1)]
    assert (tmp_path / "api" / "planner_arena.db").is_file()
    assert not (tmp_path / "api" / "report.html").exists()
    with pytest.raises(BenchError, match="already holds this campaign"):
        run_campaign(Campaign(["smoke"], planners=["rrt"], runs=1, time_limit_s=1.0),
                     tmp_path / "api", workers=1)


@pytest.mark.skipif(not sys.platform.startswith("linux"),
                    reason="the per-run memory limit (RLIMIT_AS) is enforced on Linux")
def test_memory_limit_is_enforced_per_run(monkeypatch: pytest.MonkeyPatch) -> None:
    import numpy as np

    import ompl_terrain.run.plan
    from ompl_terrain.bench.worker import run_task
    from ompl_terrain.resources import memory_limit

    with memory_limit(50) as enforced:
        assert enforced
        with pytest.raises(MemoryError):
            np.ones(400 * 2**20 // 8)  # 400 MB beyond a 50 MB allowance
    assert np.ones(400 * 2**20 // 8).sum() > 0  # lifted afterwards

    def greedy_plan(*args, **kwargs):
        return np.ones(400 * 2**20 // 8)

    monkeypatch.setattr(ompl_terrain.run.plan, "plan", greedy_plan)
    spec = Campaign(["smoke"], planners=["rrt"], runs=1, time_limit_s=1.0,
                    memory_limit_mb=50).build().specs[0]
    record = run_task(spec.to_task())
    assert record["status"] == "error" and record["memory_limit_enforced"]
    assert record["reason"].startswith("memory limit of 50 MB exceeded")


def test_anytime_progress_reaches_planner_arena(tmp_path: Path) -> None:
    """Hybrid-A*'s anytime improvements become OMPL's progress block in the log and rows of
    the Planner Arena ``progress`` table: best cost over time, never rising."""
    text = (bundled_dir() / "smoke.toml").read_text()
    text = text.replace('name = "smoke"', 'name = "anytime-smoke"')
    path = tmp_path / "anytime-smoke.toml"
    path.write_text(text + "\n[planners.hybrid_astar]\nanytime = true\n")
    out = tmp_path / "campaign"
    rc, _, err = bench(str(path), "--planners", "hybrid_astar", "--runs", "1",
                       "--time-limit", "60", "--workers", "1", "--out", str(out))
    assert rc == 0, err
    log = (out / "ompl" / "anytime-smoke.log").read_text()
    assert "2 progress properties for each run\nbest cost REAL\ntime REAL\n1 runs\n" in log
    conn = sqlite3.connect(out / "planner_arena.db")
    try:
        points = conn.execute("SELECT time, best_cost FROM progress ORDER BY time").fetchall()
    finally:
        conn.close()
    assert len(points) >= 2
    costs = [c for _, c in points]
    assert all(b < a for a, b in zip(costs, costs[1:], strict=False))


def test_runs_record_their_trajectory_and_no_smooth_is_another_campaign(
        smoke_dir: Path) -> None:
    solved = [r for r in rows(smoke_dir) if r["status"] == "exact"]
    assert solved
    for r in solved:
        assert r["trajectory_travel_time_s"] is not None and r["trajectory_travel_time_s"] > 0
        assert r["tracking_passed"] in (0, 1)
        assert r["max_cross_track_m"] is not None
    for r in rows(smoke_dir):  # success is drivable: found and through the closed loop
        assert r["found"] == (r["status"] == "exact")
        assert r["drivable"] == (r["found"] and r["tracking_passed"] == 1)
        assert r["success"] == r["drivable"]
        assert (r["drivable_reason"] is None) == bool(r["drivable"])
    rc, out, err = bench(*SMOKE, "--out", str(smoke_dir), "--resume", "--no-smooth")
    assert rc == 2 and "trajectories" in err and len(err.strip().splitlines()) == 1
