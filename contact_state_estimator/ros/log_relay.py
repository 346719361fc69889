"""Warnings and errors from the input threads, throttled there and logged by the executor thread.

rclpy's logger finds its caller's source line with :mod:`inspect` on every
call: about 0.5 ms a call here, and 50-100 ms for the first, which walks every
loaded module's file (measured 2026-12-21: the first "no situation is
compatible" warning held the wrench thread for 105 ms, 100 wrenches late at
1 kHz).  So the wrench and pose threads only queue a message (when its
reason is due: at most one a second per reason) and trigger a guard
condition; the executor thread, which answers parameters and services
anyway, writes the queued messages.  :func:`warm_up` fills :mod:`inspect`'s
module cache at start-up, so that even the first message costs the executor
little.
"""

from __future__ import annotations

import inspect
import math
from queue import Empty, SimpleQueue
import sys
import time
from typing import Any, Callable

#: At most one message a second per reason.
PERIOD = 1.0


class LogRelay:
    """Messages throttled per reason, queued by any thread, written by :meth:`flush` (the executor's)."""

    def __init__(self, logger: Any | None, wake: Callable[[], None] | None = None) -> None:
        """``logger``: rclpy's (None: the messages are dropped); ``wake``: called when a message is queued."""
        self._logger = logger
        self.wake = wake
        self._queue: SimpleQueue[tuple[str, str]] = SimpleQueue()
        self._last: dict[str, float] = {}

    def due(self, reason: str) -> bool:
        """True at most once every :data:`PERIOD` per reason (and then counts as that reason's message)."""
        now = time.monotonic()
        if now - self._last.get(reason, -math.inf) < PERIOD:
            return False
        self._last[reason] = now
        return True

    def warn(self, reason: str, text: str) -> None:
        """Queue a warning if ``reason`` is due."""
        if self.due(reason):
            self._put('warning', text)

    def error(self, reason: str, text: str) -> None:
        """Queue an error if ``reason`` is due."""
        if self.due(reason):
            self._put('error', text)

    def _put(self, level: str, text: str) -> None:
        if self._logger is None:
            return
        self._queue.put((level, text))
        if self.wake is not None:
            self.wake()

    def flush(self) -> None:
        """Write every queued message (the executor thread)."""
        while True:
            try:
                level, text = self._queue.get_nowait()
            except Empty:
                return
            if self._logger is not None:
                getattr(self._logger, level)(text)


def warm_up() -> None:
    """Fill :mod:`inspect`'s module-by-file cache (what rclpy's first log call would do, 50-100 ms)."""
    inspect.getframeinfo(sys._getframe())
