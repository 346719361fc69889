"""Shutting an rclpy context down when a signal may be doing the same.

rclpy installs a SIGINT handler that shuts every context down from its own
thread, outside the lock under which ``try_shutdown`` checks whether the
context is still up.  The two can race: ``try_shutdown`` finds the context up
and then fails with "rcl_shutdown already called".  The node and the tools
that publish call :func:`shut_down` on their way out, so a Ctrl-C at the
wrong moment still ends them cleanly (the replay's publish mode once exited
with a traceback instead of 130, on a loaded machine).
"""

from __future__ import annotations

import rclpy
from rclpy.context import Context


def shut_down(context: Context | None = None) -> None:
    """``rclpy.try_shutdown(context=...)``, but a context that a signal shut down meanwhile is no error."""
    try:
        rclpy.try_shutdown(context=context)
    except RuntimeError:   # rclpy's RCLError
        if rclpy.ok(context=context):
            raise
