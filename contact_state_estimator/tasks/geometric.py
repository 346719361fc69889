"""The geometric task form: basic contacts derived from part polygons and pose uncertainty.

Model (see docs/geometric.md):

- The task frame is attached to the moving part (origin O).  ``moving`` is
  its polygon there; ``static`` parts are given there at the drawn
  configuration, which must be free of overlap.
- ``uncertainty``: a static part's actual pose relative to the moving part
  is the drawn one rotated by ``theta`` in [-phi, phi] about ``centre``
  (default O), then translated by ``delta`` with ``|delta_x|, |delta_y| <=
  rho``.  Static parts share one pose, unless a part gives an
  ``uncertainty`` of its own: it then moves on its own.
- A basic contact is a moving vertex on a static edge (vertex-edge) or a
  static vertex on a moving edge (edge-vertex).  It must be reachable: some
  pose within the bounds makes it hold without the parts overlapping.
- A situation must be feasible: one pose makes all its contacts hold at
  once, without overlap (:mod:`.feasibility`).  An unreachable contact or an
  infeasible situation is an error that says what it would need.
- ``domains: per_situation`` (the default) derives each situation's contacts
  over the poses at which that whole situation holds without overlap;
  ``per_contact`` (the paper's way) derives each contact once, over the
  whole uncertainty, on its own.  For a
  vertex-edge contact that sets the range of the static edge's normal (the
  drawn normal turned by the feasible angles), for an edge-vertex contact
  the stretch of the moving edge that the static vertex can touch.
- A contact may instead be given explicitly (``region`` and ``normal``, as
  in the explicit form): it is taken as it is, with no feasibility check.

Polygons may be given in either orientation; edge ``k`` joins vertex ``k``
to vertex ``k + 1`` (wrapping round).
"""

from __future__ import annotations

from dataclasses import dataclass
import hashlib
from itertools import combinations
import json
import math
from typing import Any, Mapping

import numpy as np

from .. import compiled
from ..geometry.cones import FloatArray
from .feasibility import (
    EDGE_VERTEX,
    TOL,
    VERTEX_EDGE,
    ContactGeometry,
    PoseSet,
    Scene,
    Solver,
    Uncertainty,
    needed,
)
from .validation import MAX_CONES, Where, parse_point, parse_polygon

MOVING = 'moving'
TOP_KEYS = {'task', 'frame_id', 'description', 'moving', 'static', 'uncertainty', 'friction', 'domains',
            'basic_contacts', 'situations', 'transitions', 'dwell'}
STATIC_KEYS = {'polygon', 'uncertainty'}
UNCERTAINTY_KEYS = {'position', 'orientation', 'centre'}
CONTACT_KEYS = {'vertex', 'edge', 'friction'}
EXPLICIT_CONTACT_KEYS = {'region', 'normal', 'friction', 'normal_uncertainty'}
PER_SITUATION, PER_CONTACT = 'per_situation', 'per_contact'
#: Largest orientation uncertainty (rad): beyond it an edge's normal sweeps too far for one cone.
MAX_ORIENTATION = math.pi / 4
#: Widening of derived angle ranges (rad), so that the refined ends stay sound.
ANGLE_MARGIN = 1e-9
SHARED = ''   #: the pose group of the static parts without an uncertainty of their own
_CACHE: dict[str, dict[str, Any]] = {}    #: derivations by file content (they take up to a second)
_CACHE_SIZE = 16


def orientation_ccw(polygon: FloatArray) -> bool:
    """True if the polygon's vertices run counter-clockwise."""
    x, y = polygon[:, 0], polygon[:, 1]
    return float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) > 0


def normal_angle(angle: float) -> float:
    """``angle`` in (-pi, pi], without a negative zero."""
    return math.remainder(angle, 2 * math.pi) + 0.0


def outward_normal(polygon: FloatArray, edge: int) -> float:
    """Direction (rad) of the outward normal of edge ``edge``."""
    a, b = polygon[edge], polygon[(edge + 1) % len(polygon)]
    dx, dy = b - a
    nx, ny = (dy, -dx) if orientation_ccw(polygon) else (-dy, dx)
    return normal_angle(math.atan2(ny, nx))


def _uncertainty(where: Where, value: Any, path: str) -> Uncertainty:
    spec = where.mapping(value, path)
    where.keys(spec, path, UNCERTAINTY_KEYS, set())
    rho = where.number(spec.get('position', 0.0), f'{path}.position', minimum=0.0, maximum=1e3)
    phi = where.number(spec.get('orientation', 0.0), f'{path}.orientation', minimum=0.0)
    if phi >= MAX_ORIENTATION:
        where.fail(f'{path}.orientation', 'must be < pi/4 rad', phi)
    centre = parse_point(where, spec['centre'], f'{path}.centre') if 'centre' in spec else [0.0, 0.0]
    return Uncertainty(rho, phi, (centre[0], centre[1]))


