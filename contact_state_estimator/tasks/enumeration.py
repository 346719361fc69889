"""From the parts alone: every reachable basic contact, and every feasible situation.

- A **basic contact** candidate is each moving vertex against each static
  edge, and each static vertex against each moving edge.  It is *reachable*
  when some pose within the bounds makes it hold without overlap.
- A **situation** is a set of reachable contacts that one pose makes hold
  together.  Sets are grown one contact at a time (a set can only be
  feasible if every subset is), up to a given size.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
import math
from typing import Iterator, Sequence

import numpy as np

from ..geometry.cones import FloatArray
from .feasibility import CLEARANCE, TOL, ContactGeometry, Scene, Solver, Uncertainty, contact_segments
from .geometric import MOVING, _contact_geometry


@dataclass(frozen=True)
class Candidate:
    """A basic contact between features of the parts, with its generated name."""

    name: str
    vertex: tuple[str, int]
    edge: tuple[str, int]
    geometry: ContactGeometry


def contact_name(vertex: tuple[str, int], edge: tuple[str, int]) -> str:
    """A readable name: ``moving_v0_on_floor_e2`` or ``step_v2_on_moving_e3``."""
    return f'{vertex[0]}_v{vertex[1]}_on_{edge[0]}_e{edge[1]}'


def _reach(scene: Scene, part: str) -> float:
    """A bound on how far a static point of ``part`` can move from its drawn place."""
    unc = scene.groups[scene.group_of[part]]
    pts = np.vstack([np.asarray(scene.static[part]), np.asarray(scene.moving)])
    radius = float(np.max(np.linalg.norm(pts - np.asarray(unc.centre), axis=1)))
    return unc.position * math.sqrt(2) + 2 * radius * math.sin(unc.orientation / 2) + 1e-6


def _distance_to_segment(p: FloatArray, a: FloatArray, b: FloatArray) -> float:
    d = b - a
    t = float(np.clip(np.dot(p - a, d) / max(float(np.dot(d, d)), 1e-300), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * d)))


def candidates(scene: Scene) -> Iterator[Candidate]:
    """Every vertex-edge and edge-vertex pair close enough to touch within the bounds (drawn distance)."""
    polygons = {MOVING: np.asarray(scene.moving), **{k: np.asarray(v) for k, v in scene.static.items()}}
    for part in scene.static:
        reach = _reach(scene, part)
        yield from _pairs(MOVING, part, polygons, reach)   # moving vertex on static edge
        yield from _pairs(part, MOVING, polygons, reach)   # static vertex on moving edge


def _pairs(vertex_part: str, edge_part: str, polygons: dict[str, FloatArray],
           reach: float) -> Iterator[Candidate]:
    """Each vertex of ``vertex_part`` against each edge of ``edge_part`` within ``reach`` (drawn pose)."""
    vertices, edges = polygons[vertex_part], polygons[edge_part]
    for v in range(len(vertices)):
        for e in range(len(edges)):
            if _distance_to_segment(vertices[v], edges[e], edges[(e + 1) % len(edges)]) <= reach:
                vertex, edge = (vertex_part, v), (edge_part, e)
                name = contact_name(vertex, edge)
                yield Candidate(name, vertex, edge, _contact_geometry(name, vertex, edge, polygons))


def reachable_contacts(scene: Scene) -> tuple[list[Candidate], Solver]:
    """The reachable basic contacts, and a solver that knows them.

    A contact that can only touch at an end of its edge is a vertex-vertex contact, whose force is not
    along the edge's normal: it is left out.
    """
    found = list(candidates(scene))
    solver = Solver(scene, [c.geometry for c in found])
    out = []
    for c in found:
        (poses,) = solver.poses([c.name]).values()
        if not poses.feasible:
            continue
        length = float(np.linalg.norm(c.geometry.b - c.geometry.a))
        margin = 10 * TOL / length
        t = poses.params[c.name][poses.free_mask]
        if np.any((t > margin) & (t < 1 - margin)):
            out.append(c)
    return out, solver


def holds(contact: ContactGeometry, unc: Uncertainty, thetas: FloatArray, deltas: FloatArray,
          tol: float = TOL) -> np.ndarray:
    """(N,) whether ``contact`` holds at each pose (its gap within ``tol``)."""
    a, b = contact_segments(contact, unc, thetas)
    u = b - a
    length2 = np.maximum(np.einsum('ni,ni->n', u, u), 1e-300)
    t = np.einsum('ni,ni->n', deltas - a, u) / length2
    closest = a + np.clip(t, 0.0, 1.0)[:, None] * u
    return np.asarray(np.linalg.norm(deltas - closest, axis=1) <= tol)


def exactly(solver: Solver, situation: Sequence[str], others: Sequence[str], clearance: float = CLEARANCE) -> bool:
    """Whether some feasible pose of ``situation`` has each of ``others`` more than ``clearance`` away."""
    poses = solver.poses(list(situation))
    for group, p in poses.items():
        unc = solver.scene.groups[group]
        clear = p.free_mask.copy()
        for name in others:
            if solver.group_of(name) == group:
                clear &= ~holds(solver.contacts[name], unc, p.thetas, p.deltas, clearance)
        if not clear.any():
            return False
    return True


def feasible_situations(solver: Solver, names: Sequence[str], max_contacts: int) -> list[tuple[str, ...]]:
    """Every feasible set of up to ``max_contacts`` of ``names`` (the empty set first), by size."""
    out: list[tuple[str, ...]] = [()]
    level: list[tuple[str, ...]] = [(n,) for n in names]
    size = 1
    while level and size <= max_contacts:
        out += level
        feasible = set(level)
        size += 1
        grown: set[tuple[str, ...]] = set()
        for a, b in combinations(level, 2):
            if a[:-1] != b[:-1]:
                continue
            candidate = tuple(sorted(set(a) | set(b), key=list(names).index))
            if len(candidate) == size and all(sub in feasible for sub in combinations(candidate, size - 1)):
                grown.add(candidate)
        level = sorted((c for c in grown if solver.feasible(list(c))), key=lambda c: [names.index(n) for n in c])
    return out
