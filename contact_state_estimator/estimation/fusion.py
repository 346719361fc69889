"""The current situation: the force-compatible set, narrowed by configuration, filtered over time.

Per sample:

1. the **force-compatible** flags come from the :class:`.Estimator`;
2. the **configuration-compatible** flags come from the latest measured pose
   (:mod:`..tasks.configuration`), if it is not further than ``pose_timeout``
   from the sample's stamp, its configuration cell is solved, and the task has
   part geometry (a geometric task file); otherwise configuration does not
   filter, and the note says why;
3. the **fused** flags are their intersection;
4. the **tracker** (:mod:`.tracking`) turns the fused flags into the current
   estimate; the note also says when the estimate is held through a short
   run of samples that rule it out, or when there is none.

The node and ``contact_state_replay`` share this class.  Poses may be set from
another thread than the samples' (the node's pose thread): the latest pose is
one reference swapped at once, and a reset is a flag the sample thread acts on.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ..geometry.cones import BoolArray, FloatArray
from ..tasks.configuration import ConfigurationTest, PlanarPose, PoseBounds
from ..tasks.task import Task
from .payload import payload_of
from .tracking import NONE, Tracker, TrackingSettings

NO_GEOMETRY = 'the task has no part geometry (explicit form): configuration not used'
NO_POSE = 'no pose received: configuration not used'
UNSOLVED = "the latest pose's configuration cell is still being solved: configuration not used"
COARSE = "configuration from the latest pose's coarse cell (looser) while its own cell is being solved"
#: The estimate's part of the note: '' while the estimate is in the sample's fused set.
HELD = 'the estimate is held through a short run of samples that rule it out'
NO_ESTIMATE = 'no situation is compatible: no estimate'
ESTIMATE_NOTES = ('', HELD, NO_ESTIMATE)


#: Added to the stale note when the payload turns with the pose: it is compensated all the same.
PAYLOAD_STALE = 'payload compensated with the latest orientation'


def stale_note(timeout: float, payload_from_pose: bool = False) -> str:
    """The note of a sample whose latest pose is too far from it."""
    note = f'the latest pose is more than pose_timeout ({timeout:g} s) from the sample: configuration not used'
    return f'{note}, {PAYLOAD_STALE}' if payload_from_pose else note


def estimate_note_index(estimate: int, fused: BoolArray) -> int:
    """The estimate's note (an index in :data:`ESTIMATE_NOTES`): 0 in the fused set, 1 held, 2 none."""
    if estimate == NONE:
        return 2
    return 0 if fused[estimate] else 1


def joined(pose_note: str, estimate_index: int) -> str:
    """The sample's note: why configuration was not used, and what the estimate is, joined by '; '."""
    second = ESTIMATE_NOTES[estimate_index]
    return f'{pose_note}; {second}' if pose_note and second else pose_note or second


@dataclass(frozen=True)
class FusionSettings:
    """The node's pose and tracking parameters."""

    bounds: PoseBounds = PoseBounds(0.001, 0.01)
    pose_timeout: float = 0.1
    tracking: TrackingSettings | None = field(default_factory=TrackingSettings)   #: None: no tracker
    payload_from_pose: bool = False   #: the payload turns with the pose (the stale note says it is compensated)


@dataclass
class Fused:
    """A batch's results, row per sample."""

    fused: BoolArray              #: (N, S)
    configuration_used: np.ndarray   #: (N,) bool
    note: list[str]               #: (N,) '' where configuration was used and the estimate is fused
    estimate: np.ndarray          #: (N,) situation index, -1 without a tracker (or NONE)
    posterior: FloatArray         #: (N, S) after each sample ((N, 0) without a tracker)
    time_in_estimate: FloatArray  #: (N,) s

    @property
    def probability(self) -> FloatArray:
        """(N,): each estimate's posterior probability (0 without a tracker, or for NONE)."""
        if not self.posterior.shape[1]:
            return np.zeros(len(self.estimate))
        rows = np.arange(len(self.estimate))
        return np.where(self.estimate >= 0, self.posterior[rows, np.maximum(self.estimate, 0)], 0.0)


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
                          float(values.get('pose_timeout', 0.1)), tracking, payload_of(values).from_pose)


