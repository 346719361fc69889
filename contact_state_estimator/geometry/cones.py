"""Closed convex polyhedral cones in wrench space ``[fx, fy, tau]``.

A ray of wrench space is a point of the paper's dual plane together with the
sign of its torque (the oriented projective plane: two sheets, tau > 0 and
tau < 0, glued along the line at infinity tau = 0).  A convex region of the
dual plane, bounded or not, on one sheet or on both, is therefore a convex
cone here, and every dual-plane test becomes a sign test on dot products.
No point at infinity needs special handling.

A cone is given by generators and carries an exact H-representation:
``w`` is in the cone iff ``normals @ w >= 0``.  Degenerate cones (a ray, a
planar wedge, a line, a half-plane) and cones containing lines are handled.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Relative tolerance used only off-line, to decide which candidate
#: half-spaces support the cone.  On-line tests use exact comparisons.
SUPPORT_TOL = 1e-10
_RANK_TOL = 1e-9

_AXES = np.eye(3)


def _unit_rows(vectors: FloatArray) -> FloatArray:
    norms = np.linalg.norm(vectors, axis=1)
    keep = norms > _RANK_TOL
    return np.asarray(vectors[keep] / norms[keep, None], dtype=np.float64)


def _unique_rows(vectors: FloatArray) -> FloatArray:
    if len(vectors) == 0:
        return vectors.reshape(0, 3)
    first: dict[tuple[float, ...], int] = {}   # each rounded row's first index (-0.0 and 0.0 are one key)
    for k, key in enumerate(map(tuple, np.round(vectors, 9).tolist())):
        first.setdefault(key, k)
    return np.asarray(vectors[sorted(first.values())], dtype=np.float64)


@lru_cache(maxsize=64)
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.triu_indices(n, 1)``, kept per ``n`` (read-only): 11 us a call, two calls a cone, 64 cones a task."""
    i, j = np.triu_indices(n, 1)
    i.flags.writeable = j.flags.writeable = False
    return i, j


def _pair_crosses(rows: FloatArray) -> FloatArray:
    """``a x b`` for every pair of rows ``a`` before ``b``, in ``combinations`` order.

    The products and differences that ``np.cross`` takes, for all pairs at once
    (the same floats); ``np.cross`` on one pair costs ~25 us of axis handling.
    """
    i, j = _pairs(len(rows))
    a, b = rows[i], rows[j]
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1).reshape(-1, 3)


def _supporting(candidates: FloatArray, generators: FloatArray) -> FloatArray:
    """Unit candidates ``n`` with ``n . g >= 0`` for every generator."""
    both = _unit_rows(np.vstack([candidates, -candidates]))
    if len(both) == 0:
        return both.reshape(0, 3)
    ok = np.all(both @ generators.T >= -SUPPORT_TOL, axis=1)
    return _unique_rows(both[ok])


def _halfspaces(generators: FloatArray) -> FloatArray:
    """Exact H-representation of ``cone(generators)`` (unit generators)."""
    rank = int(np.linalg.matrix_rank(generators, tol=_RANK_TOL))
    if rank == 3:
        # Every facet of a finitely generated 3-D cone contains two
        # independent generators, so its normal is one of these.
        return _supporting(_pair_crosses(generators), generators)
    if rank == 2:
        # Planar cone: the plane (two opposite normals) and its in-plane edges.
        pairs = _pair_crosses(generators)
        plane = pairs[int(np.argmax(np.linalg.norm(pairs, axis=1) > _RANK_TOL))]
        edges = np.cross(plane, generators)
        return _supporting(np.vstack([[plane], edges]), generators)
    # Rank 1: a ray (or a line when opposite generators are present).
    direction = generators[0]
    perpendicular = np.cross(_AXES, direction)
    return _supporting(np.vstack([perpendicular, [direction]]), generators)


@dataclass(frozen=True, eq=False)
class ConvexCone:
    """``cone(generators)``: all non-negative combinations of the rows."""

    generators: FloatArray
    normals: FloatArray
    rays: FloatArray

    @classmethod
    def from_generators(cls, generators: FloatArray) -> ConvexCone:
        """Build the cone of ``generators`` (rows) with its H-representation."""
        gens = _unique_rows(_unit_rows(np.asarray(generators, dtype=np.float64)))
        if len(gens) == 0:
            raise ValueError('a cone needs at least one non-zero generator')
        normals = _halfspaces(gens)
        # One-dimensional faces: extreme rays are generators; a line of
        # lineality that is not a generator is an intersection of two facets.
        candidates = _unit_rows(np.vstack([gens, _pair_crosses(normals)]))
        candidates = np.vstack([candidates, -candidates[len(gens):]])
        inside = np.all(candidates @ normals.T >= -SUPPORT_TOL, axis=1) if len(normals) else \
            np.ones(len(candidates), dtype=bool)
        rays = _unique_rows(np.vstack([gens, candidates[inside]]))
        return cls(gens, normals, rays)

    def mapped(self, matrix: FloatArray) -> ConvexCone:
        """The cone ``matrix @ Q`` for an invertible ``matrix`` (exact, no re-derivation)."""
        normals = self.normals @ np.linalg.inv(matrix)   # n' . (M w) = n . w
        return ConvexCone(_unit_rows(self.generators @ matrix.T), _unit_rows(normals),
                          _unit_rows(self.rays @ matrix.T))

    @property
    def is_everything(self) -> bool:
        """True when the cone is the whole wrench space."""
        return len(self.normals) == 0

    def contains(self, points: FloatArray) -> BoolArray:
        """Membership of each row of ``points`` (shape ``(..., 3)``)."""
        if self.is_everything:
            return np.ones(points.shape[:-1], dtype=bool)
        return np.asarray(np.all(points @ self.normals.T >= 0.0, axis=-1))

    def meets_segments(self, start: FloatArray, end: FloatArray) -> BoolArray:
        """Whether each segment ``[start, end]`` (shape ``(..., 3)``) meets the cone.

        Exact clipping of the segment's parameter interval by every
        half-space (Cyrus-Beck).
        """
        if self.is_everything:
            return np.ones(start.shape[:-1], dtype=bool)
        num = start @ self.normals.T
        den = (end - start) @ self.normals.T
        with np.errstate(divide='ignore', invalid='ignore'):
            t = -num / den
        lower = np.where(den > 0, t, -np.inf).max(axis=-1)
        upper = np.where(den < 0, t, np.inf).min(axis=-1)
        parallel_ok = np.all((den != 0) | (num >= 0), axis=-1)
        return np.asarray(parallel_ok & (np.maximum(lower, 0.0) <= np.minimum(upper, 1.0)))


def cone_sum(cones: list[ConvexCone]) -> ConvexCone:
    """Minkowski sum of convex cones: the cone of all their generators."""
    return ConvexCone.from_generators(np.vstack([c.generators for c in cones]))