def _contact_geometry(name: str, vertex: tuple[str, int], edge: tuple[str, int],
                      polygons: dict[str, FloatArray]) -> ContactGeometry:
    v_part, v_index = vertex
    e_part, e_index = edge
    poly = polygons[e_part]
    a, b = poly[e_index], poly[(e_index + 1) % len(poly)]
    if v_part == MOVING:   # a moving vertex on a static edge: pushed along the edge's outward normal
        return ContactGeometry(name, VERTEX_EDGE, e_part, polygons[MOVING][v_index], a, b,
                               outward_normal(poly, e_index))
    return ContactGeometry(name, EDGE_VERTEX, v_part, polygons[v_part][v_index], a, b,
                           normal_angle(outward_normal(poly, e_index) + math.pi))


def restricted(contact: ContactGeometry, poses: PoseSet, friction: float) -> dict[str, Any]:
    """The explicit contact of ``contact`` over ``poses`` (its region and its force directions)."""
    if contact.kind == VERTEX_EDGE:
        lo, hi = poses.theta_range()
        return {'region': [[float(contact.point[0]), float(contact.point[1])]],
                'normal': normal_angle(contact.edge_normal + 0.5 * (lo + hi)), 'friction': friction,
                'normal_uncertainty': 0.5 * (hi - lo) + ANGLE_MARGIN}
    t_lo, t_hi = poses.param_range(contact.name)
    length = float(np.linalg.norm(contact.b - contact.a))
    margin = TOL / length if length else 0.0
    t_lo, t_hi = max(0.0, t_lo - margin), min(1.0, t_hi + margin)
    ends = [contact.a + t * (contact.b - contact.a) for t in (t_lo, t_hi)]
    points = [[float(p[0]), float(p[1])] for p in ends]
    region = points[:1] if points[0] == points[1] else points
    return {'region': region, 'normal': contact.edge_normal, 'friction': friction, 'normal_uncertainty': 0.0}


def _needs(solver: Solver, members: list[str], scene: Scene) -> str:
    """What a contact set would need to become feasible, in words."""
    found = needed(solver, members)
    if found is None:
        return 'not even with 200x the bounds'
    factor, poses = found
    parts = []
    for group, (theta, dx, dy) in poses.items():
        unc = scene.groups[group]
        label = f'static part {group!r}' if group else 'the static parts'
        parts.append(f'{label}: a tilt of {theta:.3g} rad and an offset of ({1e3 * dx:.3g}, {1e3 * dy:.3g}) mm, '
                     f'against bounds of +-{unc.orientation:g} rad and +-{1e3 * unc.position:g} mm')
    return f'it would need {factor:.3g}x the bounds ({"; ".join(parts)})'


def explicit_from_geometric(data: dict[str, Any], where: Where) -> dict[str, Any]:
    """The explicit task dict equivalent to a geometric one (``where`` reports errors)."""
    # repr, not json: the parsed document may have keys of mixed types, which are errors found later.
    # The inner loops too: the compiled overlap test and shapely's can differ in the last bit of an area,
    # and so the bisected ends of an interval in the last digits of a normal.
    key = hashlib.sha256(repr([where.source, data, compiled.status()]).encode()).hexdigest()
    if key in _CACHE:
        copy: dict[str, Any] = json.loads(json.dumps(_CACHE[key]))   # a copy: callers may change it
        return copy
    out = _explicit(data, where)
    if len(_CACHE) >= _CACHE_SIZE:
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = json.loads(json.dumps(out))
    return out


