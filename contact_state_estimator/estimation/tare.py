"""Taring: the mean of the next N raw readings becomes the sensor's bias.

A :class:`TareCollector` is fed raw readings (sensor frame, before any bias)
as they arrive.  It refuses the result, with the reason, when a sample is
not finite or when the readings spread further from their mean than the
resolution box allows on the plane's components (something touched the part
while taring, or epsilon is too small for the sensor's noise).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..geometry.cones import FloatArray
from .sensor import PLANES


class TareError(ValueError):
    """Why a tare was refused."""


@dataclass(frozen=True)
class TareResult:
    """A new bias, and what the readings looked like."""

    force: tuple[float, float, float]
    torque: tuple[float, float, float]
    samples: int
    spread: tuple[float, float, float]   #: largest |reading - mean| on (fx, fy, tau) of the plane

    def describe(self) -> str:
        """One line for the service's answer."""
        f = ', '.join(f'{v:.6g}' for v in self.force)
        t = ', '.join(f'{v:.6g}' for v in self.torque)
        s = ', '.join(f'{v:.3g}' for v in self.spread)
        return (f'bias.force [{f}] N, bias.torque [{t}] N*m from {self.samples} samples '
                f'(spread fx, fy, tau: {s})')


class TareCollector:
    """Averages ``count`` readings; checks them against epsilon on the plane ``plane``."""

    def __init__(self, count: int, eps: tuple[float, float, float], plane: str) -> None:
        if count < 1:
            raise TareError(f'tare needs at least 1 sample, got {count}')
        self.count = count
        self.eps = np.asarray(eps, dtype=np.float64)
        a, b, n = PLANES[plane]
        self._axes = (a, b, 3 + n)
        self._rows: list[FloatArray] = []
        self._taken = 0
        self.error = ''

    @property
    def done(self) -> bool:
        """True once enough samples arrived, or one made the tare fail."""
        return bool(self.error) or self._taken >= self.count

    def add(self, force: ArrayLike, torque: ArrayLike) -> None:
        """Raw readings ``(N, 3)`` each, in arrival order; the surplus is ignored."""
        if self.done:
            return
        rows = np.hstack([np.asarray(force, dtype=np.float64).reshape(-1, 3),
                          np.asarray(torque, dtype=np.float64).reshape(-1, 3)])[:self.count - self._taken]
        if not np.isfinite(rows).all():
            self.error = 'a sample with NaN or inf components arrived while taring'
            return
        self._rows.append(rows)
        self._taken += len(rows)

    def result(self) -> TareResult:
        """The new bias, or TareError with the reason."""
        if self.error:
            raise TareError(self.error)
        if self._taken < self.count:
            raise TareError(f'only {self._taken} of {self.count} samples arrived')
        rows = np.vstack(self._rows)
        mean = rows.mean(axis=0)
        planar = rows[:, self._axes]
        spread = np.abs(planar - planar.mean(axis=0)).max(axis=0)
        names = ('fx', 'fy', 'tau')
        for name, value, limit in zip(names, spread, self.eps):
            if value > limit:
                raise TareError(
                    f'readings spread by {value:.4g} on {name}, more than epsilon.{name} = {limit:.4g}: '
                    'something touched the part while taring (or epsilon is smaller than the noise)')
        force = (float(mean[0]), float(mean[1]), float(mean[2]))
        torque = (float(mean[3]), float(mean[4]), float(mean[5]))
        return TareResult(force, torque, self._taken, (float(spread[0]), float(spread[1]), float(spread[2])))
