"""The task a process or Dask worker runs: one campaign run, from plain data to a plain record.

:func:`run_task` receives a :meth:`RunSpec.to_task` dict (the scenario's file text and path,
the variant, planner, parameters, seed and limits), rebuilds the scenario and problem in this
process (OMPL objects do not pickle), applies the memory limit, plans, measures, and returns a
JSON-ready dict: it never raises for a failing run (an exception becomes ``status="error"``
with the reason), so only a dying worker process makes a task fail.

Scenarios are cached per process (by file contents and path), so a worker builds each
terrain once; every run gets a fresh problem and planner.

Campaigns submit :func:`run_task_isolated`, which passes the task to a single-threaded child
process kept by each Dask worker and runs :func:`run_task` there. Planning inside a Dask
worker's executor thread, next to the worker's own Python threads, made OMPL's callbacks
into the Python propagator intermittently receive a state wrapper of the wrong type
(``TypeError: 'SE2StateType' object is not subscriptable``: 6 of 60 runs of the paper
campaign); in the child's main thread it did not happen, and the memory limit and peak
memory then concern the planning alone.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import math
import os
import socket
import tempfile
import time
import traceback
from collections import OrderedDict
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ompl_terrain.resources import memory_limit, out_of_memory, peak_rss_mb, reset_peak_rss

if TYPE_CHECKING:
    from ompl_terrain.ompl_glue.problem import TerrainProblem
    from ompl_terrain.run.result import PlanResult
    from ompl_terrain.scenario.files import Scenario

#: Status of a run that did not produce a planner result (exception, memory limit, worker
#: lost twice).
ERROR = "error"
#: OMPL's PlannerStatus codes by lower-case name ("exact solution" -> 6 ...), plus the enum
#: names the 2.0.1 wheel reports as "Unknown status" (abort, infeasible).
STATUS_CODES = {"unknown status": 0, "invalid start": 1, "invalid goal": 2,
                "unrecognized goal type": 3, "timeout": 4, "approximate solution": 5,
                "exact solution": 6, "crash": 7, "abort": 8, "infeasible": 9}
CRASH_CODE = 7
_MAX_PATH_POINTS = 1500
_CACHE_SIZE = 4
_scenarios: OrderedDict[tuple[str, str], Any] = OrderedDict()
_settings_cache: dict[tuple, dict[str, str]] = {}


def scenario_from_text(text: str, path: str) -> Scenario:
    """The :class:`~ompl_terrain.scenario.files.Scenario` of file contents ``text`` originally at
    ``path`` (cached per process). Relative paths inside it resolve against ``path``; when
    ``path`` holds exactly ``text`` it is read directly, else ``text`` goes through a
    temporary file."""
    from ompl_terrain.scenario.files import load_scenario

    key = (hashlib.sha256(text.encode()).hexdigest(), path)
    if key in _scenarios:
        _scenarios.move_to_end(key)
        return _scenarios[key]
    original = Path(path)
    try:
        same = original.is_file() and original.read_text() == text
    except OSError:
        same = False
    if same:
        scenario = load_scenario(original)
    else:
        scenario = _load_text_beside(text, original)
        scenario.source = original  # relative terrain paths resolve against the original
    _scenarios[key] = scenario
    while len(_scenarios) > _CACHE_SIZE:
        _scenarios.popitem(last=False)
    return scenario


def _load_text_beside(text: str, original: Path) -> Scenario:
    """Load scenario ``text`` from a temporary file beside ``original`` (so its relative
    paths resolve as they did there; the name does not end in ``.toml``, so listing the
    folder's scenarios never sees it), else from a temporary folder."""
    from ompl_terrain.scenario.files import load_scenario

    folder = original.parent
    if folder.is_dir() and os.access(folder, os.W_OK):
        fd, tmp = tempfile.mkstemp(prefix=f".{original.stem}.", suffix=".scenario-tmp",
                                   dir=folder)
        try:
            with os.fdopen(fd, "w") as f:
                f.write(text)
            return load_scenario(tmp)
        finally:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
    with tempfile.TemporaryDirectory(prefix="ompl-terrain-") as tmp_dir:
        tmp_file = Path(tmp_dir) / (original.name or "scenario.toml")
        tmp_file.write_text(text)
        return load_scenario(tmp_file)


@contextlib.contextmanager
def _ompl_silent() -> Iterator[None]:
    """OMPL's console output off for the block: workers share the console (and the progress
    bar), and what OMPL would say is in the record's reason."""
    import ompl.util as ou

    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    try:
        yield
    finally:
        ou.setLogLevel(level)


# --- one run -----------------------------------------------------------------------------------
def _base_record(task: dict[str, Any]) -> dict[str, Any]:
    return {
        "run_id": task["run_id"], "scenario": task["scenario"], "variant": task["variant"],
        "planner": task["planner"], "run_index": int(task["run_index"]),
        "seed": int(task["seed"]), "time_limit_s": float(task["time_limit_s"]),
        "memory_limit_mb": task.get("memory_limit_mb"),
        "status": ERROR, "success": False, "valid": False, "reason": "",
        "worker": f"{socket.gethostname()}:{os.getpid()}", "host": socket.gethostname(),
    }


def _finite(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _planner_settings(problem: TerrainProblem, planner: str, params: dict[str, Any],
                      key: tuple) -> dict[str, str]:
    """OMPL-style "common properties" of a planner: its declared parameters (printSettings),
    a Python planner's ``config`` fields, the applied parameters, and the space information's
    propagation settings (as OMPL's Benchmark lists them)."""
    if key in _settings_cache:
        return _settings_cache[key]
    import dataclasses

    from ompl_terrain.planners.params import apply_planner_params
    from ompl_terrain.planners.registry import make_planner

    out: dict[str, str] = {}
    try:
        pl = make_planner(planner, problem.space_information, problem)
        apply_planner_params(pl, params, planner)
        text = pl.printSettings()
        if isinstance(text, str):
            for line in text.splitlines():
                if " = " in line:
                    k, v = line.split(" = ", 1)
                    out[k.strip()] = v.strip()
        config = getattr(pl, "config", None)
        if dataclasses.is_dataclass(config):
            for f in dataclasses.fields(config):
                out.setdefault(f.name, str(getattr(config, f.name)))
        del pl
    except Exception:  # settings are informative only
        pass
    for k, v in params.items():
        out[str(k)] = str(v)
    d = problem.describe()
    out.setdefault("propagation_step_size", str(d.get("propagation_step_s")))
    out.setdefault("min_control_duration", str(d.get("min_control_steps")))
    out.setdefault("max_control_duration", str(d.get("max_control_steps")))
    out = {k: " ".join(v.replace(";", ",").split()) for k, v in sorted(out.items())}
    _settings_cache[key] = out
    return out


def _downsample(values: Any, step: int) -> list[float]:
    arr = list(values)
    picked = arr[::step]
    if arr and (len(arr) - 1) % step:
        picked.append(arr[-1])
    return [round(float(v), 3) for v in picked]


def run_task(task: dict[str, Any]) -> dict[str, Any]:
    """Run one campaign run (a :meth:`RunSpec.to_task` dict) and return its record.

    The record holds the measures (status, compute time, re-simulated travel time, path
    lengths, max slope, validity, graph size, expanded nodes, peak memory ...), the OMPL
    benchmark properties, the planner's settings, the run's stats and a downsampled path.
    """
    started = time.time()
    t0 = time.perf_counter()
    record = _base_record(task)
    record["started_at"] = started
    limit_mb = task.get("memory_limit_mb")
    try:
        from ompl_terrain.run.plan import plan
        from ompl_terrain.scenario.margin_option import margin_settings, margin_text

        scenario = scenario_from_text(task["scenario_text"], task["scenario_path"])
        case = scenario.case(task["variant"], planners=[task["planner"]],
                             time_limit_s=float(task["time_limit_s"]))
        margin = case.planners[0].planning_margin  # the planner's [planners.NAME] option
        problem = scenario.problem(case, planning_margin=margin)
        params = dict(task.get("planner_params") or {})
        record["planner_settings"] = _planner_settings(
            problem, task["planner"], params,
            (hashlib.sha256(task["scenario_text"].encode()).hexdigest(), task["scenario_path"],
             task["variant"], task["planner"], repr(sorted(params.items()))))
        record["planner_settings"] = {**record["planner_settings"],
                                      "planning_margin": margin_text(margin_settings(margin))}
        peak_reset = reset_peak_rss()
        with memory_limit(limit_mb) as enforced, _ompl_silent():
            record["memory_limit_enforced"] = enforced
            result = plan(problem, task["planner"], time_limit_s=float(task["time_limit_s"]),
                          seed=int(task["seed"]), planner_params=params,
                          smooth=bool(task.get("smooth", True)))
        record["peak_memory_mb"] = peak_rss_mb()
        record["peak_memory_is_per_run"] = peak_reset
        record.update(_measures(result, problem))
    except Exception as exc:
        text = " ".join(f"{type(exc).__name__}: {exc}".split())
        if out_of_memory(exc):
            record["reason"] = (f"memory limit of {limit_mb:g} MB exceeded ({text})"
                                if record.get("memory_limit_enforced")
                                else f"out of memory ({text})")
        else:
            record["reason"] = text
        record["traceback"] = traceback.format_exc(limit=8)
        record["peak_memory_mb"] = peak_rss_mb()
        record["status_code"] = CRASH_CODE
    finally:
        record["wall_time_s"] = time.perf_counter() - t0
        record["finished_at"] = time.time()
    if record["status"] == ERROR and record.get("compute_time_s") is None:
        record["compute_time_s"] = record["wall_time_s"]
    return record


def _trajectory_measures(summary: dict | None) -> dict[str, Any]:
    """The record fields of a result's trajectory summary (all None without one)."""
    tracking = (summary or {}).get("tracking") or {}
    return {"trajectory_travel_time_s": (summary or {}).get("travel_time_s"),
            "tracking_passed": None if summary is None else bool(summary.get("passed")),
            "max_cross_track_m": tracking.get("max_cross_track_m"),
            "rms_cross_track_m": tracking.get("rms_cross_track_m")}


def _measures(result: PlanResult, problem: TerrainProblem) -> dict[str, Any]:
    """The record fields of a :class:`~ompl_terrain.run.result.PlanResult`."""
    d = result.to_dict(include_path=False)
    stats = d.pop("stats", {}) or {}
    verdict = d["drivable"]
    out: dict[str, Any] = {
        # Success is a drivable trajectory (ompl_terrain.run.drivable); a run planned
        # without one (smoothing off) counts its found path, with drivable None.
        "status": d["status"], "success": bool(verdict["drivable"]) if verdict["drivable"]
        is not None else bool(d["success"]), "found": bool(d["success"]),
        "drivable": verdict["drivable"], "drivable_reason": verdict["reason"] or None,
        "valid": bool(d["valid"]),
        "reason": d["reason"], "invalid_reason": d["invalid_reason"],
        "planner_status": d["planner_status"],
        "status_code": STATUS_CODES.get(str(d["planner_status"]).strip().lower(), 0),
        "compute_time_s": d["compute_time_s"],
        "travel_time_s": d["resim_travel_time_s"],
        "planner_travel_time_s": d["travel_time_s"],
        "path_length_2d_m": d["path_length_2d_m"], "path_length_3d_m": d["path_length_3d_m"],
        **{key: d[key] for key in ("max_pitch_up_deg", "max_pitch_down_deg", "max_roll_deg",
                                   "max_lateral_accel_m_s2", "min_traction_margin",
                                   "min_wheel_load_fraction", "min_clearance_m")},
        "goal_distance_m": d["goal_distance_m"],
        **_trajectory_measures(d.get("trajectory")),
        "max_deviation_m": d["max_deviation_m"], "graph_vertices": d["graph_vertices"],
        "graph_edges": d["graph_edges"], "expanded_nodes": d["expanded_nodes"],
        "n_controls": result.n_controls if result.controls is not None else None,
        "ompl_planner": stats.get("ompl_planner"),
        "planner_solved": d["planner_status"] == "Exact solution",
        "approximate_solution": d["planner_status"] == "Approximate solution",
        "stats": stats,
    }
    pc = result.path_control
    if pc is not None:
        try:
            out["solution_length"] = _finite(float(pc.length()))
            out["correct_solution"] = bool(pc.check())
            out["solution_clearance"] = _finite(float(pc.asGeometric().clearance()))
        except Exception:
            pass
        out["solution_difference"] = float(stats.get("approximate_goal_distance_m", 0.0))
    try:
        out["valid_segment_fraction"] = _finite(float(
            problem.space_information.getMotionValidator().getValidMotionFraction()))
    except Exception:
        pass
    if result.x is not None:
        n = len(result.x)
        step = max(1, math.ceil(n / _MAX_PATH_POINTS))
        out["path"] = {"x": _downsample(result.x, step), "y": _downsample(result.y, step),
                       "v": _downsample(result.v, step)}
    return out


# --- a planning process per worker ---------------------------------------------------------------
#: Seconds a run may take beyond its time limit (scenario loading, re-simulation, the first
#: run's imports) before its planning process is killed.
GRACE_S = 120.0
_child: _PlanningProcess | None = None


class _PlanningProcess:
    """A child Python process that runs :func:`run_task` in its main thread, task after task.

    Started on first use by a worker process and kept (imports and terrains are paid once).
    Tasks and records travel over two pipes (``multiprocessing.connection``), so the child's
    stdout/stderr stay the console's. The child exits when its parent goes away.
    """

    def __init__(self) -> None:
        import subprocess
        import sys
        from multiprocessing.connection import Connection

        import ompl_terrain

        to_child_r, to_child_w = os.pipe()
        from_child_r, from_child_w = os.pipe()
        env = dict(os.environ)
        root = str(Path(ompl_terrain.__file__).resolve().parent.parent)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "ompl_terrain.bench.worker", str(to_child_r),
                 str(from_child_w), str(os.getpid())],
                pass_fds=(to_child_r, from_child_w), env=env, stdin=subprocess.DEVNULL)
        finally:
            os.close(to_child_r)
            os.close(from_child_w)
        self._send = Connection(to_child_w, readable=False)
        self._recv = Connection(from_child_r, writable=False)

    def run(self, task: dict[str, Any], timeout_s: float) -> dict[str, Any]:
        """The record of ``task``; EOFError/OSError when the child died, TimeoutError when it
        did not answer in ``timeout_s``."""
        self._send.send(task)
        if not self._recv.poll(timeout_s):
            raise TimeoutError(f"no result within {timeout_s:.0f} s")
        return self._recv.recv()

    def death(self) -> str:
        """How the child ended (after a failed :meth:`run`)."""
        import signal

        try:
            code = self.proc.wait(timeout=5)
        except Exception:
            return "it stopped answering"
        if code < 0:
            try:
                return f"killed by {signal.Signals(-code).name}"
            except ValueError:
                return f"killed by signal {-code}"
        return f"exit code {code}"

    def close(self) -> None:
        for conn in (self._send, self._recv):
            with contextlib.suppress(OSError):
                conn.close()
        if self.proc.poll() is None:
            self.proc.kill()
            with contextlib.suppress(Exception):
                self.proc.wait(timeout=5)


