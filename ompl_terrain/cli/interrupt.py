"""Ctrl-C during planning: stop the planner and keep its best path."""

from __future__ import annotations

import signal
import sys
from types import FrameType
from typing import Any


class Interrupt:
    """While active, the first Ctrl-C (SIGINT) asks the planner to stop and return what it
    has (its best path so far, in Hybrid-A*'s anytime mode); a second one aborts at once."""

    def __init__(self) -> None:
        self.fired = False
        self._previous: Any = None  # (whatever signal.signal returned: a handler or a code)

    def requested(self) -> bool:
        return self.fired

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.fired:
            raise KeyboardInterrupt
        self.fired = True
        print("\nompl-terrain: interrupted: stopping the planner, keeping its best path "
              "(Ctrl-C again aborts)", file=sys.stderr)

    def __enter__(self) -> Interrupt:
        self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        signal.signal(signal.SIGINT, self._previous)
