"""The pose subscription on a thread of its own: the latest pose wins, a solved cell is a look-up.

A robot streams its tool pose at 100 Hz to 1 kHz.  Nothing about poses runs
on the executor thread that answers parameters and services, and nothing
pokes the compiled wrench loop: the pose thread (a :class:`.WrenchInput` on
``pose``, raw and drained) takes the queued poses, keeps only the newest,
finds its configuration cell (:class:`..estimation.pose_cells.CellSolver`:
cached at once, or solved on the worker meanwhile) and hands the result to
both wrench paths: the snapshot's :class:`.Fusion` (the Python path) and its
:class:`.MessageModel`'s pose slots (the compiled loop reads them with the
next message).
"""

from __future__ import annotations

import struct
import threading
import time
from typing import Any, Callable

from geometry_msgs.msg import PoseStamped
import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from ..estimation.pose_cells import CellSolver
from ..estimation.poses import planar_pose
from ..estimation.statistics import Statistics
from ..geometry.cones import BoolArray
from ..io.cdr import CdrError, decode_pose
from ..tasks.configuration import ConfigurationTest, PlanarPose
from . import compiled_input
from .wrench_input import WAIT_NS, WrenchInput

POSE_TOPIC = 'pose'
#: Poses: the newest is what counts (DDS keeps one); best effort connects to any publisher.
POSE_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
#: After a wake-up the thread waits this long (s) before it takes the newest pose: a stream faster than
#: 500 Hz costs what 500 Hz does (the poses between are dropped by DDS, the newest wins).  2 ms, not 1: the
#: pose thread's CPU at 1 kHz poses went from ~95 to 58-94 us a wrench (four node-benchmark runs, 2026-12-21:
#: noisy), and a pose used 2 ms later is off by 0.2 mm at 0.1 m/s, against cells of a millimetre.
POSE_PERIOD = 0.002


class PoseInput:
    """The ``pose`` topic, served by its own thread; the configuration of its latest pose, for both wrench paths."""

    def __init__(self, node: Node, snapshot: Callable[[], Any], stats: Statistics,
                 warn: Callable[[str, str], None], on_error: Callable[[BaseException], None]) -> None:
        self._snapshot = snapshot   #: the node's current snapshot (fusion, model, estimator)
        self._stats = stats
        self._warn = warn
        self._lock = threading.Lock()   #: the pose thread and the worker publish one at a time
        self._latest: tuple[ConfigurationTest | None, PlanarPose, float] | None = None
        self.superseded = 0   #: poses taken but dropped for a newer one of the same wake-up
        self.cells = CellSolver(self._on_solved, on_error)
        self._input = WrenchInput(node, PoseStamped, POSE_TOPIC, POSE_QOS, self._on_batch, on_error)
        self._input.os_thread_name = 'pose input'
        self._input.coalesce = POSE_PERIOD
        # rcl's wait and takes called from compiled code where it is built (compiled_input.drain_latest): the
        # Python path's rclpy wait and takes cost about 50 us a wake-up; Python then decodes only the newest.
        self._drain = compiled_input.loaded().drain
        self._buffers: compiled_input.SerializedBuffers | None = None
        if self._drain is not None:
            self._buffers = compiled_input.SerializedBuffers(1024)
            self._data = np.zeros(1024, dtype=np.uint8)
            self._out = np.zeros(3, dtype=np.int64)
            self._input.compiled = self._serve_compiled

    @property
    def loop(self) -> str:
        """What takes the poses: ``compiled`` (rcl called directly) or ``Python`` (rclpy)."""
        return 'compiled' if self._buffers is not None else 'Python'

    def start(self) -> None:
        """Start taking poses."""
        self._input.start()

    def stop(self) -> None:
        """Stop the thread and the worker."""
        self._input.stop()
        self.cells.stop()
        if self._buffers is not None and not self._input.alive:   # (a thread still in a take keeps its buffer)
            self._buffers.close()

    @property
    def topic(self) -> str:
        """The resolved pose topic."""
        return str(self._input.topic)

    def _serve_compiled(self, subscription: Any, wait_set: Any, guard: Any) -> bool:
        """One wake-up in compiled code (:func:`.compiled_input.drain_latest`), the newest pose to _on_latest."""
        assert self._buffers is not None
        out = self._out
        code = self._drain(wait_set.pointer, subscription.pointer, guard.pointer, self._buffers.message,
                           self._buffers.info, self._data, WAIT_NS, int(self._input.coalesce * 1e6), out)
        if code == compiled_input.DUE:
            self._input.wakeups += 1
            self._on_latest(self._data[:int(out[2])].tobytes(), int(out[1]))
        elif code == compiled_input.FALLBACK:   # longer than the loop's buffer (a long frame_id)
            self._input.wakeups += 1
            self._on_latest(self._buffers.taken(), int(out[1]))
        elif code == compiled_input.ERROR:
            raise RuntimeError(f'rcl returned {int(out[0])} in the pose input')
        return True

    def _on_batch(self, raw: list[bytes]) -> None:
        self._on_latest(raw[-1], len(raw))

    def _on_latest(self, data: bytes, taken: int) -> None:
        """The newest of ``taken`` poses of one wake-up (the others are superseded)."""
        self.superseded += taken - 1
        start = time.perf_counter()
        try:
            sec, nanosec, _, seven = decode_pose(data)
        except (CdrError, struct.error, TypeError) as exc:
            self._stats.count_bad_pose()
            self._warn('bad_pose', f'skipping a malformed PoseStamped message: {exc}')
            return
        snapshot = self._snapshot()
        pose = planar_pose(seven[:3], seven[3:], snapshot.estimator.config.sensor.plane)
        if pose is None:
            self._stats.count_bad_pose()
            self._warn('bad_pose', 'skipping a pose with NaN or inf values or a zero quaternion')
            return
        stamp = sec + nanosec * 1e-9
        snapshot.estimator.set_orientation(seven[3:])   # the payload turns with the part (both paths read it)
        test = snapshot.fusion.configuration
        flags, coarse = self.cells.look_up(test, pose) if test is not None else (None, False)
        self._latest = (test, pose, stamp)
        self._publish(snapshot, flags, stamp, coarse)
        self._stats.record_pose(time.perf_counter() - start)

    def _publish(self, snapshot: Any, flags: BoolArray | None, stamp: float, coarse: bool) -> None:
        with self._lock:
            snapshot.fusion.set_pose_flags(flags, stamp, coarse)
            if snapshot.model is not None:
                snapshot.model.write_pose()

    def _on_solved(self, test: ConfigurationTest, pose: PlanarPose, flags: BoolArray, coarse: bool) -> None:
        """The worker solved a cell: if the latest pose is in it, its samples use it from now on.

        A coarse cell is used only while the pose's own cell is not solved.
        """
        latest = self._latest
        if latest is None or latest[0] is not test:
            return
        grid = test.coarse if coarse else test
        if grid.cell_of(latest[1]) != grid.cell_of(pose) or (coarse and test.cached(latest[1]) is not None):
            return
        snapshot = self._snapshot()
        if snapshot.fusion.configuration is test:
            self._publish(snapshot, flags, latest[2], coarse)
