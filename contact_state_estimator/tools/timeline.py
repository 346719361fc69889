"""Run-length intervals of compatibility over time, and their picture."""

from __future__ import annotations

import numpy as np

from ..geometry.cones import BoolArray, FloatArray


def situation_colours(count: int) -> list[tuple[float, float, float, float]]:
    """One distinct colour per situation (tab20 up to 20, then evenly spaced hues)."""
    import matplotlib  # noqa: PLC0415

    cmap = matplotlib.colormaps['tab20' if count <= 20 else 'hsv']
    return [cmap(j / 20 if count <= 20 else j / count) for j in range(count)]


class Timeline:
    """Collects, per situation, the time intervals where it is compatible (O(changes) memory)."""

    def __init__(self, names: list[str]) -> None:
        self.names = names
        self.intervals: list[list[tuple[float, float]]] = [[] for _ in names]
        self._open: list[float | None] = [None] * len(names)
        self._last: float | None = None
        self.first: float | None = None
        self.estimates: list[tuple[float, float, int]] = []   #: runs of the tracker's estimate
        self._estimate: tuple[float, int] | None = None        #: the open run (start, situation)

    def add(self, times: FloatArray, flags: BoolArray, estimates: np.ndarray | None = None) -> None:
        """Samples in time order: ``times`` (n,) seconds, ``flags`` (n, S), the estimates (n,) if tracked."""
        if estimates is not None:
            for t, e in zip(times.tolist(), np.asarray(estimates).tolist()):
                if self._estimate is None or self._estimate[1] != e:
                    if self._estimate is not None:
                        self.estimates.append((self._estimate[0], t, self._estimate[1]))
                    self._estimate = (t, int(e))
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
        if self._estimate is not None:
            self.estimates.append((self._estimate[0], self._last or self._estimate[0], self._estimate[1]))
            self._estimate = None

    def plot(self, path: str, title: str) -> None:
        """Situations on the y axis, time (s from the first sample) on x, bars where compatible."""
        import matplotlib  # noqa: PLC0415
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt  # noqa: PLC0415

        self.close()
        origin = self.first or 0.0
        span = max((self._last or 0.0) - origin, 1e-9)
        top = -1.5 if self.estimates else -0.7   # the estimate's row, above the compatible bars
        fig, ax = plt.subplots(figsize=(10, 0.35 * (len(self.names) + (1.5 if self.estimates else 0)) + 1.5))
        colours = situation_colours(len(self.names))
        for j, spans in enumerate(self.intervals):
            bars = [(a - origin, max(b - a, span / 2000)) for a, b in spans]
            ax.broken_barh(bars, (j - 0.4, 0.8), color=colours[j])
        for a, b, j in self.estimates:
            ax.broken_barh([(a - origin, max(b - a, span / 2000))], (-1.4, 0.8), color=colours[j])
            if b - a > span / 12:   # room for the name
                ax.text((a + b) / 2 - origin, -1.0, self.names[j], ha='center', va='center', fontsize=8,
                        color='black', clip_on=True)
        ticks = ([-1.0] if self.estimates else []) + list(range(len(self.names)))
        labels = (['estimate'] if self.estimates else []) + self.names
        ax.set_yticks(ticks, labels=labels)
        if self.estimates:
            ax.axhline(-0.5, color='0.5', lw=0.8)
        ax.set_ylim(top, len(self.names) - 0.3)
        ax.invert_yaxis()
        ax.set_xlim(0, span)
        ax.set_xlabel('time from first sample (s, header stamps)')
        ax.set_title(title)
        ax.grid(axis='x', alpha=0.3)
        fig.tight_layout()
        fig.savefig(path, dpi=100)
        plt.close(fig)
