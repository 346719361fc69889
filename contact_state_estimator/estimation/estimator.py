"""The configured estimator shared by the node and the offline tools.

An :class:`EstimatorConfig` is an immutable snapshot of every parameter,
validated as a whole by :func:`build_config`.  An :class:`Estimator` turns
raw sensor readings into compatible situations with it, a batch at a time:
bias removed, plane and sign applied, frame checked, classified exactly in
the sensor frame, and converted to the task frame for reporting.  The node
swaps whole snapshots when parameters change, so a rejected change leaves
the old one in force; everything a snapshot needs on the hot path is built
when it is made, not on its first sample.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, Callable, Mapping, NamedTuple, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import TaskError
from ..geometry.cones import BoolArray, FloatArray
from ..tasks.paths import resolve_task_file
from ..tasks.task import Task, validate_epsilon
from ..tasks.taskfile import load_task
from .parameters import DEFAULTS, as_floats, validate_value
from .payload import NOTHING, Payload, Six, payload_of
from .sensor import PLANES, SensorModel

IntArray = NDArray[np.int8]

#: Distinct compatible sets whose minimal set the single-sample path keeps (the set of results is small).
MINIMAL_CACHE = 4096
#: :meth:`Estimator.likely_sets`: directions, scales (times epsilon) and the most sets kept.
SPREAD_DIRECTIONS = 512
SPREAD_SCALES = (3.0, 10.0, 100.0)
SPREAD_SETS = 256
#: What became of a sample (``Classified.status``).
OK, NON_FINITE, FRAME_MISMATCH = 0, 1, 2
STATUS_NAMES = ('ok', 'non_finite', 'frame_mismatch')


@dataclass(frozen=True)
class EstimatorConfig:
    """Every parameter, validated, with the task loaded."""

    task: Task
    task_file: str
    eps: tuple[float, float, float]
    sensor: SensorModel = field(default_factory=SensorModel)
    frame_id: str = ''
    bias_force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    bias_torque: tuple[float, float, float] = (0.0, 0.0, 0.0)
    payload: Payload = field(default_factory=Payload)
    values: Mapping[str, Any] = field(default_factory=dict, compare=False)   #: every parameter, as given

    @property
    def eps_array(self) -> FloatArray:
        """Epsilon as an array."""
        return np.array(self.eps)


def _triple(value: Sequence[float]) -> tuple[float, float, float]:
    a, b, c = as_floats(value)
    return a, b, c


def validate_values(values: Mapping[str, Any]) -> str:
    """The first reason any of ``values`` is invalid on its own, or ''."""
    for name, value in values.items():
        reason = validate_value(name, value)
        if reason:
            return reason
    return ''


def build_config(values: Mapping[str, Any], previous: EstimatorConfig | None = None,
                 loader: Callable[[str], Task] | None = None) -> EstimatorConfig:
    """Validate ``values`` (parameter name -> value) into a config, or raise TaskError.

    The task is reloaded only when ``task_file`` differs from ``previous``.
    """
    merged = {**DEFAULTS, **values}
    reason = validate_values({name: merged[name] for name in DEFAULTS})
    if reason:
        raise TaskError(reason)
    task_file = str(merged['task_file'])
    if previous is not None and previous.task_file == task_file:
        task = previous.task
    else:
        task = (loader or load_task_file)(task_file)
    sensor = SensorModel(_triple(merged['sensor_pose']), int(merged['reaction_sign']), str(merged['plane']))
    eps = (float(merged['epsilon.fx']), float(merged['epsilon.fy']), float(merged['epsilon.tau']))
    payload = payload_of(merged)
    if payload.active and payload.source == 'fixed' and payload.fixed_reading() is None:
        raise TaskError('payload.fixed_orientation must be a quaternion of nonzero length, got '
                        f'{list(payload.fixed_orientation)}')
    return EstimatorConfig(task, task_file, eps, sensor, str(merged['frame_id']),
                           _triple(merged['bias.force']), _triple(merged['bias.torque']), payload, dict(merged))


def load_task_file(name: str) -> Task:
    """Resolve ``name`` as the node does and load it."""
    return load_task(resolve_task_file(name))


@dataclass(frozen=True)
class Classified:
    """The results of one batch of samples, row by row."""

    status: IntArray              #: (N,) OK, NON_FINITE or FRAME_MISMATCH
    wrench: FloatArray            #: (N, 3) task-frame (fx, fy, tau), bias removed
    compatible: BoolArray         #: (N, S) situation j compatible with sample i (False unless OK)
    minimal: BoolArray            #: (N, S) compatible with no compatible proper sub-situation
    uninformative: BoolArray      #: (N,) the box contains the zero wrench

    def __len__(self) -> int:
        return len(self.status)

    def names(self, row: int, names: Sequence[str], which: str = 'compatible') -> list[str]:
        """Situation names of one row's ``compatible`` or ``minimal`` flags, in task order."""
        flags = self.compatible[row] if which == 'compatible' else self.minimal[row]
        return [n for n, ok in zip(names, flags) if ok]


