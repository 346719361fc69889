"""The current situation: the force-compatible set, narrowed by configuration, filtered over time.

Per sample:

1. the **force-compatible** flags come from the :class:`.Estimator`;
2. the **configuration-compatible** flags come from the latest measured pose
   (:mod:`..tasks.configuration`), if it is not older than ``pose_timeout``
   at the sample's stamp and the task has part geometry (a geometric task
   file); otherwise configuration does not filter, and the note says why;
3. the **fused** flags are their intersection;
4. the **tracker** (:mod:`.tracking`) turns the fused flags into the most
   probable situation.

The node and ``contact_state_replay`` share this class.  Poses may be set from
another thread than the samples' (the node solves a new pose on its executor
thread while wrenches arrive on their own): the latest solved pose is one
reference swapped at once, and a reset is a flag the sample thread acts on.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ..geometry.cones import BoolArray, FloatArray
from ..tasks.configuration import ConfigurationTest, PlanarPose, PoseBounds
from ..tasks.task import Task
from .tracking import Tracker, TrackingSettings

NO_GEOMETRY = 'the task has no part geometry (explicit form): configuration not used'
NO_POSE = 'no pose received: configuration not used'


@dataclass(frozen=True)
class FusionSettings:
    """The node's pose and tracking parameters."""

    bounds: PoseBounds = PoseBounds(0.001, 0.01)
    pose_timeout: float = 0.1
    tracking: TrackingSettings | None = field(default_factory=TrackingSettings)   #: None: no tracker


@dataclass
class Fused:
    """A batch's results, row per sample."""

    fused: BoolArray              #: (N, S)
    configuration_used: np.ndarray   #: (N,) bool
    note: list[str]               #: (N,) '' where configuration was used
    estimate: np.ndarray          #: (N,) situation index, -1 without a tracker
    posterior: FloatArray         #: (N, S) after each sample ((N, 0) without a tracker)
    time_in_estimate: FloatArray  #: (N,) s

    @property
    def probability(self) -> FloatArray:
        """(N,): each estimate's posterior probability (0 without a tracker)."""
        if not self.posterior.shape[1]:
            return np.zeros(len(self.estimate))
        return np.asarray(self.posterior[np.arange(len(self.estimate)), self.estimate])


def fusion_settings(values: Mapping[str, Any]) -> FusionSettings:
    """The settings from (validated) node parameter values."""
    tracking = None
    if values.get('tracking.enabled', True):
        default = TrackingSettings()
        eps = tuple(float(values.get(f'epsilon.{axis}', e)) for axis, e in zip(('fx', 'fy', 'tau'), default.eps))
        pose = values.get('sensor_pose', default.sensor_pose)
        tracking = TrackingSettings(float(values.get('tracking.mean_dwell', default.mean_dwell)),
                                    float(values.get('tracking.force_scale', default.force_scale)),
                                    float(values.get('tracking.outlier_rate', default.outlier_rate)),
                                    float(values.get('tracking.correlation_time', default.correlation_time)),
                                    (eps[0], eps[1], eps[2]), (float(pose[0]), float(pose[1]), float(pose[2])))
    return FusionSettings(PoseBounds(float(values.get('pose_uncertainty.position', 0.001)),
                                     float(values.get('pose_uncertainty.orientation', 0.01))),
                          float(values.get('pose_timeout', 0.1)), tracking)


