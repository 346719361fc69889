"""The node's whole per-message path, from serialized input to serialized outputs, written for numba.

:func:`classify_message` reads one serialized ``WrenchStamped``, classifies
it and writes its ``ContactSituations``; :func:`track_message` then steps
the tracker and writes its ``ContactEstimate``.  Byte for byte, they do what
the node's Python path does with :func:`..io.cdr.decode_wrench`,
:meth:`.Estimator.sample`, :meth:`.SituationsEncoder.encode_flags`,
:meth:`.Fusion.update_one` and :meth:`.EstimateEncoder.encode_prefix`
(``test/compiled/test_message_path.py`` compares them), for the usual
message, an empty set included.  Anything else (another encapsulation, a
frame_id that is not valid UTF-8 or not the configured one, a value that is
not finite) is left to the Python path: the function says so before it
changes any state.  A stale, missing or unsolved pose is handled here (the
sample is then not filtered by configuration, and its note says why).

The latest pose is read from two slots that the pose thread fills in turn
(:meth:`..ros.message_model.MessageModel.write_pose`): ``pose_i[ACTIVE]``
counts the writes, and its parity names the slot last written whole.

The functions run as plain Python too (slowly).  :mod:`..ros.compiled_input`
compiles them into its loop, which calls rcl itself.  The arrays they take
are built by :class:`..ros.message_model.MessageModel`; nothing here imports rclpy or numba.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from . import _calling
from .inner_loops import separating_axis_flags, tracker_step

HANDLED, FALLBACK = 0, 1   #: what :func:`classify_message` returns
MAX_STRING = 1 << 16       #: longest frame_id read here (as :data:`..io.cdr.MAX_STRING`)

# cfg_f: the sample's arithmetic (Estimator.in_plane), the tracker's constants
SIGN, BIAS, TO_TASK, EPS, OUTLIER_AT, UNDERFLOW_AT, TIE_AT, MAX_STEP_AT, POSE_TIMEOUT = (
    0, 1, 7, 16, 19, 20, 21, 22, 23)
CORRELATION_AT, MIN_EVIDENCE_AT, HOLD_AT = 24, 25, 26
CFG_F = 27
# cfg_i: the plane's axes, the frame check, the outputs, the tracker's outlier run
AXIS_A, AXIS_B, AXIS_N, CHECK_FRAME, TO_SITUATIONS, TO_ESTIMATE, RUN_AT = 0, 1, 2, 3, 4, 5, 6
CFG_I = 7
#: A pose slot's mode (pose_i[slot])
NO_GEOMETRY_MODE, NO_POSE_MODE, POSE_FLAGS_MODE, POSE_NO_FLAGS_MODE, POSE_COARSE_MODE = 0, 1, 2, 3, 4
ACTIVE = 2   #: pose_i[ACTIVE]: the writes so far (its parity: the slot to read)
POSE_I = 3
#: The pose's note (out_i[NOTE]): why configuration was not used; the chunk of ``notes`` is NOTE * 3 plus the
#: estimate's note (0 in the fused set, 1 held, 2 none: ..estimation.fusion.ESTIMATE_NOTES)
NOTE_USED, NOTE_NO_GEOMETRY, NOTE_NO_POSE, NOTE_STALE, NOTE_UNSOLVED, NOTE_COARSE = 0, 1, 2, 3, 4, 5
# out_i: what classify_message found, for track_message and the loop
SEC, NANOSEC, FRAME_END, RESULT_LENGTH, UNINFORMATIVE, POSE_USED, NOTE, ESTIMATE_LENGTH, EMPTY = range(9)
OUT_I = 9
# state_f: the tracker's (NaN for None); state_i: its estimate, and samples in a row outside the fused sets
LAST_STAMP, CHANGED_AT = 0, 1
ESTIMATE_AT, OUTSIDE_AT = 0, 1
STATE_I = 2
# run_f, run_i: on_change's run (OutputPolicy's state), the held result and whether each output is published
MAX_PERIOD, LAST_EMISSION = 0, 1
RUN_F = 2
ON_CHANGE, KEY_SET, PENDING, KEY_ESTIMATE, HELD_LENGTH, HELD_ESTIMATE_LENGTH, SEND_SITUATIONS, SEND_ESTIMATE = (
    range(8))
RUN_I = 8


def _align(out: np.ndarray, pos: int, size: int) -> int:
    """Zero-pad ``out`` from ``pos`` to the next multiple of ``size`` after the 4-byte encapsulation."""
    while (pos - 4) % size:
        out[pos] = 0
        pos += 1
    return pos


def _put_u32(out: np.ndarray, pos: int, value: int) -> int:
    out[pos] = value & 0xFF
    out[pos + 1] = (value >> 8) & 0xFF
    out[pos + 2] = (value >> 16) & 0xFF
    out[pos + 3] = (value >> 24) & 0xFF
    return pos + 4


def _put_f64(out: np.ndarray, pos: int, value: float, scratch: np.ndarray, scratch_bytes: np.ndarray) -> int:
    scratch[0] = value
    for k in range(8):
        out[pos + k] = scratch_bytes[k]
    return pos + 8


def _put_chunk(out: np.ndarray, pos: int, chunks: np.ndarray, starts: np.ndarray, index: int) -> int:
    """Chunk ``index`` of ``chunks`` (CSR by ``starts``), 4-aligned first (each is a CDR string)."""
    pos = _align(out, pos, 4)
    for k in range(starts[index], starts[index + 1]):
        out[pos] = chunks[k]
        pos += 1
    return pos


def _put_names(out: np.ndarray, pos: int, names: np.ndarray, starts: np.ndarray, flags: np.ndarray) -> int:
    """A ``string[]`` of the names whose flag is set."""
    count = 0
    for j in range(flags.shape[0]):
        if flags[j]:
            count += 1
    pos = _put_u32(out, _align(out, pos, 4), count)
    for j in range(flags.shape[0]):
        if flags[j]:
            pos = _put_chunk(out, pos, names, starts, j)
    return pos


def _u32(data: np.ndarray, pos: int) -> int:
    return (int(data[pos]) | (int(data[pos + 1]) << 8) | (int(data[pos + 2]) << 16)
            | (int(data[pos + 3]) << 24))


def _f64(data: np.ndarray, pos: int, scratch: np.ndarray, scratch_bytes: np.ndarray) -> float:
    for k in range(8):
        scratch_bytes[k] = data[pos + k]
    return float(scratch[0])


def _valid_utf8(data: np.ndarray, start: int, end: int) -> bool:
    """Whether ``data[start:end]`` is well-formed UTF-8, as Python's strict decoder says.

    No overlong forms, no surrogates (U+D800-DFFF), nothing above U+10FFFF.
    """
    k = start
    while k < end:
        c = int(data[k])
        if c < 0x80:
            k += 1
            continue
        if 0xC2 <= c <= 0xDF:
            n, low, high = 1, 0x80, 0xBF
        elif c == 0xE0:
            n, low, high = 2, 0xA0, 0xBF
        elif 0xE1 <= c <= 0xEC or 0xEE <= c <= 0xEF:
            n, low, high = 2, 0x80, 0xBF
        elif c == 0xED:
            n, low, high = 2, 0x80, 0x9F
        elif c == 0xF0:
            n, low, high = 3, 0x90, 0xBF
        elif 0xF1 <= c <= 0xF3:
            n, low, high = 3, 0x80, 0xBF
        elif c == 0xF4:
            n, low, high = 3, 0x80, 0x8F
        else:
            return False
        if k + n >= end:
            return False
        second = int(data[k + 1])
        if not low <= second <= high:
            return False
        for j in range(k + 2, k + 1 + n):
            if not 0x80 <= int(data[j]) <= 0xBF:
                return False
        k += 1 + n
    return True


def _head(out: np.ndarray, data: np.ndarray, frame_end: int) -> int:
    """The encapsulation, the input's stamp and frame_id (copied: both are little-endian CDR), 4-aligned."""
    out[0] = 0
    out[1] = 1
    out[2] = 0
    out[3] = 0
    for k in range(4, frame_end):
        out[k] = data[k]
    return _align(out, frame_end, 4)


