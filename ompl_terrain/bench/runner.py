"""Running campaign runs on Dask: a local cluster of processes, or an existing cluster.

* ``workers=N`` (default: the machine's cores) starts a :class:`distributed.LocalCluster` of
  ``N`` worker processes with one thread each, and stops it afterwards. Its scheduler is
  configured with ``allowed-failures = 0`` and ``worker-saturation = 1.0``, so a worker that
  dies takes only the run it was executing with it, and the failure comes straight back here.
* ``scheduler="tcp://host:8786"`` sends the runs to that cluster (whose workers must have
  ``ompl_terrain`` installed, and see the scenario's terrain files if they are not
  synthetic). Connecting gives up after ``connect_timeout_s`` with a one-line error. That
  scheduler's own ``distributed.scheduler.allowed-failures`` (default 3) re-runs a task whose
  worker died before the retry below applies.

Each task carries only plain data (:meth:`RunSpec.to_task`) and returns a plain record; the
worker hands it to its own single-threaded planning process
(:func:`~ompl_terrain.bench.worker.run_task_isolated`), which builds the OMPL objects and
plans in its main thread. At most as many runs are in flight as the cluster has worker
threads, so a dead worker holds at most one. Scripts that call :func:`run_campaign` with
local workers need the usual ``if __name__ == "__main__":`` guard (Dask spawns processes).
A run whose worker died is submitted once more; if that attempt dies too, the run
is recorded as ``status="error"`` with the reason. Every run is recorded exactly once.

Ctrl-C (SIGINT; the command maps SIGTERM to it too) is this process's to handle: the local
cluster's workers and their planning processes ignore SIGINT (a terminal sends it to all of
them), a run that has finished is recorded before the interrupt takes effect, and
:meth:`Backend.abort` then cancels the runs in flight and stops the cluster quietly, with
short timeouts, holding off a second Ctrl-C until it is done.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
import time
import uuid
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ompl_terrain.bench.campaign import BenchError, Campaign, CampaignPlan, RunSpec
from ompl_terrain.bench.worker import CRASH_CODE, ERROR

RecordFn = Callable[[dict[str, Any], int], None]
"""Called with each finished run's record and the number of attempts it took."""

_KEY_PREFIX = "ompl_terrain_run"
#: Preloaded by the local cluster's workers: they leave Ctrl-C to this process
#: (:func:`ompl_terrain.bench.worker.dask_setup`).
_WORKER_SETUP = "ompl_terrain.bench.worker"
#: Seconds for closing the client and the cluster: normally, and after Ctrl-C (when the
#: runs in flight are cancelled and their results are not wanted).
CLOSE_TIMEOUT_S = 10.0
ABORT_TIMEOUT_S = 3.0
_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def interrupts_held(deliver: bool = True) -> Iterator[None]:
    """Hold off SIGINT and SIGTERM (where Python handles them) until the block ends.

    With ``deliver`` a signal that came meanwhile is handed to its handler at the end (its
    KeyboardInterrupt is raised after the block, not inside it); without, it is dropped.
    Outside the main thread, where handlers cannot be set, the block runs as it is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[signal.Signals] = []
    saved: dict[signal.Signals, Callable[[int, Any], Any]] = {}
    for sig in _STOP_SIGNALS:
        handler = signal.getsignal(sig)
        if callable(handler):  # not SIG_IGN / SIG_DFL
            saved[sig] = handler
    for sig in saved:
        signal.signal(sig, lambda signum, frame: caught.append(signal.Signals(signum)))
    try:
        yield
    finally:
        # Blocked while the handlers go back, so none arrives between two of them (to a
        # handler restored already, whose KeyboardInterrupt would stop the restoring).
        with signals_blocked(*saved):
            for sig, handler in saved.items():
                signal.signal(sig, handler)  # runs the pending handlers first
        if deliver and caught:
            saved[caught[0]](caught[0], None)


@contextlib.contextmanager
def signals_blocked(*signals: int) -> Iterator[None]:
    """Block ``signals`` in this thread during the block, and for good in the threads and
    processes started meanwhile (new threads inherit the signal mask, processes keep it
    through fork and exec). A signal that came meanwhile is delivered at the end."""
    if not signals or not hasattr(signal, "pthread_sigmask"):  # pragma: no cover
        yield
        return
    before = signal.pthread_sigmask(signal.SIG_BLOCK, signals)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, set(signals) - set(before))


@contextlib.contextmanager
def _spawning_without_sigint() -> Iterator[None]:
    """Start a local cluster in the block so that its worker processes never take SIGINT.

    SIGINT is blocked meanwhile, so the cluster's threads, and the worker processes they
    start (restarts too), keep it blocked from their first instruction: the preload's
    SIG_IGN comes only once a worker has imported dask, and a Ctrl-C before that printed its
    KeyboardInterrupt traceback. A Ctrl-C here takes effect after the block, once the
    cluster and its client are whole, so that they can be closed.
    """
    if hasattr(signal, "pthread_sigmask"):
        from multiprocessing import resource_tracker

        # Started now, before the block: starting it unblocks SIGINT in the thread that does
        # (CPython's ensure_running), which would be the cluster's, starting the workers.
        resource_tracker.ensure_running()
    with interrupts_held(), signals_blocked(signal.SIGINT):
        yield


@contextlib.contextmanager
def _dask_logs_muted() -> Iterator[None]:
    """Drop what dask logs in this process (the scheduler, the nanny, the client) during the
    block: after Ctrl-C its messages about cancelled tasks and closing connections are
    noise. A filter on the handlers, which leaves their levels (that the cluster's
    ``silence_logs`` sets and restores while it closes) alone."""
    loggers = [lg for name, lg in list(logging.root.manager.loggerDict.items())
               if name.split(".")[0] == "distributed" and isinstance(lg, logging.Logger)]
    handlers = {h for lg in loggers for h in lg.handlers}

    def drop(record: logging.LogRecord) -> bool:
        return False

    for h in handlers:
        h.addFilter(drop)
    try:
        yield
    finally:
        for h in handlers:
            h.removeFilter(drop)


def default_workers() -> int:
    """The machine's cores (what ``--workers`` defaults to)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _probe() -> str:
    """Run on every worker before a campaign: the planning stack imports there."""
    import ompl_terrain.run.plan  # noqa: F401
    from ompl_terrain.bench.store import _versions

    return _versions()["ompl_terrain"]


