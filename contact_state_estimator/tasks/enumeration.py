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
from typing import Callable, Iterator, Sequence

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


def contact_name(vertex: tuple[str, int], edge: tuple[str, int], with_edge: bool = False) -> str:
    """A short readable name: ``v0_floor`` (the moving part's vertex 0 on the floor), ``step_v2``.

    ``step_v2`` is the step's vertex 2 on the moving part.  With ``with_edge`` the edge too
    (``v0_floor_e2``), for where the short name would be shared (a vertex that reaches two edges of a part).
    """
    name = f'v{vertex[1]}_{edge[0]}' if vertex[0] == MOVING else f'{vertex[0]}_v{vertex[1]}'
    return f'{name}_e{edge[1]}' if with_edge else name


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
    """Every vertex-edge and edge-vertex pair close enough to touch within the bounds (drawn distance).

    Named by :func:`contact_name` with the edge (unique); :func:`reachable_contacts` shortens them.
    """
    polygons = {MOVING: np.asarray(scene.moving), **{k: np.asarray(v) for k, v in scene.static.items()}}
    for part in scene.static:
        reach = _reach(scene, part)
        for vertex, edge in _pairs(MOVING, part, polygons, reach) + _pairs(part, MOVING, polygons, reach):
            name = contact_name(vertex, edge, with_edge=True)
            yield Candidate(name, vertex, edge, _contact_geometry(name, vertex, edge, polygons))


def shortened(found: Sequence[Candidate], scene: Scene) -> list[Candidate]:
    """The same contacts under their short names (:func:`contact_name`), the edge kept only where needed."""
    polygons = {MOVING: np.asarray(scene.moving), **{k: np.asarray(v) for k, v in scene.static.items()}}
    short = [contact_name(c.vertex, c.edge) for c in found]
    out = []
    for c, name in zip(found, short):
        if short.count(name) > 1:
            name = c.name
        out.append(Candidate(name, c.vertex, c.edge, _contact_geometry(name, c.vertex, c.edge, polygons)))
    return out


def _pairs(vertex_part: str, edge_part: str, polygons: dict[str, FloatArray],
           reach: float) -> list[tuple[tuple[str, int], tuple[str, int]]]:
    """Each (vertex, edge) of ``vertex_part`` against ``edge_part`` within ``reach`` (drawn pose)."""
    vertices, edges = polygons[vertex_part], polygons[edge_part]
    return [((vertex_part, v), (edge_part, e)) for v in range(len(vertices)) for e in range(len(edges))
            if _distance_to_segment(vertices[v], edges[e], edges[(e + 1) % len(edges)]) <= reach]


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
    named = shortened(out, scene)
    return named, Solver(scene, [c.geometry for c in named])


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


def candidate_count(contacts: int, max_contacts: int) -> int:
    """The most contact sets :func:`feasible_situations` may test: every set of 1 to ``max_contacts``."""
    return sum(math.comb(contacts, k) for k in range(1, min(contacts, max_contacts) + 1))


def feasible_situations(solver: Solver, names: Sequence[str], max_contacts: int,
                        tested: Callable[[int], None] | None = None) -> list[tuple[str, ...]]:
    """Every feasible set of up to ``max_contacts`` of ``names`` (the empty set first), by size.

    ``tested(n)`` is called as sets are tested (a progress bar's update).
    """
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
        feasible_grown = []
        for c in sorted(grown):
            if solver.feasible(list(c)):
                feasible_grown.append(c)
            if tested is not None:
                tested(1)
        level = sorted(feasible_grown, key=lambda c: [names.index(n) for n in c])
    return out
