"""Writing a cache file so that a reader never sees half of it: to a temporary name beside it,
then renamed over it (``os.replace``, atomic on one filesystem). A crash leaves at most a
hidden ``.name.<pid>.<random>.tmp``, removed by the writer when it can."""

from __future__ import annotations

import os
import secrets
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO


def write_atomically(path: Path, write: Callable[[BinaryIO], None]) -> None:
    """Create ``path``'s folder if needed, call ``write`` with a binary file open on a
    temporary name beside ``path``, then rename it to ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        with open(tmp, "wb") as f:
            write(f)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
