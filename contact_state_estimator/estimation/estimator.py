"""The configured estimator shared by the node and the offline tools.

An :class:`EstimatorConfig` is an immutable snapshot of every parameter,
validated as a whole by :func:`build_config`.  An :class:`Estimator` turns
raw sensor readings into compatible situations with it.  The node swaps
whole snapshots when parameters change, so a rejected change leaves the old
one in force.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
import json
import math
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..errors import TaskError
from ..geometry.cones import BoolArray, FloatArray
from ..tasks.paths import resolve_task_file
from ..tasks.task import Task
from ..tasks.taskfile import load_task
from .sensor import PLANES, SensorModel, validate_plane, validate_pose, validate_reaction_sign

#: Largest accepted epsilon component (a sanity bound for the parameter range).
EPSILON_MAX = 1e6


@dataclass(frozen=True)
class ParameterSpec:
    """One ROS parameter: its default and what it means."""

    name: str
    default: Any
    description: str
    unit: str = ''


PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec('task_file', '', 'Task YAML file (required). Relative paths resolve against the '
                  'working directory, then the installed share/contact_state_estimator/config/tasks.'),
    ParameterSpec('epsilon.fx', 0.0625, 'Half-width of the resolution box on fx, in the sensor axes '
                  '(must cover noise and drift too)', 'N'),
    ParameterSpec('epsilon.fy', 0.0625, 'Half-width of the resolution box on fy, in the sensor axes', 'N'),
    ParameterSpec('epsilon.tau', 0.001, 'Half-width of the resolution box on tau', 'N*m'),
    ParameterSpec('sensor_pose', [0.0, 0.0, 0.0], '[x, y, yaw] of the sensor frame in the task frame '
                  '(m, m, rad); the box stays axis-aligned in the sensor axes and is classified exactly'),
    ParameterSpec('reaction_sign', 1, '+1 if the sensor reports the force on the part, -1 if the force '
                  'the part exerts'),
    ParameterSpec('plane', 'xy', 'Components forming (fx, fy, tau): xy = (force.x, force.y, torque.z), '
                  'yz = (force.y, force.z, torque.x), zx = (force.z, force.x, torque.y)'),
    ParameterSpec('frame_id', '', "Expected frame of incoming wrenches; '' accepts any"),
)
DEFAULTS: dict[str, Any] = {p.name: p.default for p in PARAMETERS}


def validate_epsilon_value(name: str, value: object) -> str:
    """Empty if ``value`` is a finite number in (0, EPSILON_MAX]."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f'{name} must be a number, got {value!r}'
    if not math.isfinite(value) or not 0 < value <= EPSILON_MAX:
        return f'{name} must be finite and > 0 (at most {EPSILON_MAX:g}), got {value!r}'
    return ''


def validate_value(name: str, value: object) -> str:
    """Check one parameter on its own (no file access); empty when fine."""
    if name.startswith('epsilon.'):
        return validate_epsilon_value(name, value)
    if name == 'sensor_pose':
        return validate_pose(value)
    if name == 'reaction_sign':
        return validate_reaction_sign(value)
    if name == 'plane':
        return validate_plane(value)
    if name in ('task_file', 'frame_id') and not isinstance(value, str):
        return f'{name} must be a string, got {value!r}'
    return ''


@dataclass(frozen=True)
class EstimatorConfig:
    """Every parameter, validated, with the task loaded."""

    task: Task
    task_file: str
    eps: tuple[float, float, float]
    sensor: SensorModel = field(default_factory=SensorModel)
    frame_id: str = ''

    @property
    def eps_array(self) -> FloatArray:
        """Epsilon as an array."""
        return np.array(self.eps)


