"""Scale-out: a worker process killed mid-campaign loses only its run, and every run is
recorded exactly once (on a LocalCluster the test starts, and on the command's own one)."""

from __future__ import annotations

import logging
import os
import signal
import sqlite3
import threading
import time
from pathlib import Path
from typing import Any

import pytest
from test_bench import slow_scenario  # the same 1 cm-goal smoke field

from ompl_terrain.bench import run_campaign
from ompl_terrain.bench.campaign import Campaign
from ompl_terrain.bench.runner import run_id_of_key

RUNS = 2
PLANNERS = ["rrt", "est"]


class Killer:
    """Once a run has finished, SIGKILL the process of a worker that is running another.

    A thread watches for that moment: checking only when a run is recorded missed it when
    the last runs in flight finished together (nothing running then, and the next runs not
    yet submitted), which left nothing killed, about one test run in six.
    """

    def __init__(self) -> None:
        self.client: Any = None
        self.pids: dict[str, int] = {}
        self.killed_pid: int | None = None
        self.killed_run: str | None = None
        self._recorded = threading.Event()
        self._thread = threading.Thread(target=self._watch, daemon=True)

    def on_client(self, client: Any) -> None:
        self.client = client
        self.pids = dict(client.run(os.getpid))
        self._thread.start()

    def on_record(self, record: dict[str, Any], done: int, total: int) -> None:
        self._recorded.set()

    def _watch(self) -> None:
        self._recorded.wait(timeout=120.0)
        deadline = time.monotonic() + 60.0
        while self.killed_pid is None and time.monotonic() < deadline:
            for worker, keys in self.client.processing().items():
                if keys and worker in self.pids:
                    self.killed_run = run_id_of_key(keys[0])
                    self.killed_pid = self.pids[worker]
                    os.kill(self.killed_pid, signal.SIGKILL)
                    return
            time.sleep(0.02)


def check_accounted(out: Path, killer: Killer) -> list[sqlite3.Row]:
    conn = sqlite3.connect(out / "results.db")
    conn.row_factory = sqlite3.Row
    try:
        specs = [r[0] for r in conn.execute("SELECT run_id FROM specs")]
        rows = conn.execute("SELECT * FROM runs").fetchall()
    finally:
        conn.close()
    ids = [r["run_id"] for r in rows]
    assert len(specs) == len(PLANNERS) * RUNS
    assert sorted(ids) == sorted(specs)  # none missing, none twice
    assert killer.killed_pid is not None and killer.killed_run in specs
    for r in rows:
        if r["status"] == "error":  # only the killed run may have failed, with the reason
            assert r["run_id"] == killer.killed_run
            assert "worker process died" in r["reason"]
        else:
            assert r["status"] == "none"  # the 1 cm goal: each run used its time limit
    killed = next(r for r in rows if r["run_id"] == killer.killed_run)
    assert killed["status"] == "error" or not killed["worker"].endswith(
        f":{killer.killed_pid}")  # it ran again on a live worker
    return rows


@pytest.fixture
def campaign(tmp_path: Path) -> Campaign:
    return Campaign([str(slow_scenario(tmp_path))], planners=PLANNERS, runs=RUNS,
                    time_limit_s=1.0)


def test_killed_worker_on_an_existing_cluster(campaign: Campaign, tmp_path: Path) -> None:
    """A LocalCluster of two workers started here, passed by its address (``--scheduler``);
    its scheduler re-runs the killed worker's task by itself."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, host="127.0.0.1",
                      silence_logs=logging.ERROR) as cluster:
        killer = Killer()
        outcome = run_campaign(campaign, tmp_path / "out", scheduler=cluster.scheduler_address,
                               on_client=killer.on_client, on_record=killer.on_record,
                               report=False)
    assert outcome.complete and outcome.ran == len(PLANNERS) * RUNS
    rows = check_accounted(tmp_path / "out", killer)
    killed = next(r for r in rows if r["run_id"] == killer.killed_run)
    assert killed["status"] == "none"  # re-run elsewhere, recorded once


def test_killed_worker_on_the_commands_own_cluster(campaign: Campaign, tmp_path: Path) -> None:
    """``--workers 2``: the scheduler gives up on a task at its worker's first death, and the
    run is submitted once more."""
    killer = Killer()
    outcome = run_campaign(campaign, tmp_path / "out", workers=2, on_client=killer.on_client,
                           on_record=killer.on_record, report=False)
    assert outcome.complete and outcome.ran == len(PLANNERS) * RUNS
    rows = check_accounted(tmp_path / "out", killer)
    killed = next(r for r in rows if r["run_id"] == killer.killed_run)
    assert killed["attempts"] == 2 and killed["status"] == "none"
    assert sum(r["attempts"] for r in rows) == len(rows) + 1
