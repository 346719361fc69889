"""The node's console script: SIGINT and SIGTERM end it cleanly, with exit 0, at any moment.

The handlers are installed here, before anything heavy is imported (rclpy,
numpy, the task's solvers): a signal that lands while the node starts, loads
a task or serves raises :class:`Stopped` in the main thread, and
:func:`.node.main` winds down from wherever it was (its ``finally`` stops the
node's threads and shuts rclpy down).  rclpy's own handlers are not
installed (``SignalHandlerOptions.NO``), and the executor is spun in short
steps so that the main thread sees a signal within a tenth of a second.

The signal is also remembered (:func:`stop_requested`): a :class:`Stopped`
raised inside a compiled or foreign call (numba compiling, llvmlite's ctypes
callbacks) can be swallowed ("Exception ignored") or turned into another
error ("returned a result with an exception set"). The node then sees the
request at its next step and still ends with exit 0.  Nor is what such an
interruption leaves behind printed (``sys.unraisablehook``): the swallowed
:class:`Stopped` itself, and any error a half-built object's ``__del__``
raises once a signal has arrived (llvmlite's ``ObjectRef`` interrupted in
its ``__init__`` fails in ``__del__``: seen in CI).  And should the main thread be stuck in
a long compilation meanwhile, the process ends with exit 0 after
:data:`HARD_EXIT` s all the same.

Once the node has wound down, the process ends at once (:func:`_end`), without the
interpreter's finalization: with numba and a task loaded, its final garbage
collection took 0.3-0.4 s on an idle 2-core machine and 2-6 s beside busy
processes, and no Python thread (so not the :data:`HARD_EXIT` timer either) runs
during it.  The rmw context is destroyed first, as finalization would.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from types import FrameType
from typing import Any

#: Seconds after a signal by which the process has ended, cleanly or not (always with exit 0).
HARD_EXIT = 1.0


class Stopped(BaseException):
    """A SIGINT or SIGTERM: the node ends, cleanly (like KeyboardInterrupt, not an error)."""


#: The signals received so far (the main thread's handler appends; anyone may read).
_received: list[int] = []


def stop_requested() -> bool:
    """Whether a SIGINT or SIGTERM has arrived (even if its :class:`Stopped` was swallowed on the way)."""
    return bool(_received)


def _stop(signum: int, frame: FrameType | None) -> None:
    if not _received:   # the first signal: whatever the main thread is doing, the process ends by then
        timer = threading.Timer(HARD_EXIT, _exit_now)
        timer.daemon = True
        timer.start()
    _received.append(signum)
    raise Stopped(signum)


def _exit_now() -> None:
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def _quiet_stops(previous: Any) -> Any:
    """An unraisable hook that drops a swallowed :class:`Stopped`, and after a signal anything at all.

    Before any signal, every other unraisable error is passed on (printed):
    only the ending's own debris is kept quiet.
    """
    def hook(unraisable: Any) -> None:
        if isinstance(unraisable.exc_value, Stopped) or stop_requested():
            return
        previous(unraisable)
    return hook


def install() -> None:
    """Make SIGINT and SIGTERM raise :class:`Stopped` in the main thread."""
    for which in (signal.SIGINT, signal.SIGTERM):
        signal.signal(which, _stop)
    sys.unraisablehook = _quiet_stops(sys.unraisablehook)


def main(args: list[str] | None = None) -> int:
    """The ``contact_state_estimator`` console script (0: ended by a signal or normally; 1: could not start)."""
    install()
    try:
        from .node import main as run
        code = run(args)
    except Stopped:
        code = 0
    except Exception:
        if not stop_requested():
            raise
        code = 0   # a Stopped turned into another error on its way up: still a signal's end
    _end(code)
    return code   # (not reached)


def _end(code: int) -> None:
    """End the process with ``code`` now: the rmw context destroyed, the output flushed, no finalization."""
    try:   # (a second signal meanwhile raises Stopped here: the process still ends with ``code``)
        rclpy = sys.modules.get('rclpy')
        if rclpy is not None:
            try:
                rclpy.get_default_context().destroy()   # (shut down already: this frees it, as finalization would)
            except Exception:  # noqa: BLE001 - ending anyway
                pass
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except Exception:  # noqa: BLE001 - a closed pipe: nothing more to say
                pass
    finally:
        os._exit(code)


if __name__ == '__main__':
    sys.exit(main())
