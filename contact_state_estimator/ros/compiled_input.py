"""The wrench input's compiled loop: rcl's wait, take and publish called from numba, with no Python between.

At 1 kHz the Python interpreter itself costs the node more than its work:
an rclpy echo that only takes each input and publishes the node's two
pre-serialized outputs cost 115–125 µs a message here, the same loop
compiled with numba 72–76, and in C 67 (docs/performance.md).  So, where
numba is installed, the input thread runs :func:`serve`: one compiled
function that waits on the subscription, takes each message serialized,
runs :mod:`..compiled.message_path` on it (classify, encode, track, encode)
and publishes both outputs, calling librcl directly (``rcl_wait``,
``rcl_take_serialized_message``, ``rcl_publish_serialized_message``, on the
handles rclpy made).  It hands control back to Python:

- when a message is not the usual one (the Python path then handles it:
  malformed input, a frame mismatch, a value not finite); a stale or missing
  pose does not make it return: the sample is not filtered by configuration,
  and its note says why (poses reach it through the model's pose slots,
  without a poke);
- when something changes: :meth:`CompiledInput.poke` bumps a generation
  number and triggers a guard condition in the wait set (a parameter set, a
  reset, a tare);
- after a run of at most ``period`` ns (the node's ``RUN_NS``, 0.1 s), so
  that the node asks who subscribes, and merges the loop's counts into its
  statistics and the tracker's state into the tracker (and, while no input
  comes, flushes an on_change run that is due);
- on an rcl error (raised in the input thread, as the Python path would).

It serves both output modes, without a tare, markers or ``input.coalesce``;
the Python path serves the rest, with the same results byte for byte.  In
on_change it runs the output policy's run itself (:func:`..compiled.message_path.run_step`):
each input is classified, tracked and encoded, then published at once, held
as the run's latest result, or published after the held one, and the run
goes back into the :class:`.OutputPolicy` on return.  It needs
numba; ``CONTACT_STATE_ESTIMATOR_COMPILED_INPUT=off`` turns it off alone, and
``CONTACT_STATE_ESTIMATOR_COMPILED=off`` with the other compiled loops.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
import os
import sys
import threading
from typing import Any

import numpy as np

from .. import compiled
from ..compiled import message_path as mp
from ..estimation.statistics import (
    LIVE,
    LIVE_CLASSIFIED,
    LIVE_EMPTY,
    LIVE_PUBLISHED,
    LIVE_RETURN_CODE,
    LIVE_UNINFORMATIVE,
    LIVE_UNSENT,
    LIVE_WAKEUPS,
    Statistics,
)
from .message_model import MessageModel

#: 'off' (or 0, false, no): the Python input loop, with the compiled inner loops still in use
ENV = 'CONTACT_STATE_ESTIMATOR_COMPILED_INPUT'
# rcl's return codes (rcl/types.h)
RCL_RET_OK, RCL_RET_TIMEOUT, RCL_RET_SUBSCRIPTION_TAKE_FAILED = 0, 2, 401
# why serve() returned
CHANGED, DUE, IDLE, FALLBACK, ERROR = 0, 1, 2, 3, 4
# counters: the statistics' live counts (int64), which the loop adds to as it goes; times (float64): the run's
# classification times, merged into the statistics on return
CLASSIFIED, UNINFORMATIVE, PUBLISHED, UNSENT, EMPTY, WAKEUPS, RETURN_CODE = (
    LIVE_CLASSIFIED, LIVE_UNINFORMATIVE, LIVE_PUBLISHED, LIVE_UNSENT, LIVE_EMPTY, LIVE_WAKEUPS, LIVE_RETURN_CODE)
TOTAL, MAXIMUM = 0, 1


@dataclass(frozen=True)
class Loaded:
    """The compiled loop and the message path it runs (None each where unavailable), and why."""

    serve: Any
    classify_message: Any
    track_message: Any
    status: str
    drain: Any = None   #: :func:`drain_latest`, compiled (the pose thread's wait and takes)


_lock = threading.Lock()
_loaded: Loaded | None = None


def _build() -> Loaded:
    setting = os.environ.get(ENV, '').strip().lower()
    if setting in compiled.OFF:
        return Loaded(None, None, None, f'the Python path ({ENV}={os.environ[ENV]})')
    loops = compiled.loops()
    if loops is None:
        return Loaded(None, None, None, f'the Python path (inner loops: {compiled.status()})')
    try:
        import numba

        def jit(function: Any) -> Any:
            return numba.njit(cache=True, nogil=True)(function)
        inner = compiled.inner_loops
        classify, track = mp.compile_with(jit, {'separating_axis_flags': jit(inner.separating_axis_flags),
                                                'tracker_step': jit(inner.tracker_step)})
        rcl = rcl_functions()
        run = mp.compile_run_with(jit)
        put = jit(compiled._calling(put_out, publish=rcl['publish']))
        send_one = jit(compiled._calling(send, put_out=put, set_samples=run['set_samples']))
        serve_loop = jit(compiled._calling(serve, **rcl, **run, classify_message=classify, track_message=track,
                                           send=send_one, put_out=put, count_sample=jit(count_sample)))
        u64, array = numba.types.uint64, numba.types.Array   # typed: compiled here, so that warm() caches it
        drain = numba.njit(numba.types.int64(u64, u64, u64, array(u64, 1, 'C'), array(u64, 1, 'C'),
                                             array(numba.types.uint8, 1, 'C'), numba.types.int64, numba.types.int64,
                                             array(numba.types.int64, 1, 'C')),
                           cache=True, nogil=True)(compiled._calling(drain_latest, **rcl))
    except Exception as exc:  # noqa: BLE001 - any failure leaves the Python path working
        return Loaded(None, None, None, f'the Python path (the compiled input failed to build: {exc})')
    return Loaded(serve_loop, classify, track, f'compiled (numba {loops.version}, rcl called directly)', drain)


def rcl_functions() -> dict[str, Any]:
    """The C functions :func:`serve` calls, by the names it calls them, as numba external functions.

    Pointers are passed as uint64.  Loads librcutils and librcl (from the
    loader's path) so that numba can link them.
    """
    import llvmlite.binding as llvm
    from numba import types

    for library in ('librcutils.so', 'librcl.so'):
        llvm.load_library_permanently(library)
    u64, i32, i64 = types.uint64, types.int32, types.int64
    return dict(steady=types.ExternalFunction('rcutils_steady_time_now', i32(u64)),
                clear=types.ExternalFunction('rcl_wait_set_clear', i32(u64)),
                add_subscription=types.ExternalFunction('rcl_wait_set_add_subscription', i32(u64, u64, u64)),
                add_guard=types.ExternalFunction('rcl_wait_set_add_guard_condition', i32(u64, u64, u64)),
                wait=types.ExternalFunction('rcl_wait', i32(u64, i64)),
                take=types.ExternalFunction('rcl_take_serialized_message', i32(u64, u64, u64, u64)),
                publish=types.ExternalFunction('rcl_publish_serialized_message', i32(u64, u64, u64)),
                copy=types.ExternalFunction('memcpy', u64(u64, u64, u64)),
                sleep_us=types.ExternalFunction('usleep', i32(types.uint32)))


def loaded() -> Loaded:
    """The compiled :func:`serve` and its message path (compiled on first use), or Nones and why not."""
    global _loaded
    if _loaded is None:
        with _lock:
            if _loaded is None:
                _loaded = _build()
    return _loaded


def reset() -> None:
    """Forget what was loaded, so that the next :func:`loaded` looks again (tests, after changing ENV)."""
    global _loaded
    with _lock:
        _loaded = None


def serve(wait_set: int, subscription: int, guard: int, results: int, estimates: int, message: np.ndarray,
          info: np.ndarray, outputs: np.ndarray, generation: np.ndarray, expected: int, period: int,
          counters: np.ndarray, times: np.ndarray, tracking: bool,
          cfg_f: np.ndarray, cfg_i: np.ndarray, frame: np.ndarray, augmented: np.ndarray,
          piece_start: np.ndarray, piece_axes: np.ndarray, target_start: np.ndarray, target_pieces: np.ndarray,
          subsets_t: np.ndarray, pose: np.ndarray, pose_f: np.ndarray, pose_i: np.ndarray, task: np.ndarray,
          names: np.ndarray, starts: np.ndarray,
          notes: np.ndarray, note_starts: np.ndarray, scratch: np.ndarray, scratch_bytes: np.ndarray,
          compatible: np.ndarray, fused: np.ndarray, result: np.ndarray, estimate: np.ndarray,
          out_i: np.ndarray, belief: np.ndarray, move: np.ndarray, explain: np.ndarray, proper: np.ndarray,
          rate: np.ndarray, prior: np.ndarray, state_f: np.ndarray, state_i: np.ndarray, data: np.ndarray,
          run_f: np.ndarray, run_i: np.ndarray, key: np.ndarray, held_result: np.ndarray,
          held_estimate: np.ndarray) -> int:
    """Serve the subscription until a reason to return (CHANGED, DUE, IDLE, FALLBACK, ERROR); compiled only.

    The handles are rcl pointers (rclpy's ``.pointer``).  ``message`` is an
    ``rcutils_uint8_array_t`` (8 words: buffer, length, capacity,
    allocator) that the takes fill; on FALLBACK it holds the message to hand
    to the Python path.  ``outputs`` holds two of them (2, 8), whose buffer
    and length are set here to ``result`` and ``estimate`` before each
    publish.  Returns CHANGED as soon as ``generation[0]`` is not
    ``expected``, DUE ``period`` ns after it started (rcutils' steady clock),
    IDLE when a wait reaches that with nothing to take.
    """
    now = np.zeros(2, dtype=np.int64)
    steady(now.ctypes.data)
    deadline = now[0] + period
    while True:
        if generation[0] != expected:
            return CHANGED
        steady(now.ctypes.data)
        if now[0] >= deadline:
            return DUE
        clear(wait_set)
        add_subscription(wait_set, subscription, 0)
        add_guard(wait_set, guard, 0)
        code = wait(wait_set, deadline - now[0])
        if code == RCL_RET_TIMEOUT:
            return IDLE
        if code != RCL_RET_OK:
            counters[RETURN_CODE] = code
            return ERROR
        took = 0
        while generation[0] == expected:
            code = take(subscription, message.ctypes.data, info.ctypes.data, 0)
            if code == RCL_RET_SUBSCRIPTION_TAKE_FAILED:
                break
            if code != RCL_RET_OK:
                counters[RETURN_CODE] = code
                return ERROR
            if took == 0:
                counters[WAKEUPS] += 1
            took += 1
            n = np.int64(message[1])
            if n > data.shape[0]:
                return FALLBACK
            copy(data.ctypes.data, message[0], n)
            steady(now.ctypes.data)
            if classify_message(data, n, cfg_f, cfg_i, frame, augmented, piece_start, piece_axes, target_start,
                                target_pieces, subsets_t, pose, pose_f, pose_i, task, names, starts, scratch,
                                scratch_bytes, compatible, fused, result, out_i) != mp.HANDLED:
                return FALLBACK
            steady(now.ctypes.data + 8)
            seconds = (now[1] - now[0]) * 1e-9
            times[TOTAL] += seconds
            times[MAXIMUM] = max(times[MAXIMUM], seconds)
            if run_i[mp.ON_CHANGE]:   # the tracker first: its estimate and fused set are part of the run's key
                if tracking:
                    track_message(data, cfg_f, cfg_i, fused, belief, move, explain, proper, rate, prior, state_f,
                                  state_i, task, names, starts, notes, note_starts, scratch, scratch_bytes, estimate,
                                  out_i)
                close, samples = run_step(compatible, fused, state_i[mp.ESTIMATE_AT], tracking, now[1] * 1e-9, run_f,
                                          run_i, key)
                if close > 0:
                    code = send(results, estimates, outputs, held_result, run_i[mp.HELD_LENGTH], held_estimate,
                                run_i[mp.HELD_ESTIMATE_LENGTH], close, run_i, counters)
                    if code != RCL_RET_OK:
                        return ERROR
                if samples > 0:
                    code = send(results, estimates, outputs, result, out_i[mp.RESULT_LENGTH], estimate,
                                out_i[mp.ESTIMATE_LENGTH] if tracking else 0, samples, run_i, counters)
                    if code != RCL_RET_OK:
                        return ERROR
                else:   # the run goes on: this input is its result so far
                    run_i[mp.HELD_LENGTH] = hold(result, out_i[mp.RESULT_LENGTH], held_result)
                    run_i[mp.HELD_ESTIMATE_LENGTH] = (hold(estimate, out_i[mp.ESTIMATE_LENGTH], held_estimate)
                                                      if tracking else 0)
                count_sample(counters, out_i)
                continue
            if cfg_i[mp.TO_SITUATIONS]:   # published before the tracker runs, as on the Python path
                if put_out(results, outputs, 0, result, out_i[mp.RESULT_LENGTH], counters) != RCL_RET_OK:
                    return ERROR
                counters[PUBLISHED] += 1
            else:
                counters[UNSENT] += 1
            # counted once its result is out (other threads read these as they change: a sample received
            # has its result published or counted unsent)
            count_sample(counters, out_i)
            if tracking:
                track_message(data, cfg_f, cfg_i, fused, belief, move, explain, proper, rate, prior, state_f,
                              state_i, task, names, starts, notes, note_starts, scratch, scratch_bytes, estimate, out_i)
                if cfg_i[mp.TO_ESTIMATE]:
                    if put_out(estimates, outputs, 1, estimate, out_i[mp.ESTIMATE_LENGTH], counters) != RCL_RET_OK:
                        return ERROR


def drain_latest(wait_set: int, subscription: int, guard: int, message: np.ndarray, info: np.ndarray,
                 data: np.ndarray, wait_ns: int, settle_us: int, out: np.ndarray) -> int:
    """One wake-up of a latest-wins input (the poses): wait, let ``settle_us`` pass, take every queued message.

    Compiled only; the handles are rcl pointers, ``message`` and ``info`` as
    for :func:`serve`.  Returns IDLE (the wait timed out, or a guard
    condition woke it with nothing to take), ERROR (rcl's code in
    ``out[0]``), FALLBACK (the last message is longer than ``data``: it is
    still in ``message``), or DUE: ``out[1]`` messages were taken and the
    last one's ``out[2]`` bytes are in ``data``.  What rclpy's wait and
    takes cost the pose thread (about 50 us a wake-up here) becomes a few.
    """
    clear(wait_set)
    add_subscription(wait_set, subscription, 0)
    add_guard(wait_set, guard, 0)
    code = wait(wait_set, wait_ns)
    if code == RCL_RET_TIMEOUT:
        return IDLE
    if code != RCL_RET_OK:
        out[0] = code
        return ERROR
    if settle_us > 0:
        sleep_us(settle_us)   # let more arrive: one wake-up takes them all, the newest wins
    taken = 0
    while True:
        code = take(subscription, message.ctypes.data, info.ctypes.data, 0)
        if code == RCL_RET_SUBSCRIPTION_TAKE_FAILED:
            break
        if code != RCL_RET_OK:
            out[0] = code
            return ERROR
        taken += 1
    out[1] = taken
    if taken == 0:
        return IDLE
    n = np.int64(message[1])
    if n > data.shape[0]:
        return FALLBACK
    copy(data.ctypes.data, message[0], n)
    out[2] = n
    return DUE


def send(results: int, estimates: int, outputs: np.ndarray, result: np.ndarray, result_length: int,
         estimate: np.ndarray, estimate_length: int, samples: int, run_i: np.ndarray, counters: np.ndarray) -> int:
    """on_change: publish one result standing for ``samples`` (where listened to), and its estimate (if any)."""
    if run_i[mp.SEND_SITUATIONS]:
        set_samples(result, result_length, samples)
        code = put_out(results, outputs, 0, result, result_length, counters)
        if code != RCL_RET_OK:
            return code
        counters[PUBLISHED] += 1
    else:
        counters[UNSENT] += 1
    if run_i[mp.SEND_ESTIMATE] and estimate_length > 0:
        set_samples(estimate, estimate_length, samples)
        return put_out(estimates, outputs, 1, estimate, estimate_length, counters)
    return RCL_RET_OK


def put_out(publisher: int, outputs: np.ndarray, row: int, buffer: np.ndarray, length: int,
            counters: np.ndarray) -> int:
    """Publish ``buffer[:length]`` (serialized) through the ``rcutils_uint8_array_t`` ``outputs[row]``; rcl's code."""
    outputs[row, 0] = buffer.ctypes.data
    outputs[row, 1] = length
    code = publish(publisher, outputs.ctypes.data + 64 * row, 0)
    if code != RCL_RET_OK:
        counters[RETURN_CODE] = code
    return int(code)


def count_sample(counters: np.ndarray, out_i: np.ndarray) -> None:
    """Count one classified sample in the live counts (and whether it was uninformative, or empty)."""
    counters[UNINFORMATIVE] += out_i[mp.UNINFORMATIVE]
    counters[EMPTY] += out_i[mp.EMPTY]
    counters[CLASSIFIED] += 1


# placeholders for the names serve() calls (bound to compiled functions by _build)
steady: Any = None
clear: Any = None
add_subscription: Any = None
add_guard: Any = None
wait: Any = None
take: Any = None
publish: Any = None
copy: Any = None
sleep_us: Any = None
classify_message: Any = None
track_message: Any = None
run_step: Any = None
set_samples: Any = None
hold: Any = None


class _Allocator(ctypes.Structure):
    _fields_ = [(f'f{i}', ctypes.c_void_p) for i in range(5)]   # rcutils_allocator_t: 4 functions and a state


class SerializedBuffers:
    """The ``rcutils_uint8_array_t`` the loop takes into and publishes from (rcutils allocates the first)."""

    def __init__(self, capacity: int = 4096) -> None:
        self._rcutils = ctypes.CDLL('librcutils.so')
        get_allocator = self._rcutils.rcutils_get_default_allocator
        get_allocator.restype = _Allocator
        self._allocator = get_allocator()
        init = self._rcutils.rcutils_uint8_array_init
        init.restype = ctypes.c_int32
        init.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
        self.message = np.zeros(8, dtype=np.uint64)
        code = init(self.message.ctypes.data, capacity, ctypes.addressof(self._allocator))
        if code != 0:
            raise RuntimeError(f'rcutils_uint8_array_init returned {code}')
        self.info = np.zeros(64, dtype=np.uint64)   #: room for an rmw_message_info_t
        self.outputs = np.zeros((2, 8), dtype=np.uint64)
        self.outputs[:, 3:8] = self.message[3:8]   # (the allocator: publishing never uses it)

    def taken(self) -> bytes:
        """The message the last take left (a copy)."""
        return ctypes.string_at(int(self.message[0]), int(self.message[1]))

    def close(self) -> None:
        """Free the take buffer (once)."""
        if self.message[0]:
            fini = self._rcutils.rcutils_uint8_array_fini
            fini.restype = ctypes.c_int32
            fini.argtypes = [ctypes.c_void_p]
            fini(self.message.ctypes.data)
            self.message[0] = 0


class RunTimes:
    """The classification times of one run of the loop, merged into the statistics after it."""

    def __init__(self) -> None:
        self.times = np.zeros(2)   #: total and longest (s)
        self._classified = 0

    def start(self, stats: Statistics) -> None:
        """Before a run: note the classified count."""
        self._classified = int(stats.live[LIVE_CLASSIFIED])

    def merge_into(self, stats: Statistics) -> int:
        """After a run: add its timings to ``stats``, start again from zero; return (and clear) its wake-ups."""
        stats.record_timings(int(stats.live[LIVE_CLASSIFIED]) - self._classified, float(self.times[TOTAL]),
                             float(self.times[MAXIMUM]))
        self.times[:] = 0.0
        wakeups = int(stats.live[LIVE_WAKEUPS])
        stats.live[LIVE_WAKEUPS] = 0
        return wakeups


def rehearse(model: MessageModel, messages: list[bytes]) -> None:
    """Run the compiled message path on ``messages`` (made-up wrenches), so that it is compiled and warm.

    It runs on the model's :meth:`.MessageModel.rehearsal` copy: the live model may be in use by the
    input thread meanwhile (a rehearsal after a parameter set).
    """
    functions = loaded()
    if functions.classify_message is None:
        return
    model = model.rehearsal()
    # the loop itself (compiled on its first call, for these argument types): it returns at once, as the
    # generation it is given is not the one it expects
    functions.serve(0, 0, 0, 0, 0, np.zeros(8, dtype=np.uint64), np.zeros(64, dtype=np.uint64),
                    np.zeros((2, 8), dtype=np.uint64), np.zeros(1, dtype=np.int64), 1, 0,
                    np.zeros(LIVE, dtype=np.int64), np.zeros(2), model.tracking, *model.arguments())
    tracking = model.tracking
    model.cfg_i[mp.TO_SITUATIONS] = 1
    model.cfg_i[mp.TO_ESTIMATE] = 1 if tracking else 0
    for data in messages:
        n = min(len(data), len(model.data))
        model.data[:n] = np.frombuffer(data[:n], dtype=np.uint8)
        (cfg_f, cfg_i, frame, augmented, piece_start, piece_axes, target_start, target_pieces, subsets_t, pose,
         pose_f, pose_i, task, names, starts, notes, note_starts, scratch, scratch_bytes, compatible, fused, result,
         estimate, out_i, belief, move, explain, proper, rate, prior, state_f, state_i, *_) = model.arguments()
        if functions.classify_message(model.data, n, cfg_f, cfg_i, frame, augmented, piece_start, piece_axes,
                                      target_start, target_pieces, subsets_t, pose, pose_f, pose_i, task, names,
                                      starts, scratch, scratch_bytes, compatible, fused, result,
                                      out_i) == mp.HANDLED and tracking:
            functions.track_message(model.data, cfg_f, cfg_i, fused, belief, move, explain, proper, rate, prior,
                                    state_f, state_i, task, names, starts, notes, note_starts, scratch, scratch_bytes,
                                    estimate, out_i)


def warm(task_file: str) -> str:
    """Compile the loop, its message path and the pose cells' test into numba's cache (or load them).

    ``make venv`` runs it (``python -m contact_state_estimator.ros.compiled_input TASK``), so that the
    first node start does not compile (about 6 s).  Returns what the input runs as.
    """
    from ..estimation.estimator import Estimator, build_config
    from ..estimation.fusion import Fusion, FusionSettings
    from ..estimation.output import OutputPolicy
    from ..estimation.parameters import EVERY_SAMPLE
    from ..io.cdr import encode_wrench
    from ..tasks.taskfile import load_task

    task = load_task(task_file)
    estimator = Estimator(build_config({'task_file': task_file}, loader=lambda _: task))
    model = MessageModel.of(estimator, Fusion(task, FusionSettings()), OutputPolicy(EVERY_SAMPLE, 0.1))
    if model is not None:
        rehearse(model, [encode_wrench(0, 0, 'block', [0.0, 3.0, 0.0, 0.0, 0.0, 0.1])])
    compiled.cell_loop()   # the pose cells' test, compiled on a node's first pose otherwise
    return loaded().status


if __name__ == '__main__':
    import rclpy  # noqa: F401 - with the PyPI wheels, this puts ROS's libraries on the loader's path

    print(f'input loop: {warm(sys.argv[1])}')
