"""The arrays the compiled per-message path takes, for one estimator and its fusion.

:mod:`..compiled.message_path` reads and writes only arrays.
:class:`MessageModel` builds, once per configuration, those that hold the
configuration (the sample's arithmetic, the separating-axis test, the
minimal sets, the tracker's model, the CDR strings of the task, situations
and notes) and the buffers it writes into, and moves the tracker's state,
the latest pose and on_change's run (the output policy's state and the held
result) between the Python objects and the arrays: :meth:`load` before the
compiled path runs, :meth:`store` after it.
"""

from __future__ import annotations

import copy
import math
import threading
from typing import Any, Callable, Sequence

import numpy as np

from ..compiled import message_path as mp
from ..estimation.estimator import Estimator
from ..estimation.fusion import COARSE, ESTIMATE_NOTES, NO_GEOMETRY, NO_POSE, UNSOLVED, Fusion, joined
from ..estimation.output import OutputPolicy
from ..estimation.parameters import ON_CHANGE
from ..estimation.tracking import HOLD, MAX_STEP, MIN_EVIDENCE_STEP, OUTLIER_RUN, TIE, UNDERFLOW
from ..io.cdr import EstimateEncoder, _string

#: Bytes of each output buffer: a message that would not fit is left to the Python path.
OUT_BYTES = 1 << 16
#: Bytes of the input buffer (a longer message is left to the Python path).
IN_BYTES = 4096


