"""Vectorised evaluation of the test function for all domains at once.

The half-spaces of every convex piece of every domain are stacked into one
matrix ``N``.  A box corner is ``g + s * e`` for a sign pattern ``s``, so
``corner @ N.T = g @ N.T + (s * e) @ N.T``: one product per sample plus a
constant matrix that depends only on epsilon (cached).  Then:

- condition (8) is a segment-wise AND over each piece's columns;
- condition (9) clips each box edge by each half-space.  Along an edge the
  value changes by a constant (12, H) amount, so the direction of every
  clipping bound is known in advance;
- condition (16) reads corner 0.

Condition (10) uses the stacked rays.  The recursion of section 5.1,
``C_S = test_S or any(C_s for s in children)``, has as its fixpoint "some
domain reachable from S through children passes its test".  That
reachability is resolved off-line into a boolean matrix, so each domain is
tested once per sample and every situation reuses the answer through one
matrix product.  This is the eager form of the memoised recursion; the lazy
form is :func:`.classifier.classify_one`.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from ..geometry.box import EDGES, VERTEX_SIGNS, contains_origin, rays_hit
from ..geometry.cones import BoolArray, FloatArray
from ..geometry.domains import Domain, Key, closure

IntArray = NDArray[np.intp]

#: Upper bound on the elements of one temporary array, to cap memory.
_CHUNK_ELEMENTS = 1 << 22


def _group_starts(owner: list[int]) -> tuple[IntArray, IntArray]:
    """For items sorted by owner: the owners that have items, and where each starts."""
    owners, starts = np.unique(np.asarray(owner, dtype=np.intp), return_index=True)
    return owners.astype(np.intp), starts.astype(np.intp)


class Kernel:
    """Precomputed, stacked geometry of a task's domains."""

    def __init__(self, domains: Mapping[Key, Domain], targets: Sequence[Key]) -> None:
        self.order = sorted(domains, key=lambda k: (len(k), sorted(k)))
        self.sizes = np.array([len(k) for k in self.order], dtype=np.intp)
        # reach[d, j]: domain d is target j or one of its (transitive) children.
        position = {key: i for i, key in enumerate(self.order)}
        self.reach = np.zeros((len(self.order), len(targets)), dtype=np.float32)
        for j, target in enumerate(targets):
            self.reach[[position[k] for k in closure(domains, target)], j] = 1.0

        normals: list[FloatArray] = []
        starts: list[int] = []
        piece_owner: list[int] = []
        column = 0
        for i, key in enumerate(self.order):
            for piece in domains[key].pieces:
                rows = piece.normals if len(piece.normals) else np.zeros((1, 3))  # everything
                starts.append(column)
                normals.append(rows)
                piece_owner.append(i)
                column += len(rows)
        self.normals = np.vstack(normals) if normals else np.zeros((0, 3))
        self.piece_starts = np.array(starts, dtype=np.intp)
        self.piece_owner = np.array(piece_owner, dtype=np.intp)
        self.piece_size = self.sizes[self.piece_owner] if piece_owner else np.zeros(0, dtype=np.intp)
        # Pieces of pair and single domains come first (sorted by size).
        self.n_small = int(np.count_nonzero(self.piece_size <= 2))
        self.small_columns = int(self.piece_starts[self.n_small]) if self.n_small < len(starts) \
            else len(self.normals)
        self.owners, self.owner_starts = _group_starts(piece_owner)

        rays: list[FloatArray] = []
        ray_owner: list[int] = []
        for i, key in enumerate(self.order):
            rays.append(domains[key].face_rays)
            ray_owner += [i] * len(domains[key].face_rays)
        self.rays = np.vstack(rays) if rays else np.zeros((0, 3))
        self.ray_groups, self.ray_starts = _group_starts(ray_owner)
        self.empty = [i for i, key in enumerate(self.order) if not key]
        self._cached_eps: tuple[float, ...] | None = None
        self._constants: tuple[FloatArray, ...] = ()

    def _edge_constants(self, eps: FloatArray) -> tuple[FloatArray, ...]:
        """Per-epsilon constants: corner offsets and the edges' clipping terms."""
        key = tuple(float(v) for v in eps)
        if key != self._cached_eps:
            corner = (VERTEX_SIGNS * eps) @ self.normals.T            # (8, H)
            small = corner[:, :self.small_columns]
            start = small[EDGES[:, 0]]                                 # (12, Hs)
            delta = small[EDGES[:, 1]] - start
            moving = delta != 0
            inv = np.where(moving, -1.0 / np.where(moving, delta, 1.0), 0.0)
            low = np.where(delta > 0, 0.0, -np.inf)                    # bounds t from below
            high = np.where(delta < 0, 0.0, np.inf)                    # bounds t from above
            fixed = (~moving).astype(np.float64)
            self._constants = (corner, start, inv, start * inv + low, start * inv + high, fixed)
            self._cached_eps = key
        return self._constants

    def chunk_size(self) -> int:
        """Samples per chunk so that temporaries stay below ``_CHUNK_ELEMENTS``."""
        width = 12 * max(self.small_columns, 1) + 3 * max(len(self.rays), 1)
        return max(1, _CHUNK_ELEMENTS // width)

    def _piece_tests(self, centres: FloatArray, eps: FloatArray) -> BoolArray:
        """Condition (7) per convex piece, shape ``(N, pieces)``."""
        n = len(centres)
        out = np.zeros((n, len(self.piece_starts)), dtype=bool)
        if not len(self.piece_starts):
            return out
        corner, start, inv, low, high, fixed = self._edge_constants(eps)
        base = centres @ self.normals.T                             # (N, H)
        small, k = self.small_columns, self.n_small
        if k:
            starts = self.piece_starts[:k]
            inside = (base[:, None, :small] + corner[:, :small]) >= 0.0
            hit = np.logical_and.reduceat(inside, starts, axis=2).any(axis=1)    # (8)
            b = base[:, None, :small]
            t = b * inv                                              # (N, 12, Hs), + constants below
            lower = np.maximum.reduceat(t + low, starts, axis=2)
            upper = np.minimum.reduceat(t + high, starts, axis=2)
            # A half-space parallel to the edge must hold at its start.
            blocked = np.logical_or.reduceat(fixed * (b + start) < 0.0, starts, axis=2)
            crosses = ~blocked & (np.maximum(lower, 0.0) <= np.minimum(upper, 1.0))
            out[:, :k] = hit | crosses.any(axis=1)                   # (9)
        if k < len(self.piece_starts):
            starts = self.piece_starts[k:] - small
            first = base[:, small:] + corner[0, small:] >= 0.0
            out[:, k:] = np.logical_and.reduceat(first, starts, axis=1)            # (16)
        return out

    def _domain_tests(self, centres: FloatArray, eps: FloatArray) -> BoolArray:
        """The test function per domain, shape ``(N, domains)``."""
        tests = np.zeros((len(centres), len(self.order)), dtype=bool)
        pieces = self._piece_tests(centres, eps)
        if pieces.shape[1]:
            tests[:, self.owners] = np.logical_or.reduceat(pieces, self.owner_starts, axis=1)
        if len(self.rays):
            hits = rays_hit(self.rays, centres, eps, any_ray=False)    # (10)
            tests[:, self.ray_groups] |= np.logical_or.reduceat(hits, self.ray_starts, axis=1)
        for i in self.empty:
            tests[:, i] = contains_origin(centres, eps)
        tests[:, self.sizes > 3] = False                           # Proposition 5
        return tests

    def evaluate(self, centres: FloatArray, eps: FloatArray) -> BoolArray:
        """Compatibility of each target situation, shape ``(N, targets)``."""
        out = np.empty((len(centres), self.reach.shape[1]), dtype=bool)
        step = self.chunk_size()
        for begin in range(0, len(centres), step):
            with np.errstate(over='ignore', invalid='ignore', divide='ignore'):
                tests = self._domain_tests(centres[begin:begin + step], eps)
            out[begin:begin + step] = (tests.astype(np.float32) @ self.reach) > 0
        return out
