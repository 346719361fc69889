"""Naming threads where the operating system shows them (``top -H``, ``ps -L``, perf)."""

from __future__ import annotations

import ctypes
import sys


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
