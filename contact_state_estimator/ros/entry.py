"""The node's console script: SIGINT and SIGTERM end it cleanly, with exit 0, at any moment.

The handlers are installed here, before anything heavy is imported (rclpy,
numpy, the task's solvers): a signal that lands while the node starts, loads
a task or serves raises :class:`Stopped` in the main thread, and
:func:`.node.main` winds down from wherever it was (its ``finally`` stops the
node's threads and shuts rclpy down).  rclpy's own handlers are not
installed (``SignalHandlerOptions.NO``), and the executor is spun in short
steps so that the main thread sees a signal within a tenth of a second.
"""

from __future__ import annotations

import signal
import sys
from types import FrameType


class Stopped(BaseException):
    """A SIGINT or SIGTERM: the node ends, cleanly (like KeyboardInterrupt, not an error)."""


def _stop(signum: int, frame: FrameType | None) -> None:
    raise Stopped(signum)


def install() -> None:
    """Make SIGINT and SIGTERM raise :class:`Stopped` in the main thread."""
    for which in (signal.SIGINT, signal.SIGTERM):
        signal.signal(which, _stop)


def main(args: list[str] | None = None) -> int:
    """The ``contact_state_estimator`` console script (0: ended by a signal or normally; 1: could not start)."""
    install()
    try:
        from .node import main as run
        return run(args)
    except Stopped:
        return 0


if __name__ == '__main__':
    sys.exit(main())
