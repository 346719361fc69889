"""On-line classification of measured wrenches (paper section 5).

``classify_one`` is the paper's recursive ``classify``, lazy, with the memo
C_s shared across all situations of one sample.  :mod:`.kernel` evaluates
the same recursion eagerly and vectorised; it is what :class:`.Task` uses,
and the two are checked against each other in the tests.

The test function evaluates condition (7), U' n E'_S != {}, for each
convex piece of E'_S by the conditions of section 5.2:

- (8)/(11)/(14): a vertex V'_q of U' lies in the piece;
- (9)/(12): an edge e'_q of U' meets the piece;
- (10)/(13): a ray of the piece meets U (the dual point lies in a face P'_q);
- (16): three contacts: when U' meets none of the pair domains it lies
  wholly inside or wholly outside E'_S, so one vertex decides.

These are exact for convex pieces: if the box and a piece meet, a vertex
of their intersection is a box vertex in the piece, a box edge meeting the
piece, or a face of the box meeting a one-dimensional face of the piece.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from ..geometry.box import EDGES, contains_origin, rays_hit, vertices
from ..geometry.cones import BoolArray, FloatArray
from ..geometry.domains import Domain, Key


def test_domain(domain: Domain, centres: FloatArray, eps: FloatArray, corners: FloatArray) -> BoolArray:
    """Condition (7) for each sample, assuming every child domain failed."""
    n = len(centres)
    hit = np.zeros(n, dtype=bool)
    if domain.size == 0:
        return contains_origin(centres, eps)
    if domain.size > 3:  # Proposition 5
        return hit
    if domain.size == 3:  # condition (16)
        for piece in domain.pieces:
            hit |= piece.contains(corners[:, 0, :])
        return hit
    starts, ends = corners[:, EDGES[:, 0], :], corners[:, EDGES[:, 1], :]
    for piece in domain.pieces:
        hit |= piece.contains(corners).any(axis=-1)                # (8)
        hit |= piece.meets_segments(starts, ends).any(axis=-1)     # (9)
    if len(domain.face_rays):
        hit |= rays_hit(domain.face_rays, centres, eps)            # (10)
    return hit


def classify_one(
    domains: Mapping[Key, Domain], targets: Sequence[Key], wrench: FloatArray, eps: FloatArray
) -> list[bool]:
    """The paper's ``classify`` for one sample and each target situation."""
    centre = np.asarray(wrench, dtype=np.float64).reshape(1, 3)
    corners = vertices(centre, eps)
    memo: dict[Key, bool] = {}

    def classify(key: Key) -> bool:
        domain = domains[key]
        for child in domain.children:
            if child not in memo:
                memo[child] = classify(child)
            if memo[child]:
                memo[key] = True
                return True
        memo[key] = bool(test_domain(domain, centre, eps, corners)[0])
        return memo[key]

    return [memo[key] if key in memo else classify(key) for key in targets]
