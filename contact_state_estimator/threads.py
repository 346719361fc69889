"""The operating system's view of threads: their names (``top -H``, ``ps -L``, perf) and CPU priority."""

from __future__ import annotations

import ctypes
import os
import sys
import threading


def name_os_thread(name: str) -> None:
    """Give the calling thread ``name`` (15 bytes at most) for the OS.

    Python's thread names stay inside Python (before 3.14); Linux only, and best effort.
    """
    if not sys.platform.startswith('linux'):
        return
    try:
        ctypes.CDLL(None).prctl(15, name.encode()[:15], 0, 0, 0)   # 15: PR_SET_NAME
    except (OSError, AttributeError):
        pass


def set_os_nice(value: int) -> None:
    """Set the calling thread's nice value (higher: lower CPU priority; raising it needs no privilege).

    Linux: per thread.  Best effort: elsewhere, or refused, nothing changes.
    """
    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), value)
    except (OSError, AttributeError):
        pass
