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

from contextlib import contextmanager
from typing import Iterator

import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException


def shut_down(context: Context | None = None) -> None:
    """``rclpy.try_shutdown(context=...)``, but a context that a signal shut down meanwhile is no error."""
    try:
        rclpy.try_shutdown(context=context)
    except RuntimeError:   # rclpy's RCLError
        if rclpy.ok(context=context):
            raise


@contextmanager
def interrupted_when_shut_down(context: Context | None = None) -> Iterator[None]:
    """Inside: rclpy failing because a signal shut ``context`` down raises KeyboardInterrupt instead.

    rclpy's SIGINT handler shuts the context down from its own thread.  A call the main thread is in
    at that moment (a publisher's ``get_subscription_count``, an executor's ``spin_once``) then fails
    with "context is invalid" before Python's KeyboardInterrupt arrives: a tool would end with that
    traceback instead of its exit code for a Ctrl-C (seen on a loaded machine).  An error while the
    context is still up is raised as it is.
    """
    try:
        yield
    except (RuntimeError, ExternalShutdownException) as exc:   # RuntimeError: rclpy's RCLError
        if rclpy.ok(context=context):
            raise
        raise KeyboardInterrupt from exc