def _chunks(texts: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Each text as a CDR string, concatenated, and where each starts (CSR)."""
    encoded = [_string(t) for t in texts]
    starts = np.zeros(len(encoded) + 1, dtype=np.int64)
    starts[1:] = np.cumsum([len(e) for e in encoded])
    return np.frombuffer(b''.join(encoded), dtype=np.uint8).copy(), starts


#: What the Python path holds of an on_change run: its result (or estimate) without ``samples``, encoded on call.
Held = Callable[[], bytes] | None


class MessageModel:
    """The compiled path's arrays for an estimator, its fusion and output policy (None from :meth:`of`: cannot run)."""

    def __init__(self, estimator: Estimator, fusion: Fusion, policy: OutputPolicy,
                 arrays: tuple[np.ndarray, ...]) -> None:
        self.estimator, self.fusion, self.policy = estimator, fusion, policy
        config = estimator.config
        s = len(estimator.names)
        cfg_f = np.zeros(mp.CFG_F)
        a, b, n, sign = estimator._pick
        cfg_f[mp.SIGN] = sign
        cfg_f[mp.BIAS:mp.BIAS + 6] = estimator._bias_six
        cfg_f[mp.TO_TASK:mp.TO_TASK + 9] = estimator._to_task_flat
        cfg_f[mp.EPS:mp.EPS + 3] = estimator._eps_list
        tracker = fusion.tracker
        if tracker is not None:
            cfg_f[mp.OUTLIER_AT] = tracker.outlier_floor
            cfg_f[mp.CORRELATION_AT] = tracker.settings.correlation_time
        cfg_f[mp.MIN_EVIDENCE_AT], cfg_f[mp.HOLD_AT] = MIN_EVIDENCE_STEP, HOLD
        cfg_f[mp.UNDERFLOW_AT], cfg_f[mp.TIE_AT], cfg_f[mp.MAX_STEP_AT] = UNDERFLOW, TIE, MAX_STEP
        cfg_f[mp.POSE_TIMEOUT] = fusion.settings.pose_timeout
        cfg_i = np.zeros(mp.CFG_I, dtype=np.int64)
        cfg_i[mp.AXIS_A], cfg_i[mp.AXIS_B], cfg_i[mp.AXIS_N] = a, b, n
        cfg_i[mp.CHECK_FRAME] = 1 if config.frame_id else 0
        cfg_i[mp.RUN_AT] = OUTLIER_RUN
        self.cfg_f, self.cfg_i = cfg_f, cfg_i
        self.frame = np.frombuffer(config.frame_id.encode('utf-8'), dtype=np.uint8).copy()
        self.separating = arrays   #: (augmented, piece_start, piece_axes, target_start, target_pieces)
        self.subsets_t = np.ascontiguousarray(estimator._subsets_t, dtype=np.bool_)
        # The latest pose in two slots, written in turn (write_pose): flags, stamps, modes and the write count.
        self.pose = np.ones((2, s), dtype=np.bool_)
        self.pose_f = np.zeros((2, 7))   #: per slot: the pose's stamp, then the payload's reading (6)
        self.pose_i = np.zeros(mp.POSE_I, dtype=np.int64)
        self._pose_lock = threading.Lock()   #: one writer at a time (the pose thread, its worker, load)
        self.task = np.frombuffer(_string(config.task.name), dtype=np.uint8).copy()
        self.names, self.starts = _chunks(list(estimator.names))
        pose_notes = ['', NO_GEOMETRY, NO_POSE, fusion.stale, UNSOLVED, COARSE]   # (the order of mp.NOTE_*)
        self.notes, self.note_starts = _chunks([joined(note, k) for note in pose_notes
                                                for k in range(len(ESTIMATE_NOTES))])
        if tracker is not None:
            self.tracker_model: tuple[np.ndarray, ...] = tuple(np.ascontiguousarray(a) for a in tracker.model)
        else:   # (move, explain, proper, rate, prior) of a model that is never stepped
            self.tracker_model = (np.zeros((s, s)), np.eye(s), np.zeros((s, s), dtype=np.bool_), np.ones(s),
                                  np.ones(s) / s)
        self.belief = np.zeros(s)
        self.state_f = np.full(2, math.nan)
        self.state_i = np.zeros(mp.STATE_I, dtype=np.int64)
        # buffers
        self.scratch = np.zeros(1)
        self.scratch_bytes = self.scratch.view(np.uint8)
        self.data = np.zeros(IN_BYTES, dtype=np.uint8)
        self.compatible = np.zeros(s, dtype=np.bool_)
        self.fused = np.zeros(s, dtype=np.bool_)
        self.result = np.zeros(OUT_BYTES, dtype=np.uint8)
        self.estimate = np.zeros(OUT_BYTES, dtype=np.uint8)
        self.out_i = np.zeros(mp.OUT_I, dtype=np.int64)
        # on_change's run
        self.run_f = np.zeros(mp.RUN_F)
        self.run_f[mp.MAX_PERIOD] = policy.max_period
        self.run_f[mp.LAST_EMISSION] = -math.inf
        self.run_i = np.zeros(mp.RUN_I, dtype=np.int64)
        self.run_i[mp.ON_CHANGE] = 1 if policy.mode == ON_CHANGE else 0
        self.key = np.zeros(2 * s, dtype=np.bool_)
        self.held_result = np.zeros(OUT_BYTES, dtype=np.uint8)
        self.held_estimate = np.zeros(OUT_BYTES, dtype=np.uint8)

    @classmethod
    def of(cls, estimator: Estimator, fusion: Fusion, policy: OutputPolicy) -> MessageModel | None:
        """The model, or None where the compiled path cannot serve: no compiled loops, or outputs too long to fit."""
        arrays = estimator.view.compiled_arrays(estimator.eps)
        if arrays is None:
            return None
        names = list(estimator.names)
        longest = (len(_string(estimator.config.task.name)) + sum(len(_string(n)) + 4 for n in names) * 2
                   + 8 * len(names) + MAX_HEAD + 256)
        if longest > OUT_BYTES:
            return None
        return cls(estimator, fusion, policy, tuple(np.ascontiguousarray(a) for a in arrays))

    def rehearsal(self) -> MessageModel:
        """A copy to run made-up messages through: the same configuration, its own state and buffers.

        The live model's arrays may be in use by the input thread meanwhile.
        """
        twin = copy.copy(self)
        for name in ('cfg_f', 'cfg_i', 'pose', 'pose_f', 'pose_i', 'belief', 'state_f', 'state_i', 'data',
                     'compatible', 'fused', 'result', 'estimate', 'out_i', 'run_f', 'run_i', 'key', 'held_result',
                     'held_estimate'):
            setattr(twin, name, getattr(self, name).copy())
        twin._pose_lock = threading.Lock()
        twin.scratch = np.zeros(1)
        twin.scratch_bytes = twin.scratch.view(np.uint8)
        return twin

    @property
    def tracking(self) -> bool:
        """Whether the fusion tracks (the compiled path then steps the tracker too)."""
        return self.fusion.tracker is not None

    @property
    def on_change(self) -> bool:
        """Whether the output mode is on_change."""
        return bool(self.run_i[mp.ON_CHANGE])

    def load(self, to_situations: bool, to_estimate: bool, held: Held = None, held_estimate: Held = None) -> bool:
        """Before a run of the compiled path: the outputs listened to, the tracker's state and the latest pose.

        In on_change, also the policy's run and the result the run holds
        (``held``, ``held_estimate``: the node's).  Each input is then
        encoded whether or not its topic is listened to, as it may be held
        and published later.  False (and nothing to run) if the held result
        does not fit the arrays (a frame_id longer than the input buffer).
        """
        fusion = self.fusion
        tracker = fusion.tracker_to_step()   # (a reset asked for is done now)
        estimating = to_estimate and tracker is not None
        if self.on_change:
            if not self._load_run(held, held_estimate, tracker is not None):
                return False
            self.run_i[mp.SEND_SITUATIONS] = 1 if to_situations else 0
            self.run_i[mp.SEND_ESTIMATE] = 1 if estimating else 0
            self.cfg_i[mp.TO_SITUATIONS] = 1
            self.cfg_i[mp.TO_ESTIMATE] = 1 if tracker is not None else 0
        else:
            self.cfg_i[mp.TO_SITUATIONS] = 1 if to_situations else 0
            self.cfg_i[mp.TO_ESTIMATE] = 1 if estimating else 0
        if tracker is not None:
            self.belief[:] = tracker.belief
            self.state_f[mp.LAST_STAMP] = math.nan if tracker.last_stamp is None else tracker.last_stamp
            self.state_f[mp.CHANGED_AT] = math.nan if tracker.changed_at is None else tracker.changed_at
            self.state_i[mp.ESTIMATE_AT] = tracker.estimate
            self.state_i[mp.OUTSIDE_AT] = tracker.outside
        self.write_pose()
        return True

    def write_pose(self) -> None:
        """Put the fusion's latest pose into the slot the compiled path is not reading; then make it the one.

        The pose thread calls it for each pose (the loop reads the next message's pose from the arrays,
        without a poke), and :meth:`load` before each run.
        """
        fusion = self.fusion
        latest = fusion.latest_pose
        with self._pose_lock:
            slot = 1 - int(self.pose_i[mp.ACTIVE] & 1)
            self.pose_f[slot, 1:] = self.estimator.payload   # (the pose thread set it before, or it is fixed)
            if fusion.configuration is None:
                self.pose_i[slot] = mp.NO_GEOMETRY_MODE
            elif latest is None:
                self.pose_i[slot] = mp.NO_POSE_MODE
            else:
                flags, stamp, coarse = latest
                self.pose_f[slot, 0] = stamp
                if flags is None:
                    self.pose_i[slot] = mp.POSE_NO_FLAGS_MODE
                else:
                    self.pose[slot] = flags
                    self.pose_i[slot] = mp.POSE_COARSE_MODE if coarse else mp.POSE_FLAGS_MODE
            self.pose_i[mp.ACTIVE] += 1

    def _load_run(self, held: Held, held_estimate: Held, tracking: bool) -> bool:
        key, pending, last = self.policy.state()
        s = self.compatible.shape[0]
        self.run_i[mp.KEY_SET] = 0 if key is None else 1
        if key is not None:   # compatible.tobytes(), then with tracking fused.tobytes() and the estimate's 4 bytes
            self.key[:s] = np.frombuffer(key[:s], dtype=np.bool_)
            self.key[s:] = np.frombuffer(key[s:2 * s], dtype=np.bool_) if tracking else False
            self.run_i[mp.KEY_ESTIMATE] = int.from_bytes(key[2 * s:], 'little', signed=True) if tracking else 0
        self.run_i[mp.PENDING] = pending
        self.run_f[mp.LAST_EMISSION] = last
        if held is None or held == self.held_situations:   # nothing held, or what the loop held itself
            return True
        result = held() + b'\0\0\0\0'   # the Python path's: encoded now, with room for samples
        estimate = EstimateEncoder.finish(held_estimate(), 1) if held_estimate is not None else b''
        if len(result) > OUT_BYTES or len(estimate) > OUT_BYTES:
            return False
        self.held_result[:len(result)] = np.frombuffer(result, dtype=np.uint8)
        self.held_estimate[:len(estimate)] = np.frombuffer(estimate, dtype=np.uint8)
        self.run_i[mp.HELD_LENGTH], self.run_i[mp.HELD_ESTIMATE_LENGTH] = len(result), len(estimate)
        return True

    def held_situations(self) -> bytes:
        """The run's held result, without ``samples`` (what the node holds after :meth:`store`)."""
        return self.held_result[:int(self.run_i[mp.HELD_LENGTH]) - 4].tobytes()

    def held_estimate_prefix(self) -> bytes:
        """The held result's estimate, without ``samples``."""
        return self.held_estimate[:int(self.run_i[mp.HELD_ESTIMATE_LENGTH]) - 4].tobytes()

    def store(self) -> tuple[Held, Held]:
        """After a run: the tracker's state back into the tracker (unchanged if no sample was tracked).

        In on_change, also the run back into the policy; returns what the
        node then holds (each None if nothing).
        """
        held: tuple[Held, Held] = (None, None)
        if self.on_change:
            s = self.compatible.shape[0]
            tracking = self.tracking
            key = None
            if self.run_i[mp.KEY_SET]:
                key = self.key[:s].tobytes()
                if tracking:
                    key += self.key[s:].tobytes() + int(self.run_i[mp.KEY_ESTIMATE]).to_bytes(4, 'little', signed=True)
            pending = int(self.run_i[mp.PENDING])
            self.policy.restore(key, pending, float(self.run_f[mp.LAST_EMISSION]))
            if pending:
                held = (self.held_situations, self.held_estimate_prefix if tracking else None)
        self._store_tracker()
        return held

    def _store_tracker(self) -> None:
        tracker = self.fusion.tracker
        if tracker is None:
            return
        last = float(self.state_f[mp.LAST_STAMP])
        if math.isnan(last):
            return   # nothing was tracked since the load
        changed = float(self.state_f[mp.CHANGED_AT])
        tracker.belief = self.belief.copy()
        tracker.estimate = int(self.state_i[mp.ESTIMATE_AT])
        tracker.outside = int(self.state_i[mp.OUTSIDE_AT])
        tracker.last_stamp = last
        tracker.changed_at = None if math.isnan(changed) else changed

    def arguments(self) -> tuple[Any, ...]:
        """The arguments of the compiled loop that come from the model, in its order."""
        return (self.cfg_f, self.cfg_i, self.frame, *self.separating, self.subsets_t, self.pose, self.pose_f,
                self.pose_i, self.task,
                self.names, self.starts, self.notes, self.note_starts, self.scratch, self.scratch_bytes,
                self.compatible, self.fused, self.result, self.estimate, self.out_i, self.belief,
                *self.tracker_model, self.state_f, self.state_i, self.data, self.run_f, self.run_i, self.key,
                self.held_result, self.held_estimate)


#: Bytes of an output before its strings: encapsulation, stamp, a frame_id of at most IN_BYTES, paddings.
MAX_HEAD = 4 + 8 + IN_BYTES + 64
