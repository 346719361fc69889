"""Which classified samples become published results, and for how many inputs each stands.

- ``every_sample``: every classified sample, ``samples = 1``.
- ``on_change``: a result stands for a run of consecutive classified inputs
  with the same compatible set (and, with tracking, the same estimate and
  fused set), and carries the latest input of the run
  (its header, wrench, minimal set).  When the set changes, the pending run
  of the old set is closed first (if it has unpublished inputs), then the
  first input of the new set is published at once, so a change is never
  delayed.  While the set stays the same a result goes out at least every
  ``max_period`` seconds.  The ``samples`` of all results add up to the
  number of classified inputs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..geometry.cones import BoolArray
from .parameters import EVERY_SAMPLE, ON_CHANGE


@dataclass(frozen=True)
class Emission:
    """Publish row ``row`` of the batch (or the held row of an earlier one), standing for ``samples``."""

    row: int        #: index in the batch, or -1 for the held row of an earlier batch
    samples: int


class OutputPolicy:
    """Decides the emissions for each batch; keeps the pending run between batches."""

    def __init__(self, mode: str, max_period: float) -> None:
        if mode not in (EVERY_SAMPLE, ON_CHANGE):
            raise ValueError(f'output mode must be {EVERY_SAMPLE} or {ON_CHANGE}, got {mode!r}')
        self.mode = mode
        self.max_period = max_period
        self._key: bytes | None = None     #: compatible set of the current run
        self._pending = 0                  #: inputs of the run not yet published
        self._last = -np.inf               #: time of the last emission

    def step(self, key: bytes, now: float) -> list[Emission]:
        """One classified input with compatible set ``key``: its emissions (row 0: it; -1: the held one)."""
        if self.mode == EVERY_SAMPLE:
            return [Emission(0, 1)]
        if key != self._key:
            out = [Emission(-1, self._pending)] if self._pending else []   # close the old run
            out.append(Emission(0, 1))
            self._key, self._pending, self._last = key, 0, now
            return out
        self._pending += 1
        if now - self._last >= self.max_period:
            count, self._pending, self._last = self._pending, 0, now
            return [Emission(0, count)]
        return []

    def choose(self, ok: BoolArray, compatible: BoolArray, now: float,
               extra: Sequence[bytes] | None = None) -> tuple[list[Emission], int]:
        """Emissions for the classified rows (``ok``) of one batch, in order.

        ``extra``: per row, more of what makes a run (the tracker's estimate and fused set): a
        run then ends when the compatible set or this changes.

        Also returns the row the caller must hold (the run's latest
        unpublished input, published later as row -1), or -1 to keep the
        one it holds.
        """
        rows = np.flatnonzero(ok)
        if self.mode == EVERY_SAMPLE:
            return [Emission(int(i), 1) for i in rows], -1
        out: list[Emission] = []
        last_row = -1   # the latest unpublished row of this batch, if the run has one here
        for i in rows:
            key = compatible[i].tobytes() if extra is None else compatible[i].tobytes() + extra[int(i)]
            for emission in self.step(key, now):
                out.append(Emission(int(i), emission.samples) if emission.row == 0 else
                           Emission(last_row, emission.samples))
            last_row = int(i) if self._pending else -1
        return out, last_row

    def close(self) -> Emission | None:
        """End the run now (a new configuration takes over): its held row and count, if any is pending."""
        if self._pending:
            emission = Emission(-1, self._pending)
            self._pending = 0
            return emission
        return None

    def flush(self, now: float) -> Emission | None:
        """While no input arrives: the held row once ``max_period`` has passed, if any is pending."""
        if self.mode == ON_CHANGE and self._pending and now - self._last >= self.max_period:
            emission = Emission(-1, self._pending)
            self._pending, self._last = 0, now
            return emission
        return None

    @property
    def pending(self) -> int:
        """Inputs of the current run not yet published."""
        return self._pending

    def state(self) -> tuple[bytes | None, int, float]:
        """The current run: its key (None before the first input), its unpublished inputs, the last emission's time."""
        return self._key, self._pending, self._last

    def restore(self, key: bytes | None, pending: int, last: float) -> None:
        """Continue the run that :meth:`state` gave (the compiled input loop ran it meanwhile)."""
        self._key, self._pending, self._last = key, pending, last

    def reset(self) -> None:
        """Forget the current run (a new configuration starts a new one)."""
        self._key, self._pending, self._last = None, 0, -np.inf