class Fusion:
    """Force, configuration and time for one task."""

    def __init__(self, task: Task, settings: FusionSettings) -> None:
        self.task = task
        self.settings = settings
        situations = [s.contacts for s in task.situations]
        self.configuration = (ConfigurationTest(task.geometry, situations, settings.bounds)
                              if task.geometry is not None else None)
        self.tracker = Tracker(task, settings.tracking) if settings.tracking is not None else None
        #: (flags or None while the pose's cell is unsolved, stamp, whether the flags are the coarse cell's)
        self._latest: tuple[BoolArray | None, float, bool] | None = None
        self._reset = False
        self.poses = 0   #: poses set so far
        self.stale = stale_note(settings.pose_timeout, settings.payload_from_pose)

    def set_pose(self, pose: PlanarPose, stamp: float) -> None:
        """A measured pose (header stamp ``stamp``, s): solved here (cached per cell), then used by later samples."""
        flags = self.configuration.compatible(pose) if self.configuration is not None else None
        self.set_pose_flags(flags, stamp)

    def set_pose_flags(self, flags: BoolArray | None, stamp: float, coarse: bool = False) -> None:
        """A measured pose's configuration-compatible flags, already found (None: its cell is not solved yet).

        ``coarse``: the flags are its coarse cell's (looser, still sound), while its own cell is solved.
        """
        if flags is not None:
            flags = np.ascontiguousarray(flags, dtype=np.bool_)   # (as the compiled sample step takes them)
        self._latest = (flags, stamp, coarse and flags is not None)
        self.poses += 1

    @property
    def latest_pose(self) -> tuple[BoolArray | None, float, bool] | None:
        """(configuration-compatible flags or None, stamp, coarse) of the latest pose, or None before the first."""
        return self._latest

    def request_reset(self) -> None:
        """Restart the tracker from its prior before the next sample."""
        self._reset = True

    def pose_flags(self, stamp: float) -> tuple[BoolArray | None, str]:
        """(the configuration-compatible flags to use for a sample at ``stamp``, or None; why not, '' if used)."""
        latest = self._latest
        if self.configuration is None:
            return None, NO_GEOMETRY
        if latest is None:
            return None, NO_POSE
        flags, pose_stamp, coarse = latest
        if not -self.settings.pose_timeout <= stamp - pose_stamp <= self.settings.pose_timeout:
            return None, self.stale
        if flags is None:
            return None, UNSOLVED
        return flags, COARSE if coarse else ''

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
        return (fused, used, joined(note, estimate_note_index(estimate, fused)), estimate,
                tracker.time_in_estimate(stamp))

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
        n = len(stamps)
        rows = [self.pose_flags(float(t)) for t in stamps]
        used = np.array([flags is not None for flags, _ in rows], dtype=bool)
        fused = compatible.copy()
        for k, (flags, _) in enumerate(rows):
            if flags is not None:
                fused[k] &= flags
        notes = [note for _, note in rows]
        if self.tracker is None:
            return Fused(fused, used, notes, np.full(n, -1), np.zeros((n, 0)), np.zeros(n))
        if self._reset:
            self._reset = False
            self.tracker.reset()
        estimates, posteriors, times = self.tracker.run(fused, stamps)
        notes = [joined(note, estimate_note_index(int(e), f)) for note, e, f in zip(notes, estimates, fused)]
        return Fused(fused, used, notes, estimates, posteriors, times)

    def carry_from(self, other: Fusion) -> None:
        """Keep ``other``'s pose, solved cells and tracker state when only parameters change (same task)."""
        if other.task is not self.task:
            return
        if self.settings.bounds == other.settings.bounds:
            self._latest = other._latest
            self.configuration = other.configuration   # (the same cells: shared, solved once)
        if self.tracker is not None and other.tracker is not None:
            self.tracker.carry_from(other.tracker)
