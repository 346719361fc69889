"""The sensor's resolution box U and the features of its dual image U'.

``U = [g - e, g + e]`` for a measured wrench ``g`` and half-widths ``e``.
Its 8 vertices map to the dual points V'_q, its 12 edges to the dual
segments e'_q and its 6 faces to the dual polygons P'_q of the paper
(section 5.2).  All functions are vectorised over a leading sample axis.
"""

from __future__ import annotations

import numpy as np

from .cones import BoolArray, FloatArray

#: Sign pattern of the 8 vertices, as offsets ``sign * e`` from the centre.
VERTEX_SIGNS = np.array(
    [[sx, sy, st] for sx in (-1, 1) for sy in (-1, 1) for st in (-1, 1)], dtype=np.float64
)
#: The 12 edges, as pairs of vertex indices differing in one sign.
EDGES = np.array(
    [(a, b) for a in range(8) for b in range(a + 1, 8)
     if np.count_nonzero(VERTEX_SIGNS[a] != VERTEX_SIGNS[b]) == 1],
    dtype=np.intp,
)


def vertices(centres: FloatArray, eps: FloatArray) -> FloatArray:
    """Box vertices, shape ``(N, 8, 3)``."""
    return np.asarray(centres[:, None, :] + VERTEX_SIGNS[None, :, :] * eps)


def contains_origin(centres: FloatArray, eps: FloatArray) -> BoolArray:
    """Whether each box contains the zero wrench (then U' is the whole plane)."""
    return np.asarray(np.all(np.abs(centres) <= eps, axis=-1))


def rays_hit(rays: FloatArray, centres: FloatArray, eps: FloatArray, any_ray: bool = True) -> BoolArray:
    """Whether the rays ``t * r`` (t >= 0) of ``rays`` ``(R, 3)`` meet each box.

    Slab method; returns shape ``(N,)`` (some ray) or, with ``any_ray=False``,
    ``(N, R)`` (each ray).  In the dual plane: some dual point
    of the domain lies in a face polygon P'_q (conditions (10) and (13)).
    """
    lo = (centres - eps)[:, None, :]
    hi = (centres + eps)[:, None, :]
    r = rays[None, :, :]
    with np.errstate(divide='ignore', invalid='ignore'):
        t1 = lo / r
        t2 = hi / r
    zero = r == 0
    inside = (lo <= 0) & (hi >= 0)
    t_min = np.where(zero, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
    t_max = np.where(zero, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
    enter = np.maximum(t_min.max(axis=-1), 0.0)
    leave = t_max.min(axis=-1)
    hits = enter <= leave
    return np.asarray(hits.any(axis=-1) if any_ray else hits)
