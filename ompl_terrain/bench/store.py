"""The campaign's results store: one SQLite file in the output folder, one row per run.

``DIR/results.db`` has three tables:

* ``meta`` (key, value): the campaign's fingerprint, name, JSON definition, creation time,
  host, CPU and versions;
* ``specs``: every planned run (``run_id``, order, scenario, variant, planner, run index,
  seed, time limit, the scenario's file text and path ...), written when the campaign starts;
* ``runs``: one row per *finished* run, inserted (and committed) as soon as its record
  arrives, with the measures as columns and the whole record as JSON.

A crash or Ctrl-C loses at most the runs in flight. ``run_id`` is the primary key of
``runs``, so a run can never be recorded twice; ``--resume`` runs the specs that have no row.
"""

from __future__ import annotations

import json
import platform
import socket
import sqlite3
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

from ompl_terrain.bench.campaign import BenchError, CampaignPlan, RunSpec, diff_definitions

RESULTS_FILE = "results.db"
SCHEMA_VERSION = "5"  # 2: envelope margins replace max_slope_deg; 3: min_clearance_m;
# 4: the trajectory's time and its closed-loop check; 5: success is drivable, found beside it

#: Columns of the ``runs`` table besides the JSON record (name, SQLite type).
RUN_COLUMNS: tuple[tuple[str, str], ...] = (
    ("scenario", "TEXT"), ("variant", "TEXT"), ("planner", "TEXT"),
    ("run_index", "INTEGER"), ("seed", "INTEGER"), ("time_limit_s", "REAL"),
    ("memory_limit_mb", "REAL"), ("status", "TEXT"), ("success", "INTEGER"),
    ("found", "INTEGER"), ("drivable", "INTEGER"), ("drivable_reason", "TEXT"),
    ("valid", "INTEGER"), ("reason", "TEXT"), ("planner_status", "TEXT"),
    ("compute_time_s", "REAL"), ("travel_time_s", "REAL"), ("planner_travel_time_s", "REAL"),
    ("path_length_2d_m", "REAL"), ("path_length_3d_m", "REAL"), ("max_pitch_up_deg", "REAL"),
    ("max_pitch_down_deg", "REAL"), ("max_roll_deg", "REAL"), ("max_lateral_accel_m_s2", "REAL"),
    ("min_traction_margin", "REAL"), ("min_wheel_load_fraction", "REAL"),
    ("min_clearance_m", "REAL"),
    ("trajectory_travel_time_s", "REAL"), ("tracking_passed", "INTEGER"),
    ("max_cross_track_m", "REAL"), ("rms_cross_track_m", "REAL"),
    ("goal_distance_m", "REAL"), ("max_deviation_m", "REAL"), ("graph_vertices", "INTEGER"),
    ("graph_edges", "INTEGER"), ("expanded_nodes", "INTEGER"), ("peak_memory_mb", "REAL"),
    ("wall_time_s", "REAL"), ("attempts", "INTEGER"), ("worker", "TEXT"),
    ("started_at", "REAL"), ("finished_at", "REAL"),
)

_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT);
CREATE TABLE IF NOT EXISTS specs (
    run_id TEXT PRIMARY KEY, ordinal INTEGER, scenario TEXT, variant TEXT, planner TEXT,
    run_index INTEGER, seed INTEGER, time_limit_s REAL, memory_limit_mb REAL,
    planner_params TEXT, scenario_path TEXT, scenario_sha256 TEXT);
CREATE TABLE IF NOT EXISTS scenario_texts (sha256 TEXT PRIMARY KEY, text TEXT);
CREATE TABLE IF NOT EXISTS runs (
    run_id TEXT PRIMARY KEY REFERENCES specs(run_id),
    {", ".join(f"{name} {kind}" for name, kind in RUN_COLUMNS)},
    record TEXT);
