"""Configuration at measured poses without waiting: a solved cell is a look-up, a cold one goes to a worker.

The configuration test solves one pose cell in tens of milliseconds
(:mod:`..tasks.configuration`), while poses come at up to a few kHz.  So the
pose path never solves: :meth:`CellSolver.look_up` answers from the cells
already solved, and hands a cell not yet solved to a worker thread of its own,
the latest request first (an older request is dropped when a newer one comes:
by then the part has moved on).  Meanwhile the pose's samples use the answer
of its coarse cell (:attr:`.ConfigurationTest.coarse`: looser, but sound for
every pose in it) if that is solved, else no configuration at all (every
situation stays possible); the note says which.  The worker solves the
coarse cell first (one solve covers the next poses around), then the fine
one, then, once the poses have left a first cell (the part moves) and while
nothing else is asked, the fine cells around it, nearest first.  Each time
it has solved a cell it calls ``on_solved`` from its own thread, so that the
latest pose can use it at once.

Nothing here imports rclpy: the node's pose thread and the tests use it alike.
"""

from __future__ import annotations

import threading
import time
from typing import Callable

from ..geometry.cones import BoolArray
from ..tasks.configuration import ConfigurationTest, PlanarPose
from ..threads import name_os_thread, set_os_nice

#: What the worker calls when it has solved a cell: (the test it solved for, a pose of the cell, its flags, and
#: whether the cell was the coarse one).
Solved = Callable[[ConfigurationTest, PlanarPose, BoolArray, bool], None]
#: Most neighbouring cells solved ahead around the latest request.
PREFETCH = 26


class CellSolver:
    """Cold configuration cells, solved on a thread of its own, the latest request first."""

    def __init__(self, on_solved: Solved | None = None, on_error: Callable[[BaseException], None] | None = None,
                 ) -> None:
        self._on_solved = on_solved
        self._on_error = on_error
        self._wake = threading.Condition()
        self._pending: tuple[ConfigurationTest, PlanarPose] | None = None
        self._stopping = False
        self._solving = False
        self.requested = 0   #: cold cells asked for
        self.moved = 0       #: requests for another cell than the one before (the part moves)
        self._last: tuple[int, int, int] | None = None
        self.dropped = 0     #: requests replaced by a newer one before the worker took them
        self.solved = 0      #: cells the worker solved
        self.seconds = 0.0   #: time spent solving, in all
        self.longest = 0.0   #: the longest solve (s)
        self._thread = threading.Thread(target=self._run, name='pose cells', daemon=True)
        self._thread.start()

    def look_up(self, test: ConfigurationTest, pose: PlanarPose) -> tuple[BoolArray | None, bool]:
        """(the pose's flags, whether they are its coarse cell's).

        Its own cell's flags if solved; else the cell is asked of the worker, and the coarse cell's flags
        are given if that is solved, else None.
        """
        flags = test.cached(pose)
        if flags is not None:
            return flags, False
        self.request(test, pose)
        return test.coarse.cached(pose), True

    def request(self, test: ConfigurationTest, pose: PlanarPose) -> None:
        """Ask the worker to solve the cell of ``pose`` (replacing any request it has not taken yet)."""
        cell = test.cell_of(pose)
        with self._wake:
            if self._pending is not None:
                self.dropped += 1
            self._pending = (test, pose)
            self.requested += 1
            if self._last is not None and cell != self._last:
                self.moved += 1
            self._last = cell
            self._wake.notify()

    @property
    def busy(self) -> bool:
        """Whether a request waits or is being solved."""
        return self._pending is not None or self._solving

    def _take(self) -> tuple[ConfigurationTest, PlanarPose] | None:
        """The newest request, waiting for one; None when stopping."""
        with self._wake:
            while self._pending is None and not self._stopping:
                self._wake.wait()
            if self._stopping:
                return None
            request, self._pending = self._pending, None
            self._solving = True
            return request

    def _run(self) -> None:
        name_os_thread('pose cells')
        set_os_nice(19)   # the lowest priority: a solve must not delay the wrench and pose threads
        while True:
            request = self._take()
            if request is None:
                return
            test, pose = request
            try:
                ahead = [(test.coarse, pose, True), (test, pose, False)]
                if self.moved:   # the part has moved out of a cell: the next ones are likely near
                    ahead += [(test, near, False) for near in test.neighbours(pose)[:PREFETCH]]
                for grid, where, coarse in ahead:
                    if self._pending is not None or self._stopping:
                        break   # a newer pose: it goes first
                    if grid.cached(where) is not None:
                        continue
                    start = time.perf_counter()
                    flags = grid.compatible(where)
                    spent = time.perf_counter() - start
                    self.solved += 1
                    self.seconds += spent
                    self.longest = max(self.longest, spent)
                    if self._on_solved is not None and not self._stopping:
                        self._on_solved(test, where, flags, coarse)
            except Exception as exc:  # noqa: BLE001 - the worker outlives any one cell
                if self._on_error is not None:
                    self._on_error(exc)
            finally:
                self._solving = False

    def wait_for(self, test: ConfigurationTest, pose: PlanarPose, timeout: float) -> bool:
        """Wait until ``pose``'s own cell is solved (tests); True if so within ``timeout`` s."""
        deadline = time.monotonic() + timeout
        while test.cached(pose) is None:
            if time.monotonic() > deadline:
                return False
            time.sleep(0.002)
        return True

    def wait_idle(self, timeout: float) -> bool:
        """Wait until nothing is pending or being solved (tests); True if so within ``timeout`` s."""
        deadline = time.monotonic() + timeout
        while self.busy:
            if time.monotonic() > deadline:
                return False
            time.sleep(0.002)
        return True

    def stop(self) -> None:
        """End the worker (a cell being solved is finished first, its result dropped)."""
        with self._wake:
            self._stopping = True
            self._pending = None
            self._wake.notify()
        if self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)
