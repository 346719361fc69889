"""The wrench subscription, served by a thread of its own that pays per wake-up.

rclpy's executors cost about 110 us per callback (rclpy 7.1.6, measured), more
than classifying a sample.  So the wrench subscription is not handed to the
executor: it is created on the node's handle (names, namespaces and remaps
apply as usual, and the node shows up as its subscriber), and a dedicated
thread waits on it in a persistent wait set, takes every queued message raw
(serialized bytes), and hands the whole drained batch to one callback.

The executor thread keeps the parameters, services, timers and the task
loading; none of them can stall the input stream, and the input stream
cannot starve them (the wait releases the GIL).

This uses rclpy's C extension (``_rclpy.Subscription``, ``_rclpy.WaitSet``)
directly; it is pinned by the rclpy version in requirements/run.txt and
covered by the node tests.

rclpy guards each use of a handle (``with handle:``, two calls into its C
extension), so that a handle destroyed meanwhile is never used.  The thread
holds its subscription, and the ``hold`` handles its callback uses (the node's
result publishers), in use for its whole life instead: a destruction asked
meanwhile waits until the thread ends.  On a machine whose caches go cold
between two messages, each such call costs microseconds.
"""

from __future__ import annotations

import atexit
import contextlib
import threading
import time
from typing import Any, Callable, Sequence
import weakref

import numpy as np
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.type_support import check_is_valid_msg_type

from ..threads import name_os_thread

#: Longest wait before the thread checks whether it should stop (ns).
WAIT_NS = 100_000_000
#: Longest wait for the input thread to be up before ``start``'s ``before_serving`` runs anyway (s).
START_TIMEOUT = 5.0
#: Most messages handed over in one batch (the rest wait for the next round).
MAX_BATCH = 1024
#: Longest time between two checks that the context is still up (s).  After a shutdown the wait and the
#: takes go on working, so this check is what ends the thread; an error in the loop checks at once.
CONTEXT_CHECK = 0.05

#: Inputs whose thread may still run.  A daemon thread still inside rcl's wait when the interpreter
#: finalises is ended by pthread_exit through C++ frames, and that aborts the process (SIGABRT, "terminate
#: called without an active exception"): so every one still running is stopped at exit, while the
#: interpreter is whole.  This happens when a SIGINT lands while the node is being built, after its
#: input thread started but before the caller holds the node to destroy it.
_RUNNING: weakref.WeakSet[WrenchInput] = weakref.WeakSet()


@atexit.register
def _stop_at_exit() -> None:
    for running in list(_RUNNING):
        running.stop()


