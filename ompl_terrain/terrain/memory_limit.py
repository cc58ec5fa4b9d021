"""The byte budget of an out-of-core plan: how much memory the windows it reads may hold.

By default a share (:data:`DEFAULT_SHARE`) of the memory available to the process: the
machine's available memory (psutil), or, where the process runs under a cgroup memory limit
(a container, a systemd slice, a batch job), what that limit leaves, whichever is less. A
caller (``--memory-limit``) may set it in MB instead.
"""

from __future__ import annotations

import math
from pathlib import Path

import psutil

from ompl_terrain.errors import TerrainError

DEFAULT_SHARE = 0.5
"""Share of the available memory a plan may use by default."""

CGROUP_FILES = (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                ("/sys/fs/cgroup/memory/memory.limit_in_bytes",
                 "/sys/fs/cgroup/memory/memory.usage_in_bytes"))
"""``(limit, usage)`` files of cgroup v2 and v1, in that order."""

MB = 2**20


def cgroup_available_bytes(files: tuple[tuple[str, str], ...] = CGROUP_FILES) -> int | None:
    """Bytes the process's cgroup memory limit leaves (limit - usage), or None when no
    limit is set (``max``, or v1's "unlimited" 2**63-ish) or the files are absent."""
    for limit_file, usage_file in files:
        try:
            text = Path(limit_file).read_text().strip()
            usage = int(Path(usage_file).read_text().strip())
        except (OSError, ValueError):
            continue
        if text == "max":
            return None
        try:
            limit = int(text)
        except ValueError:
            continue
        if limit >= 2**60:  # (cgroup v1 writes "no limit" as a page-rounded 2**63 - 1)
            return None
        return max(limit - usage, 0)
    return None


def available_bytes() -> int:
    """Memory available to the process now (B): the machine's, capped by its cgroup's."""
    machine = int(psutil.virtual_memory().available)
    group = cgroup_available_bytes()
    return machine if group is None else min(machine, group)


def memory_limit_bytes(limit_mb: float | None = None, share: float = DEFAULT_SHARE) -> int:
    """The byte budget: ``limit_mb`` (MB, > 0) when given, else ``share`` of
    :func:`available_bytes`. A TerrainError names a bad ``limit_mb``."""
    if limit_mb is None:
        return int(available_bytes() * share)
    if isinstance(limit_mb, bool) or not isinstance(limit_mb, (int, float)) \
            or not math.isfinite(limit_mb) or limit_mb <= 0:
        raise TerrainError(f"memory limit must be a number of MB > 0, got {limit_mb!r}")
    return int(float(limit_mb) * MB)
