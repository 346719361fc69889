"""The paper's dual-plane coordinates of wrench directions.

A force with line of action ``a x + b y + c = 0`` has the dual point
``(a/c, b/c)``: it lies on the normal from O to the line, at distance ``1/d``
(``d`` the distance from O to the line).  For a wrench ``(fx, fy, tau)`` the
line is ``-fy x + fx y - tau = 0``, so the dual point is
``(-fy, fx) / |tau|`` on the sheet ``sign(tau)``.  The classifier itself
works with the rays ``(fx, fy, tau)`` (see :mod:`.cones`); these functions
are for pictures and for explaining results.
"""

from __future__ import annotations

import math

import numpy as np

from .cones import FloatArray


def dual_point(wrench: FloatArray) -> tuple[float, float, int]:
    """``(x, y, sheet)`` of a wrench direction; sheet is +1, -1, or 0 at infinity.

    At infinity (tau = 0) ``(x, y)`` is the unit direction in which the point lies.
    """
    fx, fy, tau = (float(v) for v in wrench)
    if tau == 0.0:
        norm = math.hypot(fx, fy)
        if norm == 0.0:
            raise ValueError('the zero wrench has no direction')
        return -fy / norm, fx / norm, 0
    return -fy / abs(tau), fx / abs(tau), 1 if tau > 0 else -1


def wrench_direction(x: FloatArray, y: FloatArray, sheet: int) -> FloatArray:
    """The wrench direction ``(fx, fy, tau)`` of dual points ``(x, y)`` on ``sheet``."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    return np.stack([y, -x, np.full_like(x, float(sheet))], axis=-1)