def classify_message(data: np.ndarray, n: int, cfg_f: np.ndarray, cfg_i: np.ndarray, frame: np.ndarray,
                     augmented: np.ndarray, piece_start: np.ndarray, piece_axes: np.ndarray,
                     target_start: np.ndarray, target_pieces: np.ndarray, subsets_t: np.ndarray,
                     pose: np.ndarray, pose_f: np.ndarray, pose_i: np.ndarray, task: np.ndarray, names: np.ndarray,
                     starts: np.ndarray, scratch: np.ndarray, scratch_bytes: np.ndarray,
                     compatible: np.ndarray, fused: np.ndarray, out: np.ndarray, out_i: np.ndarray) -> int:
    """Read, classify and (if ``cfg_i[TO_SITUATIONS]``) encode the message ``data[:n]``; HANDLED or FALLBACK.

    Fills ``compatible``, ``fused`` (compatible, and the pose's flags if
    used) and ``out_i``; the result (without a change of any state) is
    ``out[:out_i[RESULT_LENGTH]]``.
    """
    # decode_wrench's usual case: little-endian XCDR1, a frame_id that fits, six doubles after it
    if n < 16 or data[0] != 0 or data[1] != 1 or data[2] != 0 or data[3] != 0:
        return FALLBACK
    length = _u32(data, 12)
    start = 4 + ((12 + length + 7) & ~7)
    if length == 0 or length > MAX_STRING or start + 48 > n or data[16 + length - 1] != 0:
        return FALLBACK
    if not _valid_utf8(data, 16, 16 + length - 1):   # (the Python path gives the reason)
        return FALLBACK
    if cfg_i[CHECK_FRAME]:
        if length - 1 != frame.shape[0]:
            return FALLBACK
        for k in range(length - 1):
            if data[16 + k] != frame[k]:
                return FALLBACK
    sec = _u32(data, 4)
    if sec >= 1 << 31:
        sec -= 1 << 32
    nanosec = _u32(data, 8)
    stamp = sec + nanosec * 1e-9
    slot = pose_i[ACTIVE] & 1   # Fusion.pose_flags, on the slot last written whole
    mode = pose_i[slot]
    used = False
    if mode == NO_GEOMETRY_MODE:
        note = NOTE_NO_GEOMETRY
    elif mode == NO_POSE_MODE:
        note = NOTE_NO_POSE
    else:
        age = stamp - pose_f[slot, 0]
        timeout = cfg_f[POSE_TIMEOUT]
        if not -timeout <= age <= timeout:
            note = NOTE_STALE
        elif mode == POSE_NO_FLAGS_MODE:
            note = NOTE_UNSOLVED
        else:
            used = True
            note = NOTE_COARSE if mode == POSE_COARSE_MODE else NOTE_USED
    # Estimator.in_plane
    v0 = _f64(data, start, scratch, scratch_bytes)
    v1 = _f64(data, start + 8, scratch, scratch_bytes)
    v2 = _f64(data, start + 16, scratch, scratch_bytes)
    v3 = _f64(data, start + 24, scratch, scratch_bytes)
    v4 = _f64(data, start + 32, scratch, scratch_bytes)
    v5 = _f64(data, start + 40, scratch, scratch_bytes)
    if not math.isfinite(v0 + v1 + v2 + v3 + v4 + v5):
        return FALLBACK
    values = (v0, v1, v2, v3, v4, v5)
    a, b, m = cfg_i[AXIS_A], cfg_i[AXIS_B], cfg_i[AXIS_N]
    sign = cfg_f[SIGN]
    # the payload's reading, then the bias (pose_f[slot, 1:]: written with the slot's pose; Estimator.in_plane)
    x = sign * ((values[a] - pose_f[slot, 1 + a]) - cfg_f[BIAS + a])
    y = sign * ((values[b] - pose_f[slot, 1 + b]) - cfg_f[BIAS + b])
    z = sign * ((values[m] - pose_f[slot, 1 + m]) - cfg_f[BIAS + m])
    t = TO_TASK
    w0 = x * cfg_f[t] + y * cfg_f[t + 3] + z * cfg_f[t + 6]
    w1 = x * cfg_f[t + 1] + y * cfg_f[t + 4] + z * cfg_f[t + 7]
    w2 = x * cfg_f[t + 2] + y * cfg_f[t + 5] + z * cfg_f[t + 8]
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z) and math.isfinite(w0)
            and math.isfinite(w1) and math.isfinite(w2)):
        return FALLBACK   # (an overflow in the plane or the task frame: the Python path counts it non-finite)
    uninformative = abs(x) <= cfg_f[EPS] and abs(y) <= cfg_f[EPS + 1] and abs(z) <= cfg_f[EPS + 2]
    # the separating-axis test (all compatible when the box holds the zero wrench), and the minimal set
    s = compatible.shape[0]
    if uninformative:
        for j in range(s):
            compatible[j] = True
    else:
        flags = separating_axis_flags(augmented, piece_start, piece_axes, target_start, target_pieces, x, y, z)
        for j in range(s):
            compatible[j] = flags[j]
    empty = True
    for j in range(s):
        if compatible[j]:
            empty = False
            break
    for j in range(s):
        fused[j] = compatible[j] and (pose[slot, j] or not used)
    out_i[SEC] = sec
    out_i[NANOSEC] = nanosec
    out_i[FRAME_END] = 16 + length
    out_i[UNINFORMATIVE] = 1 if uninformative else 0
    out_i[EMPTY] = 1 if empty else 0   # (counted: the node warns about it)
    out_i[POSE_USED] = 1 if used else 0
    out_i[NOTE] = note
    out_i[RESULT_LENGTH] = 0
    if cfg_i[TO_SITUATIONS]:   # SituationsEncoder.encode_flags, then the samples field
        minimal = np.empty(s, dtype=np.bool_)   # Estimator.minimal: no compatible proper sub-situation
        for i in range(s):
            keep = compatible[i]
            if keep:
                for j in range(s):
                    if compatible[j] and subsets_t[j, i]:
                        keep = False
                        break
            minimal[i] = keep
        pos = _head(out, data, 16 + length)
        pos = _put_task(out, pos, task)
        pos = _put_names(out, pos, names, starts, compatible)
        pos = _put_names(out, pos, names, starts, minimal)
        out[pos] = 1 if uninformative else 0
        pos = _align(out, pos + 1, 8)
        pos = _put_f64(out, pos, w0, scratch, scratch_bytes)
        pos = _put_f64(out, pos, w1, scratch, scratch_bytes)
        pos = _put_f64(out, pos, w2, scratch, scratch_bytes)
        out_i[RESULT_LENGTH] = _put_u32(out, pos, 1)
    return HANDLED


