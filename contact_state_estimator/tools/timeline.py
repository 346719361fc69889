"""The replay timeline: run-length intervals of compatibility over time, and their picture.

Rows, top to bottom: the wrench trace (fx, fy and tau against the same time
axis), the tracker's estimate, then one row per situation with a light bar
where it is compatible and a solid bar where it is also minimal, and a last
row for the samples that no situation fits.  Memory is O(changes) for the
bars; the trace keeps at most :data:`TRACE_POINTS` samples, halving its
resolution as it fills.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..geometry.cones import BoolArray, FloatArray

#: Most wrench samples the trace keeps (then every other one is dropped, and so on).
TRACE_POINTS = 20_000
#: Shortest bar, as a share of the time span, so that a one-sample contact stays visible.
MIN_BAR = 1 / 600
EMPTY = '(none compatible)'


def situation_colours(count: int) -> list[tuple[float, float, float, float]]:
    """One distinct colour per situation (tab20 up to 20, then evenly spaced hues)."""
    import matplotlib  # noqa: PLC0415

    cmap = matplotlib.colormaps['tab20' if count <= 20 else 'hsv']
    return [cmap(j / 20 if count <= 20 else j / count) for j in range(count)]


class _Runs:
    """Intervals where each of several flags is on, built from samples in time order."""

    def __init__(self, count: int) -> None:
        self.intervals: list[list[tuple[float, float]]] = [[] for _ in range(count)]
        self._open: list[float | None] = [None] * count
        self._last: float | None = None

    def add(self, times: list[float], flags: np.ndarray) -> None:
        for t, row in zip(times, flags.tolist()):
            for j, on in enumerate(row):
                start = self._open[j]
                if on and start is None:
                    self._open[j] = t
                elif not on and start is not None:
                    self.intervals[j].append((start, self._last if self._last is not None else t))
                    self._open[j] = None
            self._last = t

    def close(self) -> None:
        for j, start in enumerate(self._open):
            if start is not None:
                self.intervals[j].append((start, self._last if self._last is not None else start))
                self._open[j] = None


class Timeline:
    """Collects a replay's results for its picture."""

    def __init__(self, names: list[str]) -> None:
        self.names = names
        self._compatible = _Runs(len(names) + 1)   # the last row: nothing compatible
        self._minimal = _Runs(len(names))
        self.first: float | None = None
        self.last: float | None = None
        self.estimates: list[tuple[float, float, int]] = []   #: runs of the tracker's estimate
        self._estimate: tuple[float, int] | None = None        #: the open run (start, situation)
        self._trace_t: list[float] = []
        self._trace_w: list[tuple[float, float, float]] = []
        self._stride, self._skip = 1, 0

    @property
    def intervals(self) -> list[list[tuple[float, float]]]:
        """Per situation, the intervals where it is compatible."""
        return self._compatible.intervals[:-1]

    @property
    def empty_intervals(self) -> list[tuple[float, float]]:
        """The intervals where no situation is compatible."""
        return self._compatible.intervals[-1]

    @property
    def minimal_intervals(self) -> list[list[tuple[float, float]]]:
        """Per situation, the intervals where it is minimal."""
        return self._minimal.intervals

    def add(self, times: FloatArray, flags: BoolArray, estimates: np.ndarray | None = None,
            minimal: BoolArray | None = None, wrenches: FloatArray | None = None) -> None:
        """Classified samples in time order: ``times`` (n,) s, ``flags`` (n, S).

        Optionally the estimates (n,), the minimal flags (n, S) and the
        task-frame wrenches (n, 3).
        """
        if not len(times):
            return
        stamps = [float(t) for t in times]
        if self.first is None:
            self.first = stamps[0]
        self.last = stamps[-1]
        flags = np.asarray(flags, dtype=bool)
        self._compatible.add(stamps, np.column_stack([flags, ~flags.any(axis=1)]))
        if minimal is not None:
            self._minimal.add(stamps, np.asarray(minimal, dtype=bool))
        if estimates is not None:
            for t, e in zip(stamps, np.asarray(estimates).tolist()):
                if self._estimate is None or self._estimate[1] != e:
                    if self._estimate is not None:
                        self.estimates.append((self._estimate[0], t, self._estimate[1]))
                    self._estimate = (t, int(e))
        if wrenches is not None:
            self._add_trace(stamps, np.asarray(wrenches, dtype=np.float64))

    def _add_trace(self, stamps: list[float], wrenches: FloatArray) -> None:
        for t, w in zip(stamps, wrenches.tolist()):
            self._skip += 1
            if self._skip < self._stride:
                continue
            self._skip = 0
            self._trace_t.append(t)
            self._trace_w.append((w[0], w[1], w[2]))
            if len(self._trace_t) >= TRACE_POINTS:   # full: keep every other sample from now on
                self._trace_t, self._trace_w = self._trace_t[::2], self._trace_w[::2]
                self._stride *= 2

    def close(self) -> None:
        """End the intervals still open at the last sample."""
        self._compatible.close()
        self._minimal.close()
        if self._estimate is not None:
            self.estimates.append((self._estimate[0], self.last or self._estimate[0], self._estimate[1]))
            self._estimate = None

    def figure(self, title: str) -> Any:
        """The picture as a matplotlib Figure (the caller closes it)."""
        import matplotlib  # noqa: PLC0415
        matplotlib.use('Agg')
        from matplotlib.patches import Patch  # noqa: PLC0415
        import matplotlib.pyplot as plt  # noqa: PLC0415

        self.close()
        origin = self.first or 0.0
        span = max((self.last or 0.0) - origin, 1e-9)
        least = span * MIN_BAR
        rows = ['estimate'] * bool(self.estimates) + self.names + [EMPTY]
        trace = bool(self._trace_t)
        fig = plt.figure(figsize=(11, 0.34 * len(rows) + (2.4 if trace else 0) + 1.2))
        heights = ([2.2] if trace else []) + [0.34 * len(rows) + 0.3]
        grid = fig.add_gridspec(len(heights), 1, height_ratios=heights, hspace=0.08)
        top = fig.add_subplot(grid[0]) if trace else None
        bars = fig.add_subplot(grid[-1], sharex=top)
        if top is not None:
            t = np.array(self._trace_t) - origin
            w = np.array(self._trace_w)
            top.plot(t, w[:, 0], lw=0.8, color='C0', label='fx (N)')
            top.plot(t, w[:, 1], lw=0.8, color='C1', label='fy (N)')
            top.set_ylabel('force (N)', fontsize=8)
            torque = top.twinx()
            torque.plot(t, w[:, 2], lw=0.8, color='C2', label='tau (N*m)')
            torque.set_ylabel('torque (N*m)', fontsize=8, color='C2')
            handles = top.get_legend_handles_labels()[0] + torque.get_legend_handles_labels()[0]
            top.legend(handles=handles, fontsize=7, loc='upper left', ncol=3)
            top.tick_params(labelbottom=False, labelsize=7)
            torque.tick_params(labelsize=7)
            top.grid(alpha=0.3)
            top.set_title(title, fontsize=10)
        else:
            bars.set_title(title, fontsize=10)
        colours = situation_colours(len(self.names))
        offset = 1 if self.estimates else 0
        for a, b, j in self.estimates:   # (j < 0: no estimate, nothing compatible: black, as the bottom row)
            bars.broken_barh([(a - origin, max(b - a, least))], (-0.4, 0.8), color=colours[j] if j >= 0 else 'k')
            if b - a > span / 12:   # room for the name
                bars.text((a + b) / 2 - origin, 0, self.names[j] if j >= 0 else 'none compatible', ha='center',
                          va='center', fontsize=7, clip_on=True, color='k' if j >= 0 else 'w')
        for j, spans in enumerate(self.intervals):
            y = j + offset
            bars.broken_barh([(a - origin, max(b - a, least)) for a, b in spans], (y - 0.4, 0.8),
                             color=colours[j], alpha=0.35)
            bars.broken_barh([(a - origin, max(b - a, least)) for a, b in self.minimal_intervals[j]],
                             (y - 0.4, 0.8), color=colours[j])
        y_empty = len(self.names) + offset
        bars.broken_barh([(a - origin, max(b - a, least)) for a, b in self.empty_intervals], (y_empty - 0.4, 0.8),
                         color='k')
        bars.set_yticks(np.arange(len(rows)), labels=rows, fontsize=8)
        if self.estimates:
            bars.axhline(0.5, color='0.5', lw=0.8)
        bars.axhline(y_empty - 0.5, color='0.5', lw=0.8)
        bars.set_ylim(-0.7, len(rows) - 0.3)
        bars.invert_yaxis()
        bars.set_xlim(0, span)
        bars.set_xlabel('time from first sample (s, header stamps)', fontsize=8)
        bars.tick_params(labelsize=7)
        bars.grid(axis='x', alpha=0.3)
        bars.legend(handles=[Patch(color='0.4', alpha=0.35, label='compatible'),
                             Patch(color='0.4', label='compatible and minimal'),
                             Patch(color='k', label='no situation compatible')],
                    fontsize=7, loc='lower right', ncol=3, bbox_to_anchor=(1.0, 1.0), frameon=False)
        fig.subplots_adjust(left=0.2, right=0.92, top=0.95, bottom=0.08)
        return fig

    def plot(self, path: str, title: str) -> None:
        """Write the picture to ``path``."""
        import matplotlib.pyplot as plt  # noqa: PLC0415

        fig = self.figure(title)
        fig.savefig(path, dpi=100)
        plt.close(fig)