CLUSTER_EXTRA_HINT = "pip install 'ompl_terrain[cluster]'"
"""How to install what the campaigns run on (Dask), for the error that names it."""


def require_dask() -> None:
    """Raise :class:`BenchError` saying what to install when Dask's ``distributed`` is
    missing: a campaign's runs go to Dask workers, local processes or a scheduler's."""
    try:
        import distributed  # noqa: F401
    except ImportError as exc:
        raise BenchError(f"benchmark campaigns run on Dask, which is not installed "
                         f"({exc}); install it with: {CLUSTER_EXTRA_HINT}") from exc


class Backend:
    """A connected Dask client (and the local cluster it owns, if any). A context manager."""

    def __init__(self, workers: int | None = None, scheduler: str | None = None,
                 connect_timeout_s: float = 5.0, max_workers: int | None = None) -> None:
        require_dask()
        if workers is not None and scheduler is not None:
            raise BenchError("give either workers or a scheduler address, not both")
        if workers is not None and (isinstance(workers, bool) or int(workers) < 1):
            raise BenchError(f"--workers must be >= 1, got {workers}")
        self.scheduler = scheduler
        self.description = ""
        self.cluster: Any = None
        self.client: Any = None
        try:
            if scheduler is not None:
                self._connect(scheduler, connect_timeout_s)
            else:
                n = int(workers) if workers is not None else default_workers()
                if max_workers is not None:
                    n = max(1, min(n, int(max_workers)))
                self._start_local(n)
            self._check_workers(connect_timeout_s)
        except KeyboardInterrupt:
            self.abort()
            raise
        except BaseException:
            self.close()
            raise

    def _connect(self, address: str, timeout: float) -> None:
        from distributed import Client

        if not isinstance(address, str) or "://" not in address:
            raise BenchError(f"scheduler address {address!r} must look like tcp://host:8786")
        try:
            self.client = Client(address, timeout=timeout, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise BenchError(f"cannot reach the Dask scheduler at {address}: "
                             f"{' '.join(str(exc).split())}") from exc
        except ValueError as exc:
            raise BenchError(f"bad scheduler address {address!r}: {exc}") from exc
        except Exception as exc:  # e.g. a non-Dask service answering on that port
            raise BenchError(f"no Dask scheduler at {address} ({type(exc).__name__}: "
                             f"{' '.join(str(exc).split())[:200]})") from exc
        self.description = f"the Dask scheduler at {address}"

    def _start_local(self, n: int) -> None:
        import dask
        from distributed import Client, LocalCluster

        with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                              "distributed.scheduler.worker-saturation": 1.0}), \
                _spawning_without_sigint():
            # No dashboard; the scheduler's small HTTP server on a free local port (the
            # default, 8787, may be another cluster's).
            self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                        dashboard_address=None, host="127.0.0.1",
                                        scheduler_kwargs={"dashboard": False,
                                                          "dashboard_address": "127.0.0.1:0"},
                                        silence_logs=logging.ERROR, memory_limit=0,
                                        preload=[_WORKER_SETUP])
            self.client = Client(self.cluster, set_as_default=False)
        self.description = f"{n} local worker process{'es' * (n != 1)}"

    def _check_workers(self, timeout: float) -> None:
        deadline = time.monotonic() + max(timeout, 1.0)
        while not self.client.nthreads():
            if time.monotonic() > deadline:
                raise BenchError(f"{self.description} has no workers")
            time.sleep(0.1)
        answers = self.client.run(_probe, on_error="return")
        bad = {w: a for w, a in answers.items() if isinstance(a, BaseException)}
        if bad:
            worker, exc = next(iter(bad.items()))
            raise BenchError(f"worker {worker} of {self.description} cannot run ompl_terrain "
                             f"({type(exc).__name__}: {exc})")

    def threads(self) -> int:
        """Worker threads in the cluster now (at least 1)."""
        try:
            return max(1, sum(self.client.nthreads().values()))
        except Exception:
            return 1

    def worker_pids(self) -> dict[str, int]:
        """Process id of every worker (address -> pid)."""
        return dict(self.client.run(os.getpid))

    def close(self, timeout: float = CLOSE_TIMEOUT_S) -> None:
        """Close the client, then the local cluster (a no-op once closed)."""
        client, cluster = self.client, self.cluster
        self.client = self.cluster = None
        if client is not None:
            try:
                client.close(timeout=timeout)
            except Exception:
                pass
        if cluster is not None:
            try:
                cluster.close(timeout=timeout)
            except Exception:
                pass

    def abort(self) -> None:
        """Close after Ctrl-C: short timeouts, dask's own shutdown messages dropped, and a
        second Ctrl-C ignored meanwhile. (One that cut the close short left the worker
        processes to dask's exit handler, which held the interpreter ~10 s more.)"""
        with interrupts_held(deliver=False), _dask_logs_muted():
            self.close(timeout=ABORT_TIMEOUT_S)

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *exc: Any) -> None:
        if exc_type is not None and issubclass(exc_type, KeyboardInterrupt):
            self.abort()
        else:
            self.close()