def build_config(values: Mapping[str, Any], previous: EstimatorConfig | None = None,
                 loader: Callable[[str], Task] | None = None) -> EstimatorConfig:
    """Validate ``values`` (parameter name -> value) into a config, or raise TaskError.

    The task is reloaded only when ``task_file`` differs from ``previous``.
    """
    merged = {**DEFAULTS, **values}
    for name in DEFAULTS:
        reason = validate_value(name, merged[name])
        if reason:
            raise TaskError(reason)
    task_file = str(merged['task_file'])
    if previous is not None and previous.task_file == task_file:
        task = previous.task
    else:
        task = (loader or (lambda name: load_task(resolve_task_file(name))))(task_file)
    pose = tuple(float(v) for v in merged['sensor_pose'])
    sensor = SensorModel((pose[0], pose[1], pose[2]), int(merged['reaction_sign']), str(merged['plane']))
    eps = (float(merged['epsilon.fx']), float(merged['epsilon.fy']), float(merged['epsilon.tau']))
    return EstimatorConfig(task, task_file, eps, sensor, str(merged['frame_id']))


#: Why a sample gave no output.
NON_FINITE = 'non_finite'
FRAME_MISMATCH = 'frame_mismatch'


@dataclass(frozen=True)
class Outcome:
    """What became of one sample."""

    skipped: str                 #: '' when classified, else NON_FINITE or FRAME_MISMATCH
    wrench: FloatArray           #: the task-frame wrench (fx, fy, tau)
    compatible: tuple[str, ...] = ()


class Estimator:
    """Classify raw sensor readings with one configuration snapshot."""

    def __init__(self, config: EstimatorConfig) -> None:
        self.config = config
        sensor = config.sensor
        self._view = config.task if sensor.is_identity else config.task.seen_from(sensor.to_task)
        self._eps = config.eps_array
        self._names = config.task.situation_names
        self._axes = PLANES[sensor.plane]
        self._to_task_t = sensor.to_task.T

    def accepts_frame(self, frame_id: str) -> bool:
        """Whether a sample in ``frame_id`` is to be classified."""
        return not self.config.frame_id or frame_id == self.config.frame_id

    def process(self, frame_id: str, force: Sequence[float], torque: Sequence[float]) -> Outcome:
        """One sample: check it, convert it, classify it (the node's per-message path)."""
        a, b, normal = self._axes
        sign = self.config.sensor.reaction_sign
        planar = np.array([[sign * force[a], sign * force[b], sign * torque[normal]]])
        wrench = planar[0] @ self._to_task_t
        if not self.accepts_frame(frame_id):
            return Outcome(FRAME_MISMATCH, wrench)
        if not (math.isfinite(planar[0, 0]) and math.isfinite(planar[0, 1]) and math.isfinite(planar[0, 2])):
            return Outcome(NON_FINITE, wrench)
        flags = self._view.flags(planar, self._eps)[0]
        return Outcome('', wrench, tuple(n for n, ok in zip(self._names, flags) if ok))

    def process_batch(self, forces: ArrayLike, torques: ArrayLike) -> tuple[FloatArray, BoolArray, BoolArray]:
        """Many samples (frames already checked): task wrenches, finite mask, ``(N, S)`` flags.

        Rows that are not finite get all-False flags and ``finite`` False.
        """
        planar = self.config.sensor.planar(forces, torques).reshape(-1, 3)
        finite = np.all(np.isfinite(planar), axis=1)
        flags = np.zeros((len(planar), len(self._names)), dtype=bool)
        if finite.any():
            flags[finite] = self._view.classify_batch(planar[finite], self._eps)
        return self.config.sensor.task_wrench(planar), finite, flags


def result_json(sec: int, nanosec: int, frame_id: str, task: str,
                compatible: tuple[str, ...] | list[str]) -> str:
    """The ``data`` of one published result (JSON, built by hand: this is the hot path)."""
    names = ', '.join(_quoted(n) for n in compatible)
    return (f'{{"stamp": {{"sec": {int(sec)}, "nanosec": {int(nanosec)}}}, "frame_id": {_quoted(frame_id)}, '
            f'"task": {_quoted(task)}, "compatible": [{names}]}}')


@lru_cache(maxsize=4096)
def _quoted(text: str) -> str:
    return json.dumps(text)