def parse_scene(data: dict[str, Any], where: Where) -> tuple[dict[str, FloatArray], Scene]:
    """The polygons (moving and static, by name) and the scene with its pose groups."""
    polygons: dict[str, FloatArray] = {}
    moving = where.mapping(data['moving'], 'moving')
    where.keys(moving, 'moving', {'polygon'}, {'polygon'})
    polygons[MOVING] = parse_polygon(where, moving['polygon'], 'moving.polygon')
    static = where.mapping(data['static'], 'static')
    if not static:
        where.fail('static', 'expected at least one static part', static)
    shared = _uncertainty(where, data.get('uncertainty', {}), 'uncertainty')
    groups: dict[str, Uncertainty] = {SHARED: shared}
    group_of: dict[str, str] = {}
    for name, spec in static.items():
        where.name(name, f'static.{name}')
        if name == MOVING:
            where.fail(f'static.{name}', f"'{MOVING}' is the held part's name", name)
        spec = where.mapping(spec, f'static.{name}')
        where.keys(spec, f'static.{name}', STATIC_KEYS, {'polygon'})
        polygons[name] = parse_polygon(where, spec['polygon'], f'static.{name}.polygon')
        if 'uncertainty' in spec:
            groups[name] = _uncertainty(where, spec['uncertainty'], f'static.{name}.uncertainty')
            group_of[name] = name
        else:
            group_of[name] = SHARED
    scene = Scene(polygons[MOVING], {k: v for k, v in polygons.items() if k != MOVING}, groups, group_of)
    for name in static:
        if scene.overlaps(group_of[name], np.zeros(1), np.zeros((1, 2)), only=name)[0]:
            where.fail(f'static.{name}.polygon', 'overlaps the moving part at the drawn configuration '
                       '(draw the parts touching, not overlapping)', static[name]['polygon'])
    return polygons, scene


@dataclass(frozen=True)
class TaskGeometry:
    """What a geometric task file says about the parts: for the configuration test (poses measured on line)."""

    scene: Scene
    contacts: Mapping[str, ContactGeometry]    #: the derived basic contacts (explicit ones are not here)


def _contacts(data: dict[str, Any], where: Where, polygons: dict[str, FloatArray], friction: float,
              ) -> tuple[dict[str, ContactGeometry], dict[str, float], dict[str, Any]]:
    """(derived contact geometries, their frictions, the contacts given explicitly), validated."""
    contacts_in = where.mapping(data['basic_contacts'], 'basic_contacts')
    if not contacts_in:
        where.fail('basic_contacts', 'expected at least one basic contact', contacts_in)
    geometries: dict[str, ContactGeometry] = {}
    frictions: dict[str, float] = {}
    given: dict[str, Any] = {}
    for name, spec in contacts_in.items():
        path = f'basic_contacts.{name}'
        where.name(name, path)
        spec = where.mapping(spec, path)
        if ('region' in spec or 'normal' in spec) and ('vertex' in spec or 'edge' in spec):
            where.fail(path, 'give either vertex and edge (derived from the parts) or region and normal '
                       '(explicit), not both', sorted(spec))
        if 'region' in spec or 'normal' in spec:      # given explicitly: taken as it is
            where.keys(spec, path, EXPLICIT_CONTACT_KEYS, {'region', 'normal'})
            given[name] = {'friction': friction, **spec}
            continue
        where.keys(spec, path, CONTACT_KEYS, {'vertex', 'edge'})
        vertex = _feature(where, spec['vertex'], f'{path}.vertex', polygons)
        edge = _feature(where, spec['edge'], f'{path}.edge', polygons)
        if (vertex[0] == MOVING) == (edge[0] == MOVING):
            where.fail(path, f"one of vertex and edge must be on '{MOVING}' and the other on a static part",
                       {'vertex': list(vertex), 'edge': list(edge)})
        geometries[name] = _contact_geometry(name, vertex, edge, polygons)
        frictions[name] = where.number(spec.get('friction', friction), f'{path}.friction', minimum=0.0)
    return geometries, frictions, given


def geometry_from(data: dict[str, Any], where: Where) -> TaskGeometry:
    """The parts and derived contacts of a geometric task dict (cheap: nothing is solved)."""
    polygons, scene = parse_scene(data, where)
    friction = where.number(data.get('friction', 0.0), 'friction', minimum=0.0)
    geometries, _, _ = _contacts(data, where, polygons, friction)
    return TaskGeometry(scene, geometries)


#: A derived contact's domain has at most this many convex pieces (a point or segment region: one cut at most).
DERIVED_PIECES = 2


def _check_work_first(where: Where, data: dict[str, Any], derived: set[str]) -> None:
    """Refuse at once, before any pose is solved, a task whose domains could need more than MAX_CONES cones.

    The bound of :func:`.task.check_work` with each derived contact at its most pieces (given contacts at
    one): cheap, and it runs before the seconds that deriving the regions of a large task would take.  With
    per_situation domains, a situation of two or more derived contacts has contacts of its own, so its
    subsets are its own too.
    """
    situations = data.get('situations')
    if not isinstance(situations, dict):
        return   # (reported, with its place, by the checks that follow)
    own = data.get('domains', PER_SITUATION) == PER_SITUATION
    seen: set[tuple[object, frozenset[str]]] = set()
    total = 0
    for sname, members in situations.items():
        if not isinstance(members, list) or not all(isinstance(m, str) for m in members):
            continue
        names = sorted(set(members))
        mine = sname if own and sum(m in derived for m in names) >= 2 else None
        for size in range(1, min(len(names), 3) + 1):
            for subset in combinations(names, size):
                key = (mine, frozenset(subset))
                if key in seen:
                    continue
                seen.add(key)
                total += DERIVED_PIECES ** sum(m in derived for m in subset)
                if total > MAX_CONES:
                    where.fail('situations', f'the domains could need more than {MAX_CONES} convex cones (each '
                               'situation needs all the triples of its contacts; refused before any pose is '
                               'solved): use fewer contacts per situation', f'{len(situations)} situations',
                               show=True)