class WrenchInput:
    """A raw subscription drained by its own thread into ``on_batch(list_of_bytes)``."""

    def __init__(self, node: Node, msg_type: Any, topic: str, qos: QoSProfile,
                 on_batch: Callable[[list[bytes]], None], on_error: Callable[[BaseException], None],
                 on_idle: Callable[[], None] | None = None, hold: Sequence[Any] = ()) -> None:
        check_is_valid_msg_type(msg_type)   # imports the type support
        self._msg_type = msg_type
        self._context = node.context
        with node.handle:
            self._sub = _rclpy.Subscription(node.handle, msg_type, topic, qos.get_c_qos_profile())
        self.topic = self._sub.get_topic_name()
        self._on_batch = on_batch
        self._on_error = on_error
        self._on_idle = on_idle
        self._hold = tuple(hold)   #: rclpy handles (e.g. publishers) held in use while the thread runs
        self._stop = threading.Event()
        self._up = threading.Event()   #: the thread is ready to serve (or has ended)
        self._go = threading.Event()   #: the thread may take messages
        self.coalesce = 0.0   #: seconds to wait after a wake-up before draining (batches at high rates)
        #: Serves the subscription in compiled code for a while, if it can (``(subscription, wait set, guard
        #: condition) -> bool``: False when it cannot, and the thread serves one wake-up itself).
        self.compiled: Callable[[Any, Any, Any], bool] | None = None
        #: Bumped by :meth:`poke`: the compiled loop returns when it changes.
        self.generation = np.zeros(1, dtype=np.int64)
        context = self._context.handle
        assert context is not None   # (a context not yet shut down)
        with context:
            self._guard = _rclpy.GuardCondition(context)
        self._thread = threading.Thread(target=self._run, name=f'wrench input {self.topic}', daemon=True)
        #: The thread's name for the OS (``in /wrench`` for the node), cut to Linux's 15 bytes.
        self.os_thread_name = f'in {self.topic}'.encode()[:15].decode(errors='ignore')
        self.wakeups = 0

    def start(self, before_serving: Callable[[], None] | None = None) -> None:
        """Start serving the subscription; return once the thread holds its handles (or START_TIMEOUT passed).

        ``before_serving`` runs here, in the caller's thread, once the input
        thread is up and before it takes its first message: the last thing
        before the first sample, so whatever it warms is still warm then.  If
        it raises, the input is stopped (as by :meth:`stop`) and the error
        propagates.
        """
        _RUNNING.add(self)
        self._thread.start()
        try:
            # Always wait until the thread holds its handles: a destruction asked after start() returns then
            # waits for the thread (else the thread could find a handle already going, and end at once).
            self._up.wait(START_TIMEOUT)
            if before_serving is not None:
                before_serving()
        except BaseException:
            self.stop()
            raise
        finally:
            self._go.set()

    def _take(self) -> list[bytes]:
        """Every queued message (at most MAX_BATCH), serialized; the thread holds the subscription in use."""
        batch: list[bytes] = []
        while len(batch) < MAX_BATCH:
            taken = self._sub.take_message(self._msg_type, True)
            if taken is None:
                break
            batch.append(taken[0])
        return batch

    def _run(self) -> None:
        name_os_thread(self.os_thread_name)
        with contextlib.ExitStack() as held:
            try:
                for handle in (self._sub, self._guard, *self._hold):   # in use until the thread ends (see the module)
                    held.enter_context(handle)
                wait_set = _rclpy.WaitSet(1, 1, 0, 0, 0, 0, self._context.handle)
                held.enter_context(wait_set)
            except Exception as exc:  # noqa: BLE001 - reported, the thread just ends
                self._on_error(exc)
                return
            finally:
                self._up.set()
            self._serve(wait_set)

    def _serve(self, wait_set: Any) -> None:
        self._go.wait()
        next_check = 0.0
        while not self._stop.is_set():
            try:
                now = time.monotonic()
                if now >= next_check:   # the context, at most every CONTEXT_CHECK s: ok() costs 13 us when cold
                    if not self._context.ok():
                        return
                    next_check = now + CONTEXT_CHECK
                if self.compiled is not None and self.compiled(self._sub, wait_set, self._guard):
                    continue
                wait_set.clear_entities()
                wait_set.add_subscription(self._sub)
                wait_set.add_guard_condition(self._guard)
                wait_set.wait(WAIT_NS)
                if self.coalesce > 0:
                    time.sleep(self.coalesce)   # let more arrive: one wake-up, one batch (stop() waits for it)
                batch = self._take()
                if batch:
                    self.wakeups += 1
                    self._on_batch(batch)
                elif self._on_idle is not None:
                    self._on_idle()
            except Exception as exc:  # noqa: BLE001 - the input must outlive any one batch
                if self._stop.is_set() or not self._context.ok():
                    return
                self._on_error(exc)
                self._stop.wait(0.01)   # a persistent fault must not spin

    def stop(self) -> None:
        """Stop the thread and destroy the subscription (once; later calls do nothing)."""
        if self._stop.is_set():
            return
        self._stop.set()
        self._go.set()   # a thread still held before serving ends now
        self.poke()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=2 * WAIT_NS / 1e9 + 1.0)
        _RUNNING.discard(self)
        self._sub.destroy_when_not_in_use()
        self._guard.destroy_when_not_in_use()

    @property
    def alive(self) -> bool:
        """Whether the input thread still runs."""
        return self._thread.is_alive()

    def poke(self) -> None:
        """Make the compiled loop return to Python now (or after the message it is on), to see a change."""
        self.generation[0] += 1
        try:
            with self._guard:
                self._guard.trigger_guard_condition()
        except Exception:  # noqa: BLE001 - a guard already destroyed: nothing waits on it
            pass

    @property
    def publisher_count(self) -> int:
        """Publishers matched with the subscription."""
        with self._sub:
            return int(self._sub.get_publisher_count())