def _put_task(out: np.ndarray, pos: int, task: np.ndarray) -> int:
    pos = _align(out, pos, 4)
    for k in range(task.shape[0]):
        out[pos] = task[k]
        pos += 1
    return pos


def track_message(data: np.ndarray, cfg_f: np.ndarray, cfg_i: np.ndarray, fused: np.ndarray,
                  belief: np.ndarray, move: np.ndarray, explain: np.ndarray, proper: np.ndarray, rate: np.ndarray,
                  prior: np.ndarray, state_f: np.ndarray, state_i: np.ndarray, task: np.ndarray, names: np.ndarray,
                  starts: np.ndarray, notes: np.ndarray, note_starts: np.ndarray,
                  scratch: np.ndarray, scratch_bytes: np.ndarray, out: np.ndarray, out_i: np.ndarray) -> None:
    """Step the tracker for the message :func:`classify_message` handled; encode its estimate.

    This is :meth:`.Tracker.step` on ``belief`` (updated in place) and
    ``state_f``/``state_i`` (the last stamp, the change's stamp; the
    estimate, the outlier run).  If ``cfg_i[TO_ESTIMATE]``, the
    ``ContactEstimate`` is ``out[:out_i[ESTIMATE_LENGTH]]``.
    """
    stamp = out_i[SEC] + out_i[NANOSEC] * 1e-9
    last = state_f[LAST_STAMP]   # Tracker.advance
    weight = 1.0
    if last != last:
        state_f[CHANGED_AT] = stamp
        dt = 0.0
    else:
        dt = min(max(stamp - last, 0.0), cfg_f[MAX_STEP_AT])
        if cfg_f[CORRELATION_AT] > 0.0:   # tracking.evidence_weight
            weight = min(1.0, max(dt, cfg_f[MIN_EVIDENCE_AT]) / cfg_f[CORRELATION_AT])
    state_f[LAST_STAMP] = stamp
    estimate, posterior, outside = tracker_step(belief, move, explain, proper, rate, prior, fused, dt, weight,
                                                cfg_f[OUTLIER_AT], cfg_f[UNDERFLOW_AT], cfg_f[TIE_AT],
                                                state_i[OUTSIDE_AT], cfg_i[RUN_AT], state_i[ESTIMATE_AT],
                                                cfg_f[HOLD_AT])
    for j in range(belief.shape[0]):   # Tracker.settle
        belief[j] = posterior[j]
    state_i[OUTSIDE_AT] = outside
    if estimate != state_i[ESTIMATE_AT]:
        state_i[ESTIMATE_AT] = estimate
        state_f[CHANGED_AT] = stamp
    changed = state_f[CHANGED_AT]
    time_in = 0.0 if changed != changed else max(stamp - changed, 0.0)
    out_i[ESTIMATE_LENGTH] = 0
    if not cfg_i[TO_ESTIMATE]:
        return
    # EstimateEncoder.encode_prefix, then finish
    pos = _head(out, data, out_i[FRAME_END])
    pos = _put_task(out, pos, task)
    if estimate >= 0:
        pos = _put_chunk(out, pos, names, starts, estimate)
    else:   # NONE: an empty string
        pos = _put_u32(out, _align(out, pos, 4), 1)
        out[pos] = 0
        pos += 1
    pos = _align(out, pos, 8)
    pos = _put_f64(out, pos, belief[estimate] if estimate >= 0 else 0.0, scratch, scratch_bytes)
    pos = _put_u32(out, pos, belief.shape[0])
    pos = _align(out, pos, 8)
    for j in range(belief.shape[0]):
        pos = _put_f64(out, pos, belief[j], scratch, scratch_bytes)
    pos = _put_f64(out, pos, time_in, scratch, scratch_bytes)
    pos = _put_names(out, pos, names, starts, fused)
    out[pos] = out_i[POSE_USED]
    held = 2 if estimate < 0 else (0 if fused[estimate] else 1)   # fusion.estimate_note_index
    pos = _put_chunk(out, pos + 1, notes, note_starts, out_i[NOTE] * 3 + held)
    out_i[ESTIMATE_LENGTH] = _put_u32(out, _align(out, pos, 4), 1)


