"""Tiles' content hashes, remembered on disk by the file's identity.

A tile's cache entries (its decimated-view statistics, its gradient bounds) are keyed by the
BLAKE2b digest of its bytes, which costs a read of the whole file: about 4 ms a 1 km tile,
0.4 s for a 10 x 10 km mosaic's 100, each time a view or a window is keyed. A digest is
remembered in ``folder`` (one small JSON file per tile path, written under a temporary name
and renamed) with the file's identity when it was hashed: its resolved path, size,
modification and status-change times (ns), inode and device. It is used again only while all
of these are unchanged:

* a write to the file changes its modification time, and its status-change time too, which
  no user tool can set back (``touch -d`` and ``rsync -t`` set the modification time only);
* a file replaced by another (``mv``, a fresh copy) has another inode or status-change time;
* an entry whose JSON does not parse, or names another path, is recomputed;
* a digest computed while the file changed (its identity before and after the read differ)
  is returned but not remembered.

So the remembered digest is the content's whenever the identity matches, and a changed tile
is re-hashed, its cache entries then missed (tests/test_repeated_work.py).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from ompl_terrain.terrain.atomic_file import write_atomically

HASH_CHUNK_BYTES = 4 * 2**20
"""Bytes read at a time when hashing a tile's content."""


def content_hash(path: str | os.PathLike[str]) -> str:
    """BLAKE2b digest (hex, 16 bytes) of the file's bytes: a tile's identity, whatever its
    name."""
    digest = hashlib.blake2b(digest_size=16)
    with open(path, "rb") as f:
        while chunk := f.read(HASH_CHUNK_BYTES):
            digest.update(chunk)
    return digest.hexdigest()


def _identity(st: os.stat_result) -> list[int]:
    return [st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino, st.st_dev]


def _entry(folder: Path, resolved: str) -> Path:
    name = hashlib.blake2b(resolved.encode(), digest_size=16).hexdigest()
    return folder / f"{name}.json"


def remembered_hash(path: str | os.PathLike[str], folder: str | os.PathLike[str] | None
                    ) -> str:
    """:func:`content_hash` of ``path``, taken from ``folder`` while the file's identity is
    the one it was hashed with (module doc); without ``folder``, computed."""
    if folder is None:
        return content_hash(path)
    resolved = str(Path(path).resolve())
    before = _identity(os.stat(resolved))
    entry = _entry(Path(folder), resolved)
    try:
        known = json.loads(entry.read_text())
        if known["path"] == resolved and known["identity"] == before:
            return str(known["hash"])
    except (OSError, ValueError, KeyError, TypeError):
        pass  # (absent, half-read or foreign: hashed again)
    digest = content_hash(resolved)
    if _identity(os.stat(resolved)) == before:
        _store(entry, {"path": resolved, "identity": before, "hash": digest})
    return digest


def _store(entry: Path, record: dict[str, object]) -> None:
    """Write to a temporary name and rename: a reader never sees half an entry."""
    try:
        write_atomically(entry, lambda f: f.write(json.dumps(record).encode()))
    except OSError:
        pass  # (a read-only cache: the digest is still right, only not remembered)