def run_id_of_key(key: str) -> str | None:
    """The run id a task key of :func:`execute` carries (None for other keys)."""
    parts = str(key).split("-", 4)
    return parts[4] if len(parts) == 5 and parts[0] == _KEY_PREFIX else None


def failed_record(spec: RunSpec, reason: str) -> dict[str, Any]:
    """The record of a run that produced no result (its worker died, or the task failed)."""
    now = time.time()
    return {"run_id": spec.run_id, "scenario": spec.scenario, "variant": spec.variant,
            "planner": spec.planner, "run_index": spec.run_index, "seed": spec.seed,
            "time_limit_s": spec.time_limit_s, "memory_limit_mb": spec.memory_limit_mb,
            "status": ERROR, "success": False, "valid": False, "reason": reason,
            "status_code": CRASH_CODE, "started_at": None, "finished_at": now}


def execute(backend: Backend, specs: Sequence[RunSpec], on_record: RecordFn,
            *, max_attempts: int = 2) -> None:
    """Run ``specs`` on ``backend``; call ``on_record(record, attempts)`` as each finishes.

    A run whose worker died is submitted again, up to ``max_attempts`` in all, then recorded
    as an error. A task that raises (only infrastructure errors: :func:`run_task` turns
    planning failures into records) is recorded as an error at once. ``on_record`` is called
    exactly once per spec, in the calling thread. Ctrl-C records the runs that have
    finished (never half of one) and cancels the rest.
    """
    from distributed import as_completed

    from ompl_terrain.bench.worker import run_task_isolated

    client = backend.client
    token = uuid.uuid4().hex
    pending: deque[tuple[RunSpec, int]] = deque((s, 1) for s in specs)
    inflight: dict[str, tuple[RunSpec, int, Any]] = {}
    ac = as_completed(loop=client.loop)
    window = backend.threads()
    last_refresh = time.monotonic()
    counter = 0

    def submit(spec: RunSpec, attempt: int) -> None:
        nonlocal counter
        counter += 1
        # One key prefix for every run (Dask groups tasks by it); the run id at the end
        # shows on the dashboard.
        key = f"{_KEY_PREFIX}-{counter}-{attempt}-{token}-{spec.run_id}"
        fut = client.submit(run_task_isolated, spec.to_task(), key=key, pure=False, retries=0)
        inflight[fut.key] = (spec, attempt, fut)
        ac.add(fut)

    try:
        while pending or inflight:
            if time.monotonic() - last_refresh > 5.0:
                window, last_refresh = backend.threads(), time.monotonic()
            while pending and len(inflight) < window:
                submit(*pending.popleft())
            fut = next(ac)  # Ctrl-C lands here, while waiting, almost always
            # A finished run is recorded whole before Ctrl-C takes effect: an interrupt
            # between its result and its commit would lose it.
            with interrupts_held():
                spec, attempt, _ = inflight.pop(fut.key)
                record = _outcome(fut, spec, attempt, max_attempts, backend)
                fut.release()
                if record is None:  # the worker died: submit the run again
                    pending.appendleft((spec, attempt + 1))
                else:
                    on_record(record, attempt)
    except KeyboardInterrupt:
        _record_finished(inflight, on_record)
        raise
    finally:
        if inflight:
            with interrupts_held(), contextlib.suppress(Exception):
                client.cancel([f for _, _, f in inflight.values()], force=True)


