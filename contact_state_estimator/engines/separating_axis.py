"""A faster exact engine: the separating-axis test per convex piece.

The box ``U = [g - e, g + e]`` and a closed convex cone Q are disjoint iff
some axis ``a`` separates them: ``max_U a.u < min_Q a.q``.

- For a cone, ``min_Q a.q`` is 0 when ``a`` is in Q's dual cone
  (``a . r >= 0`` for every generator) and minus infinity otherwise.
- ``max_U a.u = a.g + |a|.e``.

So Q is missed iff ``a.g + |a|.e < 0`` for some valid axis. The
Minkowski difference ``U - Q`` is a polyhedron whose facet normals are among
Q's facet normals, the box's face normals ``+-e_k``, and the cross products
``e_k x r`` of box edges with Q's rays. Trying those (the valid ones) is
therefore exact, for degenerate and non-pointed cones too.

The pieces, the subset recursion (Proposition 1) and Proposition 5 are
those of :mod:`.domains`. Only the per-piece test differs from the paper's
conditions (8)-(16) in :mod:`.kernel`, and both are tested against each other
and against a linear-programming reference.  Per sample the work is one
product with the stacked axes and two 0/1 matrix products.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from .. import compiled
from ..geometry.box import contains_origin
from ..geometry.cones import SUPPORT_TOL, BoolArray, ConvexCone, FloatArray
from ..geometry.domains import Domain, Key, closure

_AXES = np.eye(3)
_CHUNK = 8192


def separating_axes(piece: ConvexCone) -> FloatArray:
    """Unit candidate axes that are valid for ``piece`` (in its dual cone)."""
    crosses = np.cross(_AXES[:, None, :], piece.rays[None, :, :]).reshape(-1, 3)
    candidates = np.vstack([piece.normals, _AXES, -_AXES, crosses, -crosses])
    norms = np.linalg.norm(candidates, axis=1)
    candidates = candidates[norms > 1e-12] / norms[norms > 1e-12, None]
    valid = np.all(candidates @ piece.generators.T >= -SUPPORT_TOL, axis=1)
    return np.asarray(np.unique(np.round(candidates[valid], 12), axis=0), dtype=np.float64)


class SeparatingAxisKernel:
    """All pieces' axes stacked; evaluates every target situation at once."""

    def __init__(self, domains: Mapping[Key, Domain], targets: Sequence[Key]) -> None:
        pieces: list[tuple[Key, ConvexCone]] = [(k, p) for k, d in domains.items() for p in d.pieces]
        axes: dict[tuple[float, ...], int] = {}
        membership: list[tuple[int, int]] = []
        for j, (_, piece) in enumerate(pieces):
            for axis in separating_axes(piece):
                index = axes.setdefault(tuple(axis), len(axes))
                membership.append((index, j))
        self.axes = np.array(list(axes), dtype=np.float64).reshape(-1, 3)
        self.member = np.zeros((len(self.axes), len(pieces)), dtype=np.float32)
        for index, j in membership:
            self.member[index, j] = 1.0
        self.piece_target = np.zeros((len(pieces), len(targets)), dtype=np.float32)
        for t, target in enumerate(targets):
            below = closure(domains, target)
            for j, (owner, _) in enumerate(pieces):
                if owner in below:
                    self.piece_target[j, t] = 1.0
        self._eps: tuple[float, ...] | None = None
        self._slack = np.zeros(len(self.axes))
        # One sample at a time: bool matrices (a product of bools is an OR of ANDs).
        self._member_bool = self.member > 0                     # (axes, pieces)
        self._piece_target_bool = self.piece_target > 0         # (pieces, targets)
        self._everything = np.ones(len(targets), dtype=bool)
        self._everything.flags.writeable = False
        self._one_eps: list[float] | None = None
        self._augmented = np.zeros((len(self.axes), 4))        # [axes | |axes|.e]
        #: The compiled loop and its CSR index arrays (built on the first single sample), or None: numpy.
        self.loops: compiled.Loops | None = None
        self._csr: tuple[np.ndarray, ...] = ()
        self._loops_checked = False

    def _load_loops(self) -> None:
        self._loops_checked = True
        self.loops = compiled.loops()
        if self.loops is not None:
            self._csr = self.index_arrays()

    def index_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Each piece's axes and each target's pieces, as CSR int64 arrays.

        ``(piece_start, piece_axes, target_start, target_pieces)``: what
        :func:`compiled.inner_loops.separating_axis_flags` takes.
        """
        def csr(matrix: BoolArray) -> tuple[np.ndarray, np.ndarray]:
            rows, cols = np.nonzero(matrix.T)   # column by column: each column's nonzero rows, in order
            start = np.searchsorted(rows, np.arange(matrix.shape[1] + 1))
            return np.ascontiguousarray(start, dtype=np.int64), np.ascontiguousarray(cols, dtype=np.int64)
        return (*csr(self._member_bool), *csr(self._piece_target_bool))

    def evaluate_one(self, g: FloatArray, eps: FloatArray) -> BoolArray:
        """Compatibility of each target for one finite sample ``g`` (3,), shape ``(targets,)``."""
        x, y, z = g.tolist()
        return self.evaluate_xyz(x, y, z, eps)

    def compiled_arrays(self, eps: FloatArray) -> tuple[np.ndarray, ...] | None:
        """``(augmented, *csr)`` for ``eps``: the compiled test's first five arguments; None if not compiled.

        See :func:`compiled.inner_loops.separating_axis_flags`.
        """
        if not self._loops_checked:
            self._load_loops()
        if self.loops is None:
            return None
        return (self._augmented_for(eps), *self._csr)

    def _augmented_for(self, eps: FloatArray) -> FloatArray:
        """``[axes | |axes|.e]`` (axes, 4), C-ordered."""
        return np.ascontiguousarray(np.c_[self.axes, np.abs(self.axes) @ np.asarray(eps, dtype=np.float64)])

    def evaluate_xyz(self, x: float, y: float, z: float, eps: FloatArray) -> BoolArray:
        """:meth:`evaluate_one` of the sample ``(x, y, z)`` given as floats.

        The same test as :meth:`evaluate`, in as few numpy calls as possible
        (each costs more than its arithmetic): an axis separates when
        ``a.g + |a|.e < 0``; a piece is missed when one of its axes separates;
        a target is compatible when a piece below it is not missed.  A piece
        with no axes (all of wrench space) is never missed.
        """
        e = eps.tolist()
        if e != self._one_eps:
            self._augmented = self._augmented_for(eps)
            self._one_eps = e
        if abs(x) <= e[0] and abs(y) <= e[1] and abs(z) <= e[2]:
            return self._everything   # the box holds the zero wrench: every situation
        if not self._loops_checked:
            self._load_loops()
        if self.loops is not None:   # the same test in one compiled call
            return self.loops.separating_axis_flags(self._augmented, *self._csr, x, y, z)  # type: ignore[no-any-return]
        missed = np.less(self._augmented @ np.array((x, y, z, 1.0)), 0.0) @ self._member_bool
        return np.asarray(np.logical_not(missed) @ self._piece_target_bool)

    def evaluate(self, centres: FloatArray, eps: FloatArray) -> BoolArray:
        """Compatibility of each target, shape ``(N, targets)``."""
        key = tuple(float(v) for v in eps)
        if key != self._eps:
            self._slack = np.abs(self.axes) @ np.asarray(eps, dtype=np.float64)
            self._eps = key
        out = np.empty((len(centres), self.piece_target.shape[1]), dtype=bool)
        for begin in range(0, len(centres), _CHUNK):
            block = centres[begin:begin + _CHUNK]
            with np.errstate(over='ignore', invalid='ignore'):
                separated = ((block @ self.axes.T + self._slack) < 0.0).astype(np.float32) @ self.member
            meets = (separated == 0).astype(np.float32)
            out[begin:begin + _CHUNK] = (meets @ self.piece_target > 0) | contains_origin(block, eps)[:, None]
        return out
