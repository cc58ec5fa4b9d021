"""The files of the on-disk cache (:func:`~ompl_terrain.terrain.overview.cache_root`): what
it holds, and removing them.

A cache folder holds the tiles' partial statistics and the finished decimated views
(:mod:`ompl_terrain.terrain.overview`), the per-tile gradient bounds of ``prepare``
(:mod:`ompl_terrain.terrain.tile_grids`, in ``grids/``), the tiles' remembered content
hashes (:mod:`ompl_terrain.terrain.tile_hashes`, in ``hashes/``) and, after a crash, the
temporaries of :mod:`ompl_terrain.terrain.atomic_file`. Every one of them is rebuilt from the
tiles when missing, so removing them costs time on the next plan, never a result. Stale
entries (of tiles since edited, or views of other parameters) are never removed by the
planner itself: this module is how a user does it.

Only files named as the cache names them, in the folders it writes, are counted or removed,
so a cache directory pointed at a folder of other files by mistake loses none of them.
numba's compiled kernels are not in this cache (they sit beside the package's modules).
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass
from pathlib import Path

_HEX = r"[0-9a-f]{32}"
_TMP = re.compile(r"\..+\.[0-9]+\.[0-9a-f]{8}\.tmp")
KINDS = (
    ("tile statistics", re.compile(rf"{_HEX}\.npz")),
    ("decimated views", re.compile(rf"view-{_HEX}\.npz")),
    ("gradient bounds", re.compile(rf"{_HEX}\.(bound|valid)\.npy")),
    ("content hashes", re.compile(rf"{_HEX}\.json")),
    ("unfinished writes", _TMP),
)
"""``(kind, file name pattern)`` of every file the cache writes."""

_FOLDER_KINDS = {"hashes": ("content hashes",), "grids": ("gradient bounds",)}
"""The kinds a folder of that name holds (any other folder: statistics and views)."""
_TOP_KINDS = ("tile statistics", "decimated views")


@dataclass(frozen=True)
class CacheKind:
    """The files of one kind in a cache folder: how many, and their size (bytes)."""

    kind: str
    files: int
    size_bytes: int


def kind_of(path: Path) -> str | None:
    """The kind of cache file ``path`` names (:data:`KINDS`) in the folder it sits in (a
    ``hashes/`` folder holds content hashes, ``grids/`` gradient bounds, any other folder
    statistics and views; unfinished writes anywhere), or None for any other file."""
    allowed = _FOLDER_KINDS.get(path.parent.name, _TOP_KINDS)
    for kind, pattern in KINDS:
        if pattern.fullmatch(path.name) and (kind in allowed or pattern is _TMP):
            return kind
    return None


def _folders(root: Path) -> list[Path]:
    """The folders the cache writes into, under ``root`` (the default root's
    ``decimated/`` and ``grids/``, or a cache of ``plan --dtm``'s own: the root itself,
    ``grids/``; each with its ``hashes/``): never anything deeper, so a root pointed at a
    large folder by mistake is not walked."""
    tops = [root, root / "decimated", root / "grids"]
    return [f for top in tops for f in (top, top / "hashes")]


def _cache_files(root: Path) -> list[tuple[Path, str]]:
    """Every file in the cache's folders under ``root`` that the cache wrote, with its
    kind."""
    out = []
    for folder in _folders(root):
        if not folder.is_dir():
            continue
        for path in sorted(folder.iterdir()):
            if path.is_file() and not path.is_symlink() and (kind := kind_of(path)) is not None:
                out.append((path, kind))
    return out


def cache_usage(root: Path) -> list[CacheKind]:
    """The cache files under ``root`` by kind, in :data:`KINDS`' order (kinds with no file
    left out); an empty list when ``root`` does not exist."""
    files: dict[str, int] = {}
    sizes: dict[str, int] = {}
    for path, kind in _cache_files(root):
        files[kind] = files.get(kind, 0) + 1
        sizes[kind] = sizes.get(kind, 0) + path.stat().st_size
    return [CacheKind(kind, files[kind], sizes[kind]) for kind, _ in KINDS if kind in files]


def clear_cache(root: Path, older_than_s: float = 0.0, now_s: float | None = None
                ) -> CacheKind:
    """Remove the cache files under ``root`` last modified at least ``older_than_s`` (s)
    before ``now_s`` (default: now; 0: every one), and the folders that leaves empty.
    Returns what was removed, as one :class:`CacheKind` named ``"removed"``. A file another
    process removed first is skipped. Only for when no plan is using the cache: a plan that
    finds a file gone rebuilds it, but one removed while it is read may fail that plan."""
    if not older_than_s >= 0.0:
        raise ValueError(f"older_than_s must be >= 0 s, got {older_than_s!r}")
    now_s = time.time() if now_s is None else now_s
    removed, removed_bytes = 0, 0
    folders: set[Path] = set()
    for path, _kind in _cache_files(root):
        try:
            st = path.stat()
            if now_s - st.st_mtime < older_than_s:
                continue
            path.unlink()
        except FileNotFoundError:
            continue
        removed += 1
        removed_bytes += st.st_size
        folders.add(path.parent)
    for folder in sorted(folders, key=lambda p: len(p.parts), reverse=True):
        # The cache's own subfolders (grids/, hashes/), deepest first, never root itself.
        while folder != root and root in folder.parents and folder.is_dir() \
                and not any(folder.iterdir()):
            folder.rmdir()
            folder = folder.parent
    return CacheKind("removed", removed, removed_bytes)