class Estimator:
    """Classify raw sensor readings with one configuration snapshot (built eagerly)."""

    def __init__(self, config: EstimatorConfig) -> None:
        self.config = config
        sensor = config.sensor
        self.task = config.task
        self.view = config.task if sensor.is_identity else config.task.seen_from(sensor.to_task)
        self.view.prepare()   # build the kernel now, not on the first sample
        self.eps = config.eps_array
        self.names = config.task.situation_names
        a, b, n = PLANES[sensor.plane]
        self._force_axes = [a, b]
        self._torque_axis = n
        self._sign = float(sensor.reaction_sign)
        self._to_task_t = np.ascontiguousarray(sensor.to_task.T)
        self._bias_force = np.array(config.bias_force)
        self._bias_torque = np.array(config.bias_torque)
        self._subsets = config.task.proper_subsets.astype(np.float32)
        self._subsets_t = np.ascontiguousarray(config.task.proper_subsets.T)   # bool: for sample()
        self._bias_six = (*config.bias_force, *config.bias_torque)
        self._pick = (a, b, 3 + n, self._sign)           # which raw components form (x, y, z), and the sign
        self._to_task_flat = tuple(self._to_task_t.ravel().tolist())
        self._eps_list = self.eps.tolist()
        self._minimal_of: dict[bytes, BoolArray] = {}    # minimal is a function of the compatible set
        #: What the sensor reads of the payload now (subtracted before the bias): the fixed orientation's, or
        #: the latest pose's (:meth:`set_orientation`; nothing before the first). Replaced whole, never edited.
        self.payload: Six = config.payload.fixed_reading() or NOTHING
        self.orientation_known = not config.payload.from_pose
        self._orientation: Sequence[float] | None = None   #: the latest usable one

    def set_orientation(self, orientation: Sequence[float]) -> bool:
        """The moving part's latest orientation (quaternion x, y, z, w, from a pose): the payload turns with it.

        False (and the payload kept) for an unusable quaternion; True when taken or when there is nothing to do.
        """
        if not self.config.payload.from_pose:
            return True
        reading = self.config.payload.reading(orientation)
        if reading is None:
            return False
        self.payload = reading
        self._orientation = orientation
        self.orientation_known = True
        return True

    def carry_orientation_from(self, other: Estimator) -> None:
        """Start from ``other``'s latest orientation (a new parameter set must not drop the payload's)."""
        if other._orientation is not None:
            self.set_orientation(other._orientation)

    def payload_rows(self, orientations: FloatArray) -> FloatArray:
        """What the sensor reads of the payload at each of ``orientations`` (N, 4): (N, 6), offline.

        Rows of unusable quaternions (and all rows without a pose-driven payload) are the current payload.
        """
        out = np.tile(np.asarray(self.payload, dtype=np.float64), (len(orientations), 1))
        if self.config.payload.from_pose:
            readings = self.config.payload.readings(orientations)   # (NaN rows: unusable quaternions)
            usable = np.isfinite(readings).all(axis=1)
            out[usable] = readings[usable]
        return out

    def warm_from(self, other: Estimator) -> None:
        """Start from a copy of ``other``'s cache of minimal sets when it serves the same task (else nothing).

        Minimal sets depend only on the task, so a new epsilon, bias or sensor
        keeps them.  Safe while ``other`` is in use by another thread.
        """
        if other.task is self.task:
            self._minimal_of = dict(other._minimal_of)
        self.carry_orientation_from(other)

    def likely_sets(self) -> list[tuple[BoolArray, BoolArray, bool]]:
        """The distinct (compatible, minimal, uninformative) of a spread of wrenches, their minimal sets cached.

        The wrenches: zero, and :data:`SPREAD_DIRECTIONS` directions spread
        over the sphere (in units of epsilon) at :data:`SPREAD_SCALES` times
        the resolution box.  That gives most sets a sample can have: far from
        zero the box is small beside the wrench, and the set depends mostly
        on its direction.  Called when a task is built, so that the first
        sample of each of these sets does not pay for its minimal set and its
        encoding.  At most :data:`SPREAD_SETS` sets.
        """
        points = np.concatenate([np.zeros((1, 3))] +   # and the zero wrench: what a sample of no contact gives
                                [_sphere(SPREAD_DIRECTIONS) * self.eps * scale for scale in SPREAD_SCALES])
        flags = self.view.flags(points, self.eps)
        uninformative = np.all(np.abs(points) <= self.eps, axis=1)
        out: list[tuple[BoolArray, BoolArray, bool]] = []
        seen: set[tuple[bytes, bool]] = set()
        for row, flat in zip(flags, uninformative.tolist()):
            key = row.tobytes()
            if (key, flat) in seen:
                continue
            seen.add((key, flat))
            compatible = np.ascontiguousarray(row)
            minimal = self._minimal_of.get(key)
            if minimal is None:
                minimal = self.minimal(compatible)
                if len(self._minimal_of) < MINIMAL_CACHE:
                    self._minimal_of[key] = minimal
            out.append((compatible, minimal, flat))
            if len(out) == SPREAD_SETS:
                break
        return out

    def minimal(self, compatible: BoolArray) -> BoolArray:
        """The minimal flags of one row of compatible flags, computed (:meth:`sample` caches them)."""
        minimal: BoolArray = compatible & ~(compatible @ self._subsets_t)
        return minimal

    def accepts_frame(self, frame_id: str) -> bool:
        """Whether a sample in ``frame_id`` is to be classified."""
        return not self.config.frame_id or frame_id == self.config.frame_id

    def planar(self, force: FloatArray, torque: FloatArray, payload: FloatArray | None = None) -> FloatArray:
        """Sensor-axes planar wrenches ``(N, 3)``: payload and bias removed, plane picked, sign applied.

        ``payload``: (N, 6) readings of the payload, one a row (default: the current one for all).
        """
        p = np.asarray(self.payload if payload is None else payload, dtype=np.float64).reshape(-1, 6)
        f = (force - p[:, :3]) - self._bias_force
        t = (torque - p[:, 3:]) - self._bias_torque
        out = np.empty((len(f), 3))
        out[:, :2] = f[:, self._force_axes]
        out[:, 2] = t[:, self._torque_axis]
        out *= self._sign
        return out

    def classify(self, force: ArrayLike, torque: ArrayLike, frames: Sequence[str] | None = None,
                 eps: FloatArray | None = None, payload: FloatArray | None = None) -> Classified:
        """A batch of raw readings ``(N, 3)`` each (sensor frame) with their frames.

        A sample is skipped (``NON_FINITE``) when any of its six components is
        not finite, used by the plane or not: a sensor that sends NaN is not
        to be trusted on the other axes.  ``eps`` overrides the configured
        epsilon (a checked array), as the classify service allows.
        ``payload``: (N, 6) readings of the payload to subtract (default: the
        current :attr:`payload` for every row; :meth:`payload_rows` makes them).
        """
        f = np.asarray(force, dtype=np.float64).reshape(-1, 3)
        t = np.asarray(torque, dtype=np.float64).reshape(-1, 3)
        e = self.eps if eps is None else eps
        n = len(f)
        status = np.zeros(n, dtype=np.int8)
        finite = np.isfinite(f).all(axis=1) & np.isfinite(t).all(axis=1)
        status[~finite] = NON_FINITE
        if frames is not None and self.config.frame_id:
            mismatch = np.fromiter((fr != self.config.frame_id for fr in frames), dtype=bool, count=n)
            status[mismatch] = FRAME_MISMATCH
        with np.errstate(invalid='ignore', over='ignore'):
            planar = self.planar(f, t, payload)
            wrench = planar @ self._to_task_t
        ok = status == OK
        flags = np.zeros((n, len(self.names)), dtype=bool)
        uninformative = np.zeros(n, dtype=bool)
        if ok.all():
            rows = planar
        else:
            rows = planar[ok]
        if len(rows):
            with np.errstate(invalid='ignore', over='ignore'):
                # A finite reading can still overflow in the plane or the conversion to the task frame.
                good = np.isfinite(rows).all(axis=1) & np.isfinite(wrench[ok]).all(axis=1)
            if not good.all():
                bad_rows = np.flatnonzero(ok)[~good]
                status[bad_rows] = NON_FINITE
                ok = status == OK
                rows = planar[ok]
            block = self.view.flags(rows, e)
            flags[ok] = block
            uninformative[ok] = np.all(np.abs(rows) <= e, axis=1)
        minimal = flags & ~((flags.astype(np.float32) @ self._subsets.T) > 0)
        return Classified(status, wrench, flags, minimal, uninformative)

    def classify_one(self, force: Sequence[float], torque: Sequence[float], frame_id: str = '',
                     eps: FloatArray | None = None) -> Classified:
        """One sample (a batch of one)."""
        return self.classify([force], [torque], [frame_id], eps)

    def sample(self, values: Sequence[float], frame_id: str) -> Sample:
        """One raw reading ``(fx, fy, fz, tx, ty, tz)``: the same result as :meth:`classify`, faster.

        The node's path for a wake-up of one message in every_sample, and of
        a few messages where the loops are not compiled or the node does not
        track (else :mod:`.sample_step` does this and the tracker step in one
        call): plain floats where numpy would cost more than the arithmetic.
        """
        status, x, y, z, wrench, uninformative = self.in_plane(values, frame_id)
        if status != OK:
            return Sample(status)
        return self.finish(wrench, self.view.flags_xyz(x, y, z, self.eps), uninformative)

    def in_plane(self, values: Sequence[float],
                 frame_id: str) -> tuple[int, float, float, float, tuple[float, float, float], bool]:
        """:meth:`sample`'s first half: (status, x, y, z in the sensor's plane, the task-frame wrench, uninformative).

        Bias removed, plane and sign applied; the rest is NaN unless the status is OK.
        """
        if self.config.frame_id and frame_id != self.config.frame_id:
            return FRAME_MISMATCH, math.nan, math.nan, math.nan, _NO_WRENCH, False
        if not math.isfinite(values[0] + values[1] + values[2] + values[3] + values[4] + values[5]):
            if not all(math.isfinite(v) for v in values):   # (a finite sum can overflow: then look closer)
                return NON_FINITE, math.nan, math.nan, math.nan, _NO_WRENCH, False
        a, b, n, sign = self._pick
        bias = self._bias_six
        payload = self.payload
        x = sign * ((values[a] - payload[a]) - bias[a])
        y = sign * ((values[b] - payload[b]) - bias[b])
        z = sign * ((values[n] - payload[n]) - bias[n])
        t00, t01, t02, t10, t11, t12, t20, t21, t22 = self._to_task_flat
        wrench = (x * t00 + y * t10 + z * t20, x * t01 + y * t11 + z * t21, x * t02 + y * t12 + z * t22)
        if not math.isfinite(x + y + z + wrench[0] + wrench[1] + wrench[2]):   # overflow in the plane or frame
            if not all(math.isfinite(v) for v in (x, y, z, *wrench)):
                return NON_FINITE, math.nan, math.nan, math.nan, _NO_WRENCH, False
        e = self._eps_list
        return OK, x, y, z, wrench, abs(x) <= e[0] and abs(y) <= e[1] and abs(z) <= e[2]

    def finish(self, wrench: tuple[float, float, float], compatible: BoolArray, uninformative: bool) -> Sample:
        """:meth:`sample`'s second half, from the sample's compatible flags: its minimal set (cached)."""
        key = compatible.tobytes()
        minimal = self._minimal_of.get(key)
        if minimal is None:
            minimal = self.minimal(compatible)
            if len(self._minimal_of) < MINIMAL_CACHE:
                self._minimal_of[key] = minimal
        return Sample(OK, wrench, compatible, minimal, uninformative, key)


_NO_WRENCH = (math.nan, math.nan, math.nan)


class Sample(NamedTuple):
    """The result of :meth:`Estimator.sample` (fields other than ``status`` are set when OK)."""

    status: int
    wrench: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    compatible: BoolArray | None = None
    minimal: BoolArray | None = None
    uninformative: bool = False
    key: bytes = b''                           #: ``compatible.tobytes()``: the set, as a dict key


def checked_epsilon(values: Sequence[float], what: str = 'epsilon') -> FloatArray:
    """An epsilon override: 3 finite numbers > 0, or TaskError."""
    eps = validate_epsilon(values, what)
    if np.any(eps <= 0):
        raise TaskError(f'{what}: every component must be > 0, got {list(map(float, eps))}')
    return eps


def _sphere(n: int) -> FloatArray:
    """``n`` unit vectors spread evenly over the sphere (a Fibonacci lattice), ``(n, 3)``."""
    i = np.arange(n) + 0.5
    polar = np.arccos(1.0 - 2.0 * i / n)
    azimuth = math.pi * (1.0 + math.sqrt(5.0)) * i
    return np.column_stack((np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)))