"""


def _connect(path: Path) -> sqlite3.Connection:
    conn = sqlite3.connect(path, timeout=30.0)
    conn.row_factory = sqlite3.Row
    return conn


def cpu_info() -> str:
    """``lscpu`` output (what OMPL's Benchmark records), else the processor name."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=5)
        if out.returncode == 0 and out.stdout.strip():
            return out.stdout
    except (OSError, subprocess.SubprocessError):
        pass
    return (platform.processor() or platform.machine()) + "\n"


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for pkg in ("ompl_terrain", "ompl", "dask", "distributed"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = "unknown"
    git = _git_revision()
    if git:
        out["git"] = git
    return out


def _git_revision() -> str | None:
    """``<commit>`` (``-dirty`` when the working tree differs) of the ompl_terrain source
    checkout, None outside a git checkout."""
    root = Path(__file__).resolve().parent.parent.parent
    if not (root / ".git").exists():
        return None
    try:
        rev = subprocess.run(["git", "-C", str(root), "rev-parse", "--short=12", "HEAD"],
                             capture_output=True, text=True, timeout=5)
        if rev.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no", "--", "ompl_terrain"],
                               capture_output=True, text=True, timeout=10)
        return rev.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


class StoredCampaign:
    """What an existing results store says about its campaign (read only)."""

    def __init__(self, path: Path, meta: dict[str, str], done: int, total: int) -> None:
        self.path = path
        self.meta = meta
        self.done = done
        self.total = total

    @property
    def fingerprint(self) -> str:
        return self.meta.get("fingerprint", "")

    @property
    def name(self) -> str:
        return self.meta.get("name", "?")

    @property
    def definition(self) -> dict[str, Any]:
        return json.loads(self.meta.get("definition", "{}"))


def _connect_read_only(path: Path) -> sqlite3.Connection:
    """A read-only connection to ``path``. A database in WAL mode needs its ``-shm`` file to
    be read, which sqlite cannot create in a read-only folder ("unable to open database
    file"): there it is opened ``immutable`` (no other process can write it either)."""
    conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=30.0)
    try:
        conn.execute("SELECT 1 FROM sqlite_master LIMIT 1").fetchall()
        return conn
    except sqlite3.OperationalError:
        conn.close()
        if writable_folder(path.parent):
            raise
    return sqlite3.connect(f"file:{path}?immutable=1", uri=True, timeout=30.0)


def writable_folder(folder: Path) -> bool:
    """Whether a file can be created in ``folder`` (tried, not guessed from the mode bits,
    which root ignores)."""
    try:
        with tempfile.TemporaryFile(dir=folder):
            return True
    except OSError:
        return False


def inspect_store(out_dir: str | Path) -> StoredCampaign | None:
    """The campaign stored in ``out_dir`` (None when it holds none). Writes nothing."""
    path = Path(out_dir) / RESULTS_FILE
    if not path.is_file():
        return None
    try:
        conn = _connect_read_only(path)
        try:
            meta = dict(conn.execute("SELECT key, value FROM meta").fetchall())
            done = conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
            total = conn.execute("SELECT COUNT(*) FROM specs").fetchone()[0]
        finally:
            conn.close()
    except sqlite3.Error as exc:
        raise BenchError(f"{path}: not a campaign results database ({exc})") from exc
    return StoredCampaign(path, meta, int(done), int(total))


