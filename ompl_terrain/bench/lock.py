"""One campaign process per output folder: an advisory lock file with its holder's pid and host.

Two ``bench`` runs into one ``--out`` (started together, or both with ``--resume``) both ran
every run, and the loser reported "recorded 0 runs": the database stayed intact, but the
compute was spent twice. :func:`campaign_lock` takes ``DIR/.campaign.lock`` with
``fcntl.flock`` for the whole campaign; a second process is refused at once with a message
naming the holder. The kernel drops the lock when its holder exits, even when killed, so a
lock file left behind is never stale.
"""

from __future__ import annotations

import json
import os
import socket
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ompl_terrain.bench.campaign import BenchError

LOCK_FILE = ".campaign.lock"


@contextmanager
def campaign_lock(out_dir: str | Path) -> Iterator[Path]:
    """Hold ``out_dir``'s campaign lock for the block (creating the folder); raise
    :class:`BenchError` when another process holds it, or when the folder is not
    writable."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock, as before
        yield Path(out_dir) / LOCK_FILE
        return
    out = Path(out_dir)
    path = out / LOCK_FILE
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as exc:
        raise BenchError(f"--out {out} is not writable: {exc.strerror or exc}") from exc
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise BenchError(f"{out} is in use by another campaign ({_holder(fd)}); wait "
                             "for it to finish, or choose another --out") from None
        holder = {"pid": os.getpid(), "host": socket.gethostname(),
                  "started_at": time.strftime("%Y-%m-%d %H:%M:%S")}
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(holder) + "\n").encode(), 0)
        yield path
    finally:
        os.close(fd)  # releases the lock
        if created:
            _remove_if_untouched(out, path)


def _remove_if_untouched(out: Path, path: Path) -> None:
    """Remove a folder this run created when it holds nothing but the lock: the run was
    refused before anything was written (bad input) and leaves no trace."""
    try:
        if [p.name for p in out.iterdir()] == [LOCK_FILE]:
            path.unlink()
            out.rmdir()
    except OSError:
        pass


def _holder(fd: int) -> str:
    """Who holds the lock, from what it wrote into the file."""
    try:
        info = json.loads(os.pread(fd, 4096, 0).decode() or "{}")
        return (f"pid {info['pid']} on {info['host']}, started {info['started_at']}")
    except (OSError, ValueError, KeyError, TypeError):
        return "a process that has not written its name yet"