def _record_finished(inflight: dict[str, tuple[RunSpec, int, Any]], on_record: RecordFn) -> None:
    """After Ctrl-C: record the runs in flight that finished meanwhile (the interrupt may
    have come just after one did, or two finished together); the rest are cancelled."""
    with interrupts_held(deliver=False):
        for key, (_spec, attempt, fut) in list(inflight.items()):
            if fut.status != "finished":
                continue
            try:
                record = fut.result(timeout=ABORT_TIMEOUT_S)
            except Exception:
                continue
            del inflight[key]
            on_record(record, attempt)


def _outcome(fut: Any, spec: RunSpec, attempt: int, max_attempts: int,
             backend: Backend) -> dict[str, Any] | None:
    """The record of finished future ``fut`` (None: its worker died, try it once more)."""
    from distributed import KilledWorker
    from distributed.client import FutureCancelledError

    try:
        return fut.result()
    except KilledWorker as exc:
        if attempt < max_attempts:
            return None
        return failed_record(spec, f"the worker process died while running it, "
                                   f"{attempt} times ({_one_line(exc)})")
    except FutureCancelledError as exc:
        if backend.client.status not in ("running", "connecting"):
            raise BenchError(f"lost the connection to {backend.description}") from exc
        return failed_record(spec, f"the run was cancelled ({_one_line(exc)})")
    except Exception as exc:
        return failed_record(spec, f"the task failed: {type(exc).__name__}: "
                                   f"{_one_line(exc)}")


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())[:300] or type(exc).__name__


# --- the whole campaign -------------------------------------------------------------------------
@dataclass
class CampaignOutcome:
    """What :func:`run_campaign` did."""

    out_dir: Path
    plan: CampaignPlan
    already: int
    """Runs recorded before this call."""
    ran: int
    """Runs recorded by this call."""
    errors: int
    """Runs of the campaign recorded with ``status="error"`` (all of them, not only new)."""
    nothing_to_do: bool
    backend: str = ""
    files: list[Path] = field(default_factory=list)

    @property
    def total(self) -> int:
        return self.plan.total

    @property
    def complete(self) -> bool:
        return self.already + self.ran >= self.plan.total


def _run_order(plan: CampaignPlan, specs: list[RunSpec]) -> list[RunSpec]:
    """Runs interleaved by run index within each scenario variant, so early results (and the
    ETA) cover every planner."""
    exp_order: dict[tuple[str, str], int] = {}
    planner_order: dict[str, int] = {}
    for s in plan.specs:
        exp_order.setdefault((s.scenario, s.variant), len(exp_order))
        planner_order.setdefault(s.planner, len(planner_order))
    return sorted(specs, key=lambda s: (exp_order[(s.scenario, s.variant)], s.run_index,
                                        planner_order[s.planner]))


def finish_outputs(out_dir: str | Path, report: bool = True) -> list[Path]:
    """The OMPL logs, ``planner_arena.db`` and (``report``) the report of ``out_dir``."""
    from ompl_terrain.bench.ompl_log import export_ompl
    from ompl_terrain.bench.report import write_report

    logs, db = export_ompl(out_dir)
    files = [*logs, *([db] if db else [])]
    if report:
        files += list(write_report(out_dir))
    return files