def _isolation_available() -> bool:
    return os.name == "posix" and not os.environ.get("OMPL_TERRAIN_BENCH_IN_PROCESS")


def run_task_isolated(task: dict[str, Any]) -> dict[str, Any]:
    """:func:`run_task` in this worker's planning process (what campaigns submit).

    Planning runs in the main thread of a dedicated single-threaded child, away from the Dask
    worker's own threads, and the memory limit and peak-memory measure apply to that child
    alone. A child that dies mid-run (a crash, the memory limit) is replaced and the run
    tried once more; a second death, or no answer within the time limit + :data:`GRACE_S`,
    gives an error record. Without POSIX pipes (or with ``OMPL_TERRAIN_BENCH_IN_PROCESS=1``)
    it is :func:`run_task` itself.
    """
    global _child
    if not _isolation_available():
        return run_task(task)
    timeout = float(task["time_limit_s"]) * 2.0 + GRACE_S
    deaths = []
    for _attempt in (1, 2):
        if _child is None or _child.proc.poll() is not None:
            if _child is not None:
                _child.close()
            _child = _PlanningProcess()
        try:
            record = _child.run(task, timeout)
            record["planning_process_deaths"] = len(deaths)
            return record
        except TimeoutError:
            _child.close()
            _child = None
            return _error_record(task, f"the run gave no result within {timeout:.0f} s (time "
                                       f"limit {float(task['time_limit_s']):g} s); its planning "
                                       "process was killed")
        except (EOFError, OSError) as exc:
            deaths.append(_child.death() if _child is not None else str(exc))
            _child.close()
            _child = None
    return _error_record(task, "the planning process died while running it, twice ("
                               + "; ".join(deaths) + ")")