def run_step(compatible: np.ndarray, fused: np.ndarray, estimate: int, tracking: bool, now: float,
             run_f: np.ndarray, run_i: np.ndarray, key: np.ndarray) -> tuple[int, int]:
    """on_change: :meth:`.OutputPolicy.step` for one classified input; (held, now) samples to publish.

    ``held``: publish the run's held result first, standing for that many
    inputs (0: not).  ``now``: publish this input's result, standing for that
    many (0: hold it instead).  The run's key is the compatible set, and
    with tracking the fused set and the estimate (``key``: the two sets,
    ``run_i[KEY_ESTIMATE]``).
    """
    s = compatible.shape[0]
    same = run_i[KEY_SET] == 1
    if same:
        for j in range(s):
            if key[j] != compatible[j]:
                same = False
                break
    if same and tracking:
        if run_i[KEY_ESTIMATE] != estimate:
            same = False
        else:
            for j in range(s):
                if key[s + j] != fused[j]:
                    same = False
                    break
    if not same:   # a new run: close the old one (if it has unpublished inputs), publish this input at once
        held = run_i[PENDING]
        for j in range(s):
            key[j] = compatible[j]
            key[s + j] = fused[j] and tracking
        run_i[KEY_ESTIMATE] = estimate if tracking else 0
        run_i[KEY_SET] = 1
        run_i[PENDING] = 0
        run_f[LAST_EMISSION] = now
        return held, 1
    run_i[PENDING] += 1
    if now - run_f[LAST_EMISSION] >= run_f[MAX_PERIOD]:
        count = run_i[PENDING]
        run_i[PENDING] = 0
        run_f[LAST_EMISSION] = now
        return 0, count
    return 0, 0