def run_campaign(campaign: Campaign | CampaignPlan, out_dir: str | Path, *,
                 workers: int | None = None, scheduler: str | None = None,
                 resume: bool = False, retry_errors: bool = False,
                 connect_timeout_s: float = 5.0, report: bool = True,
                 on_start: Callable[[CampaignPlan, int, int, str], None] | None = None,
                 on_record: Callable[[dict[str, Any], int, int], None] | None = None,
                 on_client: Callable[[Any], None] | None = None) -> CampaignOutcome:
    """Run a campaign into ``out_dir``: the Python form of ``ompl-terrain bench``.

    Bad input (unknown scenario or planner, zero runs, a folder holding a different campaign
    or this one without ``resume``, an unreachable scheduler) raises :class:`BenchError`
    before anything is written. Each finished run is committed to ``out_dir/results.db`` at
    once; ``resume`` runs only the runs without a row (``retry_errors``: also those recorded
    as errors). At the end the OMPL logs, ``planner_arena.db`` and the report are written.

    Callbacks: ``on_start(plan, already, to_run, backend_description)``;
    ``on_record(record, recorded_so_far, total)`` after each run is stored;
    ``on_client(client)`` once the Dask client is connected (tests use it to reach the
    cluster). Ctrl-C (KeyboardInterrupt) stops the cluster and propagates; the runs recorded
    so far stay.
    """
    from ompl_terrain.bench.lock import campaign_lock

    plan = campaign.build() if isinstance(campaign, Campaign) else campaign
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise BenchError(f"--out {out_dir} is not a folder")
    with campaign_lock(out_dir):  # one campaign process per folder (and it is writable)
        return _run_locked(plan, out_dir, workers, scheduler, resume, retry_errors,
                           connect_timeout_s, report, on_start, on_record, on_client)


def _run_locked(plan: CampaignPlan, out_dir: Path, workers: int | None,
                scheduler: str | None, resume: bool, retry_errors: bool,
                connect_timeout_s: float, report: bool,
                on_start: Callable[[CampaignPlan, int, int, str], None] | None,
                on_record: Callable[[dict[str, Any], int, int], None] | None,
                on_client: Callable[[Any], None] | None) -> CampaignOutcome:
    """:func:`run_campaign` with the folder's lock held."""
    from ompl_terrain.bench.prepare import campaign_grid_tasks, prepare_tiles
    from ompl_terrain.bench.store import ResultStore, check_out_dir, inspect_store

    check_out_dir(out_dir, plan, resume)
    done_ids: set[str] = set()
    error_ids: set[str] = set()
    if inspect_store(out_dir) is not None:
        with ResultStore(out_dir) as store:
            done_ids = store.finished_ids()
            error_ids = store.error_ids() if retry_errors else set()
    pending = [s for s in plan.specs if s.run_id not in done_ids or s.run_id in error_ids]
    already = len(plan.specs) - len(pending)
    if not pending:
        files = []
        if report and not (out_dir / "report.html").exists():
            files = finish_outputs(out_dir, report)
        with ResultStore(out_dir) as store:
            errors = len(store.error_ids())
        return CampaignOutcome(out_dir, plan, already, 0, errors, True, "", files)

    backend = Backend(workers, scheduler, connect_timeout_s, max_workers=len(pending))
    ran = 0
    try:
        store = ResultStore.create(out_dir, plan)
        try:
            if error_ids:
                store.forget(error_ids & {s.run_id for s in pending})
            if on_start is not None:
                on_start(plan, already, len(pending), backend.description)
            if on_client is not None:
                on_client(backend.client)
            # The mosaics' per-tile gradient bounds, on the same cluster, before the runs
            # that read them (bench/prepare.py; each tile once, kept for later campaigns).
            prepare_tiles(campaign_grid_tasks(pending), backend)

            def record(rec: dict[str, Any], attempts: int) -> None:
                nonlocal ran
                if store.record(rec, attempts):
                    ran += 1
                if on_record is not None:
                    on_record(rec, already + ran, plan.total)

            execute(backend, _run_order(plan, pending), record)
            errors = len(store.error_ids())
        finally:
            store.close()
    except KeyboardInterrupt:
        backend.abort()
        raise
    finally:
        backend.close()  # nothing left to do after abort()
    files = finish_outputs(out_dir, report)
    return CampaignOutcome(out_dir, plan, already, ran, errors, False, backend.description,
                           files)
