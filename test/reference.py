"""An independent reference for compatibility, by linear programming.

It shares nothing with the dual-plane code but the model itself:

- a force of contact i is ``f_i`` in its cone, written as three linear
  inequalities (between the two bounding directions, and on the side of
  the nominal normal);
- its torque is ``r x f_i`` for some ``r`` in the region.  For a fixed ``f``
  that is any value between ``min_k p_k x f`` and ``max_k p_k x f``, so the
  contact's set is the union over ordered vertex pairs ``(k, l)`` of the
  convex sets ``p_k x f <= tau_i <= p_l x f`` (no splitting of the cone);
- a situation's wrench is ``sum_i (f_i, tau_i)``.

For each choice of one vertex pair per contact, one LP finds the smallest
scale ``s`` such that the box ``[g - s e, g + s e]`` meets that convex set.
The minimum over choices is the situation's scale: compatible iff ``s <= 1``,
and ``|s - 1|`` says how close the cell is to a boundary.
"""

from __future__ import annotations

from itertools import permutations, product
import math
from typing import Sequence

import highspy
import numpy as np

from contact_state_estimator import BasicContact


def _pairs(contact: BasicContact) -> list[tuple[int, int]]:
    m = len(contact.region)
    return [(0, 0)] if m == 1 else list(permutations(range(m), 2))


def _scale_for_choice(
    contacts: Sequence[BasicContact], choice: Sequence[tuple[int, int]],
    g: np.ndarray, e: np.ndarray,
) -> float:
    n = len(contacts)
    nvar = 3 * n + 1
    rows: list[np.ndarray] = []
    rhs: list[float] = []

    def add(coeffs: dict[int, float], bound: float) -> None:
        row = np.zeros(nvar)
        for index, value in coeffs.items():
            row[index] += value
        rows.append(row)
        rhs.append(bound)

    for i, (contact, (k, m)) in enumerate(zip(contacts, choice)):
        fx, fy, tau = 3 * i, 3 * i + 1, 3 * i + 2
        lo, hi = contact.direction_range
        ul = (math.cos(lo), math.sin(lo))
        uu = (math.cos(hi), math.sin(hi))
        um = (math.cos(contact.normal), math.sin(contact.normal))
        add({fx: ul[1], fy: -ul[0]}, 0.0)          # ul x f >= 0
        add({fx: -uu[1], fy: uu[0]}, 0.0)          # f x uu >= 0
        add({fx: -um[0], fy: -um[1]}, 0.0)         # f . um >= 0
        pk, pm = contact.region[k], contact.region[m]
        add({fx: -pk[1], fy: pk[0], tau: -1.0}, 0.0)   # pk x f <= tau
        add({fx: pm[1], fy: -pm[0], tau: 1.0}, 0.0)    # tau <= pm x f
    s = 3 * n
    for axis in range(3):
        add({**{3 * i + axis: 1.0 for i in range(n)}, s: -e[axis]}, float(g[axis]))
        add({**{3 * i + axis: -1.0 for i in range(n)}, s: -e[axis]}, float(-g[axis]))
    cost = np.zeros(nvar)
    cost[s] = 1.0
    return _minimum(cost, np.array(rows), np.array(rhs))


#: One HiGHS solver, reused (HiGHS itself, as scipy's linprog(method='highs') calls it, without scipy's
#: per-call option checks and conversions: those took three quarters of each call).
_HIGHS = highspy.Highs()
_HIGHS.setOptionValue('output_flag', False)


def _minimum(cost: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """min cost . x subject to a x <= b, x free but its last entry >= 0: that entry at the optimum (inf: none)."""
    rows, cols = a.shape
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = cols, rows
    lp.col_cost_ = cost
    lp.col_lower_ = np.r_[np.full(cols - 1, -highspy.kHighsInf), 0.0]
    lp.col_upper_ = np.full(cols, highspy.kHighsInf)
    lp.row_lower_ = np.full(rows, -highspy.kHighsInf)
    lp.row_upper_ = b
    nonzero = a != 0
    lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise
    lp.a_matrix_.start_ = np.r_[0, np.cumsum(nonzero.sum(axis=1))].astype(np.int32)
    lp.a_matrix_.index_ = np.nonzero(nonzero)[1].astype(np.int32)
    lp.a_matrix_.value_ = a[nonzero]
    _HIGHS.passModel(lp)
    _HIGHS.run()
    if _HIGHS.getModelStatus() != highspy.HighsModelStatus.kOptimal:
        return math.inf
    return float(_HIGHS.getSolution().col_value[cols - 1])


def box_scale(
    contacts: Sequence[BasicContact], wrench: Sequence[float], eps: Sequence[float],
    stop_below: float = -math.inf,
) -> float:
    """Smallest ``s`` such that ``[g - s e, g + s e]`` meets the situation's set.

    ``stop_below``: return as soon as a choice gives a scale below it.
    """
    g = np.asarray(wrench, dtype=float)
    e = np.asarray(eps, dtype=float)
    if not contacts:
        return float(np.max(np.abs(g) / e))
    best = math.inf
    for choice in product(*(_pairs(c) for c in contacts)):
        best = min(best, _scale_for_choice(contacts, choice, g, e))
        if best < stop_below:
            break
    return best


def reference_compatible(
    contacts: Sequence[BasicContact], wrench: Sequence[float], eps: Sequence[float],
    tol: float = 1e-4,
) -> bool | None:
    """True/False, or None when the cell is within ``tol`` of a boundary."""
    scale = box_scale(contacts, wrench, eps, stop_below=1.0 - tol)
    if scale < 1.0 - tol:
        return True
    if scale > 1.0 + tol:
        return False
    return None