def set_samples(out: np.ndarray, length: int, samples: int) -> None:
    """The ``samples`` field of the message ``out[:length]`` (its last four bytes, as both outputs end)."""
    _put_u32(out, length - 4, samples)


def hold(source: np.ndarray, length: int, held: np.ndarray) -> int:
    """Copy the message ``source[:length]`` into ``held``; its length."""
    for k in range(length):
        held[k] = source[k]
    return length


#: The helpers, in the order they are compiled (each may call those before it).
_HELPERS = ('_align', '_put_u32', '_put_f64', '_put_chunk', '_put_names', '_u32', '_f64', '_valid_utf8', '_head',
            '_put_task')


def compile_with(njit: Callable[[Callable[..., Any]], Any], inner: dict[str, Any]) -> tuple[Any, Any]:
    """(classify_message, track_message) compiled by ``njit`` (e.g. ``numba.njit(cache=True, nogil=True)``).

    ``inner``: the compiled :mod:`.inner_loops` functions they call, by name.
    Each function is compiled with the names it calls bound to their
    compiled versions (numba calls only those).
    """
    bound: dict[str, Any] = dict(inner)
    for name in _HELPERS:
        bound[name] = njit(_calling(globals()[name], **bound))
    return njit(_calling(classify_message, **bound)), njit(_calling(track_message, **bound))


def compile_run_with(njit: Callable[[Callable[..., Any]], Any]) -> dict[str, Any]:
    """The on_change helpers the loop calls, compiled by ``njit``, by name."""
    put = njit(_put_u32)
    return {'run_step': njit(run_step), 'set_samples': njit(_calling(set_samples, _put_u32=put)),
            'hold': njit(hold)}