class Fusion:
    """Force, configuration and time for one task."""

    def __init__(self, task: Task, settings: FusionSettings) -> None:
        self.task = task
        self.settings = settings
        situations = [s.contacts for s in task.situations]
        self.configuration = (ConfigurationTest(task.geometry, situations, settings.bounds)
                              if task.geometry is not None else None)
        self.tracker = Tracker(task, settings.tracking) if settings.tracking is not None else None
        self._latest: tuple[BoolArray | None, float] | None = None   #: (flags, stamp) of the latest pose
        self._reset = False
        self.poses = 0   #: poses set so far

    def set_pose(self, pose: PlanarPose, stamp: float) -> None:
        """A measured pose (header stamp ``stamp``, s): solved (cached per cell), then used by later samples."""
        flags = self.configuration.compatible(pose) if self.configuration is not None else None
        if flags is not None:
            flags = np.ascontiguousarray(flags, dtype=np.bool_)   # (as the compiled sample step takes them)
        self._latest = (flags, stamp)
        self.poses += 1

    @property
    def latest_pose(self) -> tuple[BoolArray | None, float] | None:
        """(configuration-compatible flags or None, stamp) of the latest pose, or None before the first."""
        return self._latest

    def request_reset(self) -> None:
        """Restart the tracker from its prior before the next sample."""
        self._reset = True

    def _configuration(self, stamps: FloatArray) -> tuple[BoolArray | None, np.ndarray, list[str]]:
        """(flags or None, per-sample used (N,), per-sample note (N,)) for samples at ``stamps``."""
        n = len(stamps)
        latest = self._latest
        if self.configuration is None:
            return None, np.zeros(n, dtype=bool), [NO_GEOMETRY] * n
        if latest is None:
            return None, np.zeros(n, dtype=bool), [NO_POSE] * n
        flags, stamp = latest
        age = np.asarray(stamps) - stamp
        timeout = self.settings.pose_timeout
        used = np.abs(age) <= timeout if flags is not None else np.zeros(n, dtype=bool)
        notes = ['' if ok else f'latest pose is {a:.3g} s from the sample (pose_timeout {timeout:g} s): '
                 'configuration not used' for ok, a in zip(used.tolist(), age.tolist())]
        return flags, used, notes

    def update_one(self, compatible: BoolArray, stamp: float) -> tuple[BoolArray, bool, str, int, float]:
        """One sample, as :meth:`update` on one row, with fewer numpy calls (the node's single-sample path).

        Returns (fused (S,), configuration used, note, estimate index or -1, time in estimate).
        """
        flags, note = self.pose_flags(stamp)
        used = flags is not None
        fused = compatible & flags if flags is not None else compatible
        tracker = self.tracker_to_step()
        if tracker is None:
            return fused, used, note, -1, 0.0
        estimate = tracker.step(fused, stamp)
        return fused, used, note, estimate, tracker.time_in_estimate(stamp)

    def pose_flags(self, stamp: float) -> tuple[BoolArray | None, str]:
        """(the configuration-compatible flags to use for a sample at ``stamp``, or None; the note, '' if used)."""
        latest = self._latest
        if self.configuration is None:
            return None, NO_GEOMETRY
        if latest is None:
            return None, NO_POSE
        flags, pose_stamp = latest
        age = stamp - pose_stamp
        if -self.settings.pose_timeout <= age <= self.settings.pose_timeout and flags is not None:
            return flags, ''
        return None, (f'latest pose is {age:.3g} s from the sample (pose_timeout '
                      f'{self.settings.pose_timeout:g} s): configuration not used')

    def tracker_to_step(self) -> Tracker | None:
        """The tracker, restarted from its prior first if a reset was asked; None without one."""
        if self.tracker is not None and self._reset:
            self._reset = False
            self.tracker.reset()
        return self.tracker

    def update(self, compatible: BoolArray, stamps: FloatArray) -> Fused:
        """The classified samples of a batch, in order: ``compatible`` (N, S) and their stamps (N,)."""
        compatible = np.asarray(compatible, dtype=bool)
        stamps = np.asarray(stamps, dtype=np.float64)
        flags, used, notes = self._configuration(stamps)
        fused = compatible & flags[None, :] if flags is not None else compatible.copy()
        if flags is not None and not used.all():
            fused[~used] = compatible[~used]
        n = len(stamps)
        if self.tracker is None:
            return Fused(fused, used, notes, np.full(n, -1), np.zeros((n, 0)), np.zeros(n))
        if self._reset:
            self._reset = False
            self.tracker.reset()
        estimates, posteriors, times = self.tracker.run(fused, stamps)
        return Fused(fused, used, notes, estimates, posteriors, times)

    def carry_from(self, other: Fusion) -> None:
        """Keep ``other``'s pose and tracker state when only parameters change (same task)."""
        if other.task is not self.task:
            return
        self._latest = other._latest if self.settings.bounds == other.settings.bounds else None
        if self.tracker is not None and other.tracker is not None:
            self.tracker.carry_from(other.tracker)