def check_out_dir(out_dir: str | Path, plan: CampaignPlan, resume: bool) -> StoredCampaign | None:
    """Refuse an output folder holding a different campaign, or this one without ``resume``.

    Returns the stored campaign (None for a fresh folder). Writes nothing.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise BenchError(f"--out {out} is not a folder")
    stored = inspect_store(out_dir)
    if stored is None or (not stored.meta and not stored.done):
        return None  # fresh, or its creation was interrupted before anything was stored
    if stored.fingerprint != plan.fingerprint:
        why = diff_definitions(stored.definition, plan.definition) if stored.meta.get(
            "definition") else "it has no campaign definition"
        raise BenchError(f"{out_dir} holds a different campaign ({stored.name!r}: {why})"
                         f"{'; --resume only completes the same campaign' if resume else ''}"
                         f"; choose another --out")
    if not resume:
        raise BenchError(f"{out_dir} already holds this campaign ({stored.done} of "
                         f"{stored.total} runs recorded); pass --resume to complete it, or "
                         f"choose another --out")
    return stored


class ResultStore:
    """Read/write access to ``DIR/results.db`` (one writer: the process running the campaign)."""

    def __init__(self, out_dir: str | Path) -> None:
        self.out_dir = Path(out_dir)
        self.path = self.out_dir / RESULTS_FILE
        if not self.path.is_file():
            raise BenchError(f"{self.out_dir}: no campaign results ({RESULTS_FILE}) here")
        self._conn = _connect(self.path)

    # --- creation -------------------------------------------------------------------
    @classmethod
    def create(cls, out_dir: str | Path, plan: CampaignPlan) -> ResultStore:
        """Create the store for ``plan`` in ``out_dir`` (or open it when it holds ``plan``)."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        path = out / RESULTS_FILE
        conn = _connect(path)
        try:
            conn.execute("PRAGMA journal_mode=WAL")
            conn.executescript(_SCHEMA)
            meta = dict(conn.execute("SELECT key, value FROM meta").fetchall())
            if meta and meta.get("fingerprint") != plan.fingerprint:
                raise BenchError(f"{out} holds a different campaign; choose another --out")
            if not meta:
                with conn:
                    rows = {
                        "schema_version": SCHEMA_VERSION, "fingerprint": plan.fingerprint,
                        "name": plan.name, "definition": json.dumps(plan.definition),
                        "created_at": str(time.time()), "host": socket.gethostname(),
                        "cpu_info": cpu_info(), "platform": platform.platform(),
                        "versions": json.dumps(_versions()),
                    }
                    conn.executemany("INSERT INTO meta VALUES (?, ?)", rows.items())
                    for i, s in enumerate(plan.specs):
                        conn.execute("INSERT OR IGNORE INTO scenario_texts VALUES (?, ?)",
                                     (s.scenario_sha256, s.scenario_text))
                        conn.execute(
                            "INSERT INTO specs VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                            (s.run_id, i, s.scenario, s.variant, s.planner, s.run_index,
                             s.seed, s.time_limit_s, s.memory_limit_mb,
                             json.dumps(s.planner_params), s.scenario_path,
                             s.scenario_sha256))
        finally:
            conn.close()
        return cls(out)

    def close(self) -> None:
        self._conn.close()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # --- reading ----------------------------------------------------------------------
    def meta(self) -> dict[str, str]:
        return dict(self._conn.execute("SELECT key, value FROM meta").fetchall())

    def definition(self) -> dict[str, Any]:
        return json.loads(self.meta().get("definition", "{}"))

    def finished_ids(self) -> set[str]:
        return {r[0] for r in self._conn.execute("SELECT run_id FROM runs")}

    def error_ids(self) -> set[str]:
        return {r[0] for r in self._conn.execute("SELECT run_id FROM runs WHERE status='error'")}

    def specs(self) -> list[RunSpec]:
        """Every planned run, in campaign order."""
        texts = dict(self._conn.execute("SELECT sha256, text FROM scenario_texts").fetchall())
        out = []
        for r in self._conn.execute("SELECT * FROM specs ORDER BY ordinal"):
            out.append(RunSpec(
                scenario=r["scenario"], scenario_path=r["scenario_path"],
                scenario_text=texts[r["scenario_sha256"]], variant=r["variant"],
                planner=r["planner"], run_index=r["run_index"], seed=r["seed"],
                time_limit_s=r["time_limit_s"], planner_params=json.loads(r["planner_params"]),
                memory_limit_mb=r["memory_limit_mb"]))
        return out

    def records(self) -> list[dict[str, Any]]:
        """Every recorded run's record (dict), in campaign order."""
        rows = self._conn.execute(
            "SELECT runs.record, runs.attempts FROM runs JOIN specs USING (run_id) "
            "ORDER BY specs.ordinal")
        out = []
        for rec, attempts in rows:
            d = json.loads(rec)
            d["attempts"] = attempts
            out.append(d)
        return out

    def counts(self) -> tuple[int, int]:
        """(recorded runs, planned runs)."""
        done = self._conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        total = self._conn.execute("SELECT COUNT(*) FROM specs").fetchone()[0]
        return int(done), int(total)

    # --- writing ----------------------------------------------------------------------
    def record(self, rec: dict[str, Any], attempts: int = 1) -> bool:
        """Insert one finished run and commit; False (nothing written) if it is recorded
        already."""
        values = [rec.get(name) for name, _ in RUN_COLUMNS]
        names = [name for name, _ in RUN_COLUMNS]
        values[names.index("attempts")] = attempts
        for flag in ("success", "found", "drivable", "valid"):
            i = names.index(flag)
            values[i] = None if values[i] is None else int(bool(values[i]))
        try:
            with self._conn:
                self._conn.execute(
                    f"INSERT INTO runs (run_id, {', '.join(names)}, record) VALUES "
                    f"({', '.join('?' * (len(names) + 2))})",
                    [rec["run_id"], *values, json.dumps(rec, default=_json_default)])
        except sqlite3.IntegrityError:
            return False
        return True

    def forget(self, run_ids: set[str]) -> int:
        """Delete the rows of ``run_ids`` (``--retry-errors``); returns how many."""
        with self._conn:
            cur = self._conn.executemany("DELETE FROM runs WHERE run_id = ?",
                                         [(r,) for r in sorted(run_ids)])
        return cur.rowcount if cur.rowcount >= 0 else len(run_ids)


def _json_default(value: Any) -> Any:
    try:
        import numpy as np

        if isinstance(value, np.generic):
            return value.item()
        if isinstance(value, np.ndarray):
            return value.tolist()
    except ImportError:  # pragma: no cover
        pass
    return str(value)
