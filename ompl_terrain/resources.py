"""Process resources: peak memory, an address-space limit for a block, and telling an
allocation failure from other errors. Used by the benchmark's runs and by ``plan`` and
``compare``'s ``--memory-limit``.

Linux facts come from ``/proc/self``; elsewhere the functions report "unsupported" (None or
False) rather than guessing.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

#: Messages of an allocation that failed under an address-space limit: Python's MemoryError
#: text, a C++ ``std::bad_alloc``, numpy's "Unable to allocate", a thread that could not get
#: its stack, and a shared library that could not be mapped (an import under the limit).
_OUT_OF_MEMORY_TEXT = ("bad_alloc", "Cannot allocate memory", "Resource temporarily unavailable",
                       "Unable to allocate", "failed to map segment")


def _proc_status_kb(field: str) -> int | None:
    """A ``kB`` field of ``/proc/self/status`` (``VmSize``, ``VmHWM`` ...), else None."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(field + ":"):
                    return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        return None
    return None


def reset_peak_rss() -> bool:
    """Reset this process's peak RSS (Linux ``/proc/self/clear_refs``); False if unsupported."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def peak_rss_mb() -> float | None:
    """Peak resident set size of this process (MB): ``VmHWM``, else ``ru_maxrss``."""
    kb = _proc_status_kb("VmHWM")
    if kb is not None:
        return kb / 1024.0
    try:
        import resource
        import sys

        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return rss / (1024.0 * 1024.0) if sys.platform == "darwin" else rss / 1024.0
    except (ImportError, OSError):
        return None


@contextlib.contextmanager
def memory_limit(limit_mb: float | None) -> Iterator[bool]:
    """Limit this process's address space to its current size + ``limit_mb`` (soft
    ``RLIMIT_AS``) for the block, then restore it. Yields whether the limit is in force
    (False without ``resource``/``/proc``, without a limit, or when the hard limit is lower)."""
    if not limit_mb:
        yield False
        return
    try:
        import resource
    except ImportError:  # pragma: no cover - not POSIX
        yield False
        return
    size_kb = _proc_status_kb("VmSize")
    try:
        soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    except (OSError, ValueError):
        yield False
        return
    if size_kb is None:
        yield False
        return
    new = size_kb * 1024 + int(limit_mb * 1024 * 1024)
    if hard != resource.RLIM_INFINITY and new > hard:
        new = hard
    if soft != resource.RLIM_INFINITY and soft < new:
        yield False  # a tighter limit is already set
        return
    try:
        resource.setrlimit(resource.RLIMIT_AS, (new, hard))
    except (OSError, ValueError):
        yield False
        return
    try:
        yield True
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def out_of_memory(exc: BaseException) -> bool:
    """Whether an exception is an allocation failure (Python, C++, a thread that could not
    get its stack, or a library that could not be mapped under the address-space limit)."""
    if isinstance(exc, MemoryError):
        return True
    text = str(exc)
    return any(s in text for s in _OUT_OF_MEMORY_TEXT)
