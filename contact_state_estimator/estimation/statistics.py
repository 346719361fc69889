"""Counters and timings behind the node's diagnostics."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

from .estimator import FRAME_MISMATCH, NON_FINITE, EstimatorConfig, Outcome

#: diagnostic_msgs/DiagnosticStatus levels.
OK, WARN, ERROR = 0, 1, 2


@dataclass
class Statistics:
    """Running counts since start, and the input rate since the last report."""

    received: int = 0
    classified: int = 0
    empty: int = 0
    skipped: Counter[str] = field(default_factory=Counter)
    time_total: float = 0.0
    time_max: float = 0.0
    window_count: int = 0
    window_start: float | None = None

    def record(self, outcome: Outcome, seconds: float) -> None:
        """Count one sample and, if classified, its classification time."""
        self.received += 1
        self.window_count += 1
        if outcome.skipped:
            self.skipped[outcome.skipped] += 1
            return
        self.classified += 1
        self.empty += not outcome.compatible
        self.time_total += seconds
        self.time_max = max(self.time_max, seconds)

    def report(self, config: EstimatorConfig, now: float) -> tuple[int, str, list[tuple[str, str]]]:
        """(level, message, key/values) for one diagnostics status; restarts the rate window."""
        elapsed = now - self.window_start if self.window_start is not None else 0.0
        rate = self.window_count / elapsed if elapsed > 0 else 0.0
        self.window_start, self.window_count = now, 0
        mean = self.time_total / self.classified if self.classified else 0.0
        ex, ey, et = config.eps
        values = [
            ('input rate (Hz)', f'{rate:.1f}'),
            ('samples received', str(self.received)),
            ('samples classified', str(self.classified)),
            ('samples skipped (non-finite)', str(self.skipped[NON_FINITE])),
            ('samples skipped (frame mismatch)', str(self.skipped[FRAME_MISMATCH])),
            ('empty results', str(self.empty)),
            ('classification time mean (us)', f'{mean * 1e6:.1f}'),
            ('classification time max (us)', f'{self.time_max * 1e6:.1f}'),
            ('task', config.task.name),
            ('task file', config.task_file),
            ('epsilon (fx N, fy N, tau N*m)', f'{ex:g}, {ey:g}, {et:g}'),
            ('sensor pose (x, y, yaw)', ', '.join(f'{v:g}' for v in config.sensor.pose)),
            ('reaction sign', str(config.sensor.reaction_sign)),
            ('plane', config.sensor.plane),
            ('rotated box bound', 'none: exact (domains mapped into the sensor frame)'),
        ]
        skipped = sum(self.skipped.values())
        level = WARN if (self.empty or skipped) else OK
        message = (f'{self.classified} classified, {skipped} skipped, {self.empty} empty'
                   if level else 'ok')
        return level, message, values
