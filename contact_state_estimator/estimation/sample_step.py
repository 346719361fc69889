"""One sample classified, fused and tracked in one compiled call: the node's per-message path.

With tracking on, each message costs :meth:`.Estimator.sample` (one
compiled call for the separating-axis test, with Python around it) and then
:meth:`.Fusion.update_one` (the pose's flags, and one compiled call for the
tracker step, with Python around that).  At 1 kHz every message meets cold
caches, and each Python layer costs more than its arithmetic.
:class:`SampleStep` does the same work with the arithmetic of both in one
call (:func:`..compiled.inner_loops.sample_step`), and the same results
(``test/estimation/test_sample_step.py`` compares them bit for bit).

It exists only when the loops are compiled: without numba the node keeps the
two calls.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from ..geometry.cones import BoolArray
from .estimator import OK, Estimator, Sample
from .fusion import Fusion, estimate_note_index, joined
from .tracking import HOLD, OUTLIER_RUN, TIE, UNDERFLOW

#: What :meth:`.Fusion.update_one` returns: (fused, configuration used, note, estimate, time in estimate).
Tracked = tuple[BoolArray, bool, str, int, float]


class SampleStep:
    """:meth:`.Estimator.sample` and then :meth:`.Fusion.update_one`, for one estimator, as one compiled call."""

    def __init__(self, estimator: Estimator, loop: Any, arrays: tuple[np.ndarray, ...]) -> None:
        self.estimator = estimator
        self._loop = loop
        self._arrays = arrays   #: the separating-axis test's arrays for the estimator's epsilon
        self._no_pose = np.ones(len(estimator.names), dtype=np.bool_)   #: (passed, not used, without a pose)

    @classmethod
    def of(cls, estimator: Estimator, fusion: Fusion) -> SampleStep | None:
        """The step for ``estimator`` and fusions like ``fusion``; None if there is no tracker or no compiled loop."""
        tracker = fusion.tracker
        if tracker is None or tracker.loops is None:
            return None
        arrays = estimator.view.compiled_arrays(estimator.eps)
        if arrays is None:
            return None
        return cls(estimator, tracker.loops.sample_step, arrays)

    def run(self, values: Sequence[float], frame_id: str, fusion: Fusion,
            stamp: float) -> tuple[Sample, Tracked | None]:
        """(``estimator.sample(values, frame_id)``, then ``fusion.update_one(compatible, stamp)`` or None).

        The second is None when the sample is not classified (its status is
        not OK), as the node then does not track it.  ``fusion`` must have a
        tracker (this step's ``of`` was given one for the same task).
        """
        estimator = self.estimator
        status, x, y, z, wrench, uninformative = estimator.in_plane(values, frame_id)
        if status != OK:
            return Sample(status), None
        flags, note = fusion.pose_flags(stamp)
        tracker = fusion.tracker_to_step()
        assert tracker is not None
        belief = tracker.belief
        dt, weight = tracker.advance(stamp)
        move, explain, proper, rate, prior = tracker.model
        used = flags is not None
        compatible, fused, estimate, posterior, outside = self._loop(
            *self._arrays, x, y, z, uninformative, flags if used else self._no_pose, used,
            belief, move, explain, proper, rate, prior, dt, weight, tracker.outlier_floor, UNDERFLOW, TIE,
            tracker.outside, OUTLIER_RUN, tracker.estimate, HOLD)
        estimate = tracker.settle(int(estimate), posterior, int(outside), stamp)
        return (estimator.finish(wrench, compatible, uninformative),
                (fused, used, joined(note, estimate_note_index(estimate, fused)), estimate,
                 tracker.time_in_estimate(stamp)))
