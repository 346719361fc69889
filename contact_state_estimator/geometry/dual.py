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


def clip_square(halfplanes: FloatArray, radius: float) -> FloatArray:
    """The part of the square ``|x|, |y| <= radius`` where ``a x + b y + c >= 0`` for each row.

    Sutherland-Hodgman clipping; returns the polygon's vertices ``(k, 2)``
    (empty when nothing is left).
    """
    poly = np.array([[-radius, -radius], [radius, -radius], [radius, radius], [-radius, radius]])
    for a, b, c in halfplanes:
        if len(poly) == 0:
            break
        values = poly @ np.array([a, b]) + c
        out: list[FloatArray] = []
        for i in range(len(poly)):
            j = (i + 1) % len(poly)
            if values[i] >= 0:
                out.append(poly[i])
            if (values[i] >= 0) != (values[j] >= 0):
                t = values[i] / (values[i] - values[j])
                out.append(poly[i] + t * (poly[j] - poly[i]))
        poly = np.array(out).reshape(-1, 2)
    return poly


def sheet_polygon(normals: FloatArray, sheet: int, radius: float) -> FloatArray:
    """The dual region of the cone ``normals @ w >= 0`` on one sheet, clipped to a square.

    On sheet ``s`` the point ``(x, y)`` is the direction ``(y, -x, s)``, so
    ``n . w >= 0`` is the half-plane ``-n1 x + n0 y + n2 s >= 0``.
    """
    normals = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    halfplanes = np.c_[-normals[:, 1], normals[:, 0], normals[:, 2] * sheet]
    return clip_square(halfplanes, radius)


def sheet_points(directions: FloatArray, sheet: int) -> FloatArray:
    """Dual points of the rows of ``directions`` that lie on ``sheet`` (tau with its sign)."""
    directions = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    on = directions[:, 2] * sheet > 0
    d = directions[on]
    return np.c_[-d[:, 1], d[:, 0]] / np.abs(d[:, 2:3]) if len(d) else np.zeros((0, 2))
