"""Counters and timings behind the node's diagnostics.

Counts run since start.  Timings are kept twice: since start, and for the
last report period only, so that one slow moment (a task load, a stall)
does not dominate the maximum for ever.  The input rate, the level (WARN
while the last period had empty results or skipped samples) and which input
loop served are over the last period; the totals stand beside them.  Updates
come from the wrench thread and reports from the executor thread; a lock
keeps each report consistent.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import threading

import numpy as np

from .estimator import FRAME_MISMATCH, NON_FINITE, Classified, EstimatorConfig

#: diagnostic_msgs/DiagnosticStatus levels.
OK, WARN, ERROR = 0, 1, 2


@dataclass
class Timing:
    """Per-sample classification time: count, total and maximum (seconds)."""

    count: int = 0
    total: float = 0.0
    maximum: float = 0.0

    def add(self, samples: int, seconds: float) -> None:
        """A batch of ``samples`` that took ``seconds``."""
        if samples:
            self.count += samples
            self.total += seconds
            self.maximum = max(self.maximum, seconds / samples)

    @property
    def mean(self) -> float:
        """Mean seconds per sample."""
        return self.total / self.count if self.count else 0.0


#: What a compiled loop counts in :attr:`Statistics.live` as it goes (int64 each): samples classified,
#: uninformative ones among them, results published, results not sent (no subscriber), samples with an
#: empty set; then, for the loop's own use, its wake-ups and its last error's return code.
LIVE_CLASSIFIED, LIVE_UNINFORMATIVE, LIVE_PUBLISHED, LIVE_UNSENT, LIVE_EMPTY, LIVE_WAKEUPS, LIVE_RETURN_CODE = (
    range(7))
LIVE = 7


@dataclass
class Statistics:
    """Running counts since start, and the last period's rate and timings.

    ``received``, ``classified``, ``empty``, ``uninformative``, ``published``
    and ``unsent`` include :attr:`live`, the counts the compiled input loop adds
    to while it runs (read by other threads as it goes).
    """

    _received: int = 0
    _classified: int = 0
    _empty: int = 0
    _uninformative: int = 0
    non_finite: int = 0
    frame_mismatch: int = 0
    malformed: int = 0       #: messages that could not be decoded
    errors: int = 0          #: exceptions while handling messages
    _published: int = 0
    _unsent: int = 0         #: results not encoded: contact_situations had no subscriber
    wakeups: int = 0
    poses: int = 0           #: poses received and solved
    bad_poses: int = 0       #: poses with NaN/inf or a zero quaternion
    pose_time: Timing = field(default_factory=Timing)   #: configuration test per pose
    time_total: Timing = field(default_factory=Timing)
    time_window: Timing = field(default_factory=Timing)
    _window_count: int = 0
    window_start: float | None = None
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False, compare=False)
    live: np.ndarray = field(default_factory=lambda: np.zeros(LIVE, dtype=np.int64), repr=False, compare=False)
    _live_at_window: int = 0   #: live classified at the start of the period
    _python_window: int = 0    #: samples the Python input path classified in the current period
    _empty_window: int = 0     #: empty results in the period (the Python path's; the live ones by difference)
    _live_empty_at_window: int = 0
    _skipped_at_window: int = 0

    @property
    def received(self) -> int:
        """Samples received (classified, skipped or malformed)."""
        return self._received + int(self.live[LIVE_CLASSIFIED])

    @property
    def classified(self) -> int:
        """Samples classified."""
        return self._classified + int(self.live[LIVE_CLASSIFIED])

    @property
    def empty(self) -> int:
        """Classified samples with no compatible situation."""
        return self._empty + int(self.live[LIVE_EMPTY])

    @property
    def uninformative(self) -> int:
        """Classified samples whose box holds the zero wrench."""
        return self._uninformative + int(self.live[LIVE_UNINFORMATIVE])

    @property
    def published(self) -> int:
        """Results published on contact_situations."""
        return self._published + int(self.live[LIVE_PUBLISHED])

    @property
    def unsent(self) -> int:
        """Results not encoded: contact_situations had no subscriber."""
        return self._unsent + int(self.live[LIVE_UNSENT])

    @property
    def window_count(self) -> int:
        """Samples received in the current period."""
        return self._window_count + int(self.live[LIVE_CLASSIFIED]) - self._live_at_window

    def count_published(self) -> None:
        """One result published."""
        self._published += 1

    def count_unsent(self) -> None:
        """One result not encoded (nobody subscribes)."""
        self._unsent += 1

    def record(self, batch: Classified, seconds: float) -> None:
        """Count one classified batch and its classification time."""
        n = len(batch)
        with self.lock:
            self._received += n
            self._window_count += n
            skipped_nf = int(np.count_nonzero(batch.status == NON_FINITE))
            skipped_fm = int(np.count_nonzero(batch.status == FRAME_MISMATCH))
            self.non_finite += skipped_nf
            self.frame_mismatch += skipped_fm
            ok = batch.status == 0
            classified = int(np.count_nonzero(ok))
            self._classified += classified
            self._python_window += classified
            empty = int(np.count_nonzero(ok & ~batch.compatible.any(axis=1)))
            self._empty += empty
            self._empty_window += empty
            self._uninformative += int(np.count_nonzero(batch.uninformative))
            self.time_total.add(classified, seconds)
            self.time_window.add(classified, seconds)

    def record_sample(self, status: int, seconds: float, empty: bool, uninformative: bool) -> None:
        """Count one sample (the single-sample path)."""
        with self.lock:
            self._received += 1
            self._window_count += 1
            if status == NON_FINITE:
                self.non_finite += 1
            elif status == FRAME_MISMATCH:
                self.frame_mismatch += 1
            else:
                self._classified += 1
                self._python_window += 1
                self._empty += empty
                self._empty_window += empty
                self._uninformative += uninformative
                self.time_total.add(1, seconds)
                self.time_window.add(1, seconds)

    def record_timings(self, classified: int, seconds: float, maximum: float) -> None:
        """The classification time of ``classified`` samples: ``seconds`` in all, ``maximum`` the longest.

        The compiled input loop's samples between two of its returns (counted in :attr:`live`).
        """
        if not classified:
            return
        with self.lock:
            for timing in (self.time_total, self.time_window):
                timing.count += classified
                timing.total += seconds
                timing.maximum = max(timing.maximum, maximum)

    def count_malformed(self, n: int = 1) -> None:
        """Messages that could not be decoded (counted as received, not classified)."""
        with self.lock:
            self._received += n
            self._window_count += n
            self.malformed += n

    def count_bad_pose(self) -> None:
        """A pose that could not be used."""
        with self.lock:
            self.bad_poses += 1

    def record_pose(self, seconds: float) -> None:
        """A pose and the time its configuration test took."""
        with self.lock:
            self.poses += 1
            self.pose_time.add(1, seconds)

    def count_error(self, n: int = 1) -> None:
        """Messages lost to an exception."""
        with self.lock:
            self.errors += n

    @property
    def skipped(self) -> int:
        """Samples received but not classified, for any reason."""
        return self.non_finite + self.frame_mismatch + self.malformed + self.errors

    def report(self, config: EstimatorConfig, now: float) -> tuple[int, str, list[tuple[str, str]]]:
        """(level, message, key/values) for one diagnostics status; restarts the period.

        The level is WARN while the last period had empty results or skipped samples (the totals since
        start stay in the values, and in the message).
        """
        with self.lock:
            elapsed = now - self.window_start if self.window_start is not None else 0.0
            rate = self.window_count / elapsed if elapsed > 0 else 0.0
            window = self.time_window
            live_classified, live_empty = int(self.live[LIVE_CLASSIFIED]), int(self.live[LIVE_EMPTY])
            compiled_window = live_classified - self._live_at_window
            python_window = self._python_window
            empty_window = self._empty_window + live_empty - self._live_empty_at_window
            skipped_window = self.skipped - self._skipped_at_window
            self.window_start, self._window_count, self.time_window = now, 0, Timing()
            self._live_at_window, self._live_empty_at_window = live_classified, live_empty
            self._python_window = self._empty_window = 0
            self._skipped_at_window = self.skipped
            values = [
                ('input rate (Hz)', f'{rate:.1f}'),
                ('samples received', str(self.received)),
                ('samples classified', str(self.classified)),
                ('samples skipped (non-finite)', str(self.non_finite)),
                ('samples skipped (frame mismatch)', str(self.frame_mismatch)),
                ('messages malformed', str(self.malformed)),
                ('errors', str(self.errors)),
                ('empty results', str(self.empty)),
                ('uninformative results', str(self.uninformative)),
                ('results published', str(self.published)),
                ('results not sent (no subscriber)', str(self.unsent)),
                ('classification time mean, last period (us)', f'{window.mean * 1e6:.1f}'),
                ('classification time max, last period (us)', f'{window.maximum * 1e6:.1f}'),
                ('classification time mean, since start (us)', f'{self.time_total.mean * 1e6:.1f}'),
                ('classification time max, since start (us)', f'{self.time_total.maximum * 1e6:.1f}'),
                ('poses received', str(self.poses)),
                ('poses skipped (not finite)', str(self.bad_poses)),
                ('configuration test per pose, mean (ms)', f'{self.pose_time.mean * 1e3:.2f}'),
                ('configuration test per pose, max (ms)', f'{self.pose_time.maximum * 1e3:.2f}'),
            ]
            skipped, empty, classified = self.skipped, self.empty, self.classified
        ex, ey, et = config.eps
        values += [
            ('task', config.task.name),
            ('task file', config.task_file),
            ('epsilon (fx N, fy N, tau N*m)', f'{ex:g}, {ey:g}, {et:g}'),
            ('sensor pose (x, y, yaw)', ', '.join(f'{v:g}' for v in config.sensor.pose)),
            ('reaction sign', str(config.sensor.reaction_sign)),
            ('plane', config.sensor.plane),
            ('bias force (N)', ', '.join(f'{v:g}' for v in config.bias_force)),
            ('bias torque (N*m)', ', '.join(f'{v:g}' for v in config.bias_torque)),
            ('rotated box bound', 'none: exact (domains mapped into the sensor frame)'),
        ]
        values += [('samples served by the compiled loop, last period', str(compiled_window)),
                   ('samples served by the Python path, last period', str(python_window)),
                   ('empty results, last period', str(empty_window)),
                   ('samples skipped, last period', str(skipped_window))]
        level = WARN if (empty_window or skipped_window) else OK
        message = (f'last period: {empty_window} empty, {skipped_window} skipped (since start: {classified} '
                   f'classified, {skipped} skipped, {empty} empty)' if level else 'ok')
        return level, message, values