def _explicit(data: dict[str, Any], where: Where) -> dict[str, Any]:
    where.keys(data, '', TOP_KEYS, {'task', 'moving', 'static', 'basic_contacts', 'situations'})
    polygons, scene = parse_scene(data, where)
    friction = where.number(data.get('friction', 0.0), 'friction', minimum=0.0)
    mode = data.get('domains', PER_SITUATION)
    if mode not in (PER_SITUATION, PER_CONTACT):
        where.fail('domains', f'expected {PER_SITUATION} or {PER_CONTACT}', mode)
    contacts_in = data['basic_contacts']
    geometries, frictions, given = _contacts(data, where, polygons, friction)
    _check_work_first(where, data, set(geometries))
    solver = Solver(scene, list(geometries.values()))
    for name in geometries:
        if not solver.feasible([name]):
            where.fail(f'basic_contacts.{name}', f'cannot be reached: no pose within the bounds makes it hold '
                       f'without the parts overlapping; {_needs(solver, [name], scene)}',
                       {k: contacts_in[name][k] for k in ('vertex', 'edge')})
    situations = where.mapping(data['situations'], 'situations')
    members_of: dict[str, list[str]] = {}
    known = set(geometries) | set(given)
    for sname, members in situations.items():
        path = f'situations.{sname}'
        where.name(sname, path)
        if members is None:
            members = []
        if not isinstance(members, list):
            where.fail(path, 'expected a list of basic contact names ([] for no contact)', members)
        for i, item in enumerate(members):
            if not isinstance(item, str) or item not in known:
                where.fail(f'{path}[{i}]', f'unknown basic contact; known: {sorted(known)}', item)
        if len(set(members)) != len(members):
            where.fail(path, 'a basic contact is listed twice', members)
        derived = [m for m in members if m in geometries]
        if not solver.feasible(derived):
            where.fail(path, f'cannot happen: no pose within the bounds makes {derived} hold at once '
                       f'without the parts overlapping; {_needs(solver, derived, scene)}', members)
        members_of[sname] = list(members)
    # The shared contacts: per_situation derives them over the poses at which each alone holds without
    # overlap (they serve the one-contact situations); per_contact, the paper's way, over the whole
    # uncertainty, each on its own.
    single = solver if mode == PER_SITUATION else Solver(scene.without_overlap(), list(geometries.values()))
    contacts_out: dict[str, Any] = {}
    for name in contacts_in:   # in the file's order
        if name in given:
            contacts_out[name] = given[name]
        else:
            (poses,) = single.poses([name]).values()
            contacts_out[name] = restricted(geometries[name], poses, frictions[name])
    out: dict[str, Any] = {'task': data['task'], 'basic_contacts': contacts_out, 'situations': members_of}
    if mode == PER_SITUATION:
        per: dict[str, Any] = {}
        for sname, members in members_of.items():
            derived = [m for m in members if m in geometries]
            if len(derived) < 2:
                continue   # one contact alone: its poses are the contact's own
            poses_by_group = solver.poses(derived)
            per[sname] = {m: restricted(geometries[m], poses_by_group[solver.group_of(m)], frictions[m])
                          for m in derived}
        if per:
            out['situation_contacts'] = per
    for key in ('frame_id', 'description', 'transitions', 'dwell'):
        if key in data:
            out[key] = data[key]
    return out


def _feature(where: Where, value: Any, path: str, polygons: dict[str, FloatArray]) -> tuple[str, int]:
    if not isinstance(value, list) or len(value) != 2:
        where.fail(path, 'expected [part, index]', value)
    part, index = value
    if not isinstance(part, str) or part not in polygons:
        where.fail(path, f'unknown part; parts: {sorted(polygons)}', part)
    if isinstance(index, bool) or not isinstance(index, int):
        where.fail(path, 'index must be an integer', index)
    count = len(polygons[part])
    if not 0 <= index < count:
        where.fail(path, f'index out of range: {part} has {count} vertices and edges (0..{count - 1})', index)
    return part, index
