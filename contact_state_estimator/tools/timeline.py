"""Run-length intervals of compatibility over time, and their picture."""

from __future__ import annotations

import numpy as np

from ..geometry.cones import BoolArray, FloatArray


class Timeline:
    """Collects, per situation, the time intervals where it is compatible (O(changes) memory)."""

    def __init__(self, names: list[str]) -> None:
        self.names = names
        self.intervals: list[list[tuple[float, float]]] = [[] for _ in names]
        self._open: list[float | None] = [None] * len(names)
        self._last: float | None = None
        self.first: float | None = None

    def add(self, times: FloatArray, flags: BoolArray) -> None:
        """Samples in time order: ``times`` (n,) seconds, ``flags`` (n, S)."""
        for t, row in zip(times, flags):
            t = float(t)
            if self.first is None:
                self.first = t
            for j, on in enumerate(row):
                start = self._open[j]
                if on and start is None:
                    self._open[j] = t
                elif not on and start is not None:
                    self.intervals[j].append((start, self._last if self._last is not None else t))
                    self._open[j] = None
            self._last = t

    def close(self) -> None:
        """End the intervals still open at the last sample."""
        for j, start in enumerate(self._open):
            if start is not None:
                self.intervals[j].append((start, self._last if self._last is not None else start))
                self._open[j] = None

    def plot(self, path: str, title: str) -> None:
        """Situations on the y axis, time (s from the first sample) on x, bars where compatible."""
        import matplotlib  # noqa: PLC0415
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt  # noqa: PLC0415

        self.close()
        origin = self.first or 0.0
        span = max((self._last or 0.0) - origin, 1e-9)
        fig, ax = plt.subplots(figsize=(10, 0.35 * len(self.names) + 1.5))
        for j, spans in enumerate(self.intervals):
            bars = [(a - origin, max(b - a, span / 2000)) for a, b in spans]
            ax.broken_barh(bars, (j - 0.4, 0.8), color=f'C{j % 10}')
        ax.set_yticks(np.arange(len(self.names)), labels=self.names)
        ax.set_ylim(-0.7, len(self.names) - 0.3)
        ax.invert_yaxis()
        ax.set_xlim(0, span)
        ax.set_xlabel('time from first sample (s, header stamps)')
        ax.set_title(title)
        ax.grid(axis='x', alpha=0.3)
        fig.tight_layout()
        fig.savefig(path, dpi=100)
        plt.close(fig)