def _error_record(task: dict[str, Any], reason: str) -> dict[str, Any]:
    record = _base_record(task)
    now = time.time()
    record.update(reason=reason, status_code=CRASH_CODE, started_at=None, finished_at=now)
    return record


def _ignore_sigint() -> None:
    """Ignore SIGINT in this process (a no-op outside the main thread, where Python cannot
    set handlers)."""
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def dask_setup(worker: Any) -> None:
    """Dask preload hook (``preload=["ompl_terrain.bench.worker"]``, set by the command's own
    cluster): the worker process ignores SIGINT.

    Ctrl-C in a terminal signals the whole foreground process group: the command, its Dask
    worker processes and their planning processes. Only the command should act on it (it
    cancels the runs, stops the cluster and keeps what is recorded). Workers that took it as
    KeyboardInterrupt died mid-run with tracebacks, and the scheduler logged their tasks as
    failed. The nanny stops the worker with its own messages and SIGTERM, which still work;
    the planning process started from here inherits the ignored SIGINT.
    """
    _ignore_sigint()
    # When the command stops the cluster (after Ctrl-C, with short timeouts) the scheduler
    # can go before a worker's last heartbeat, which a loaded machine delays: that worker
    # then logged "Failed to communicate with scheduler during heartbeat" with a traceback.
    # It is shutdown noise, not a failure of a run (those are the records'), so it is dropped.
    logging.getLogger("distributed.worker").addFilter(_drop_heartbeat_failures)


def _drop_heartbeat_failures(record: logging.LogRecord) -> bool:
    return "Failed to communicate with scheduler during heartbeat" not in record.getMessage()


def _serve(fd_in: int, fd_out: int, parent_pid: int) -> None:
    """The planning process: run tasks from ``fd_in``, send records to ``fd_out``; exit at
    end of input or when the parent process is gone."""
    import threading
    from multiprocessing.connection import Connection

    # Ctrl-C is the campaign's to handle; this process ends with its worker (below). Said
    # again here for workers of a cluster given by --scheduler, which keep Python's handler.
    _ignore_sigint()

    def watch_parent() -> None:
        while True:
            if os.getppid() != parent_pid:
                os._exit(0)
            time.sleep(1.0)

    threading.Thread(target=watch_parent, daemon=True).start()
    cin = Connection(fd_in, writable=False)
    cout = Connection(fd_out, readable=False)
    while True:
        try:
            task = cin.recv()
        except (EOFError, OSError):
            return
        try:
            cout.send(run_task(task))
        except (BrokenPipeError, OSError):
            return


if __name__ == "__main__":
    import sys

    _serve(int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]))
