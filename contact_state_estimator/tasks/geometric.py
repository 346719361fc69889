"""The geometric task form: basic contacts derived from part polygons and pose uncertainty.

Model (see docs/geometric.md):

- The task frame is attached to the moving part (origin O).  ``moving`` is
  its polygon there; ``static`` parts are given there at the nominal
  configuration.
- ``uncertainty``: the static parts' actual pose relative to the moving part
  is the nominal one rotated about O by ``theta`` in [-phi, phi], then
  translated by ``delta`` with ``|delta_x|, |delta_y| <= rho``.
- Vertex-edge (a moving vertex v on a static edge): the contact point is v
  itself, a point region, wherever the static edge is (these contacts may
  arise far from the drawn configuration).  The force is along the static
  edge's outward normal, whose direction in the task frame is known to
  +-phi; friction widens it further.
- Edge-vertex (a static vertex s on a moving edge): the contact point is
  where s actually is, somewhere in ``R(theta) s + delta``, and on the moving
  edge.  The region is that edge cut by the convex hull of those positions,
  a segment.  The force is along the moving edge's inward normal, exact in
  the task frame, widened by friction.

Polygons may be given in either orientation; edge ``k`` joins vertex ``k``
to vertex ``k + 1`` (wrapping round).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from shapely.geometry import LineString, MultiPoint, Point
from shapely.geometry.base import BaseGeometry

from ..geometry.cones import FloatArray
from .validation import Where, parse_polygon

MOVING = 'moving'
TOP_KEYS = {'task', 'frame_id', 'description', 'moving', 'static', 'uncertainty', 'friction',
            'basic_contacts', 'situations'}
CONTACT_KEYS = {'vertex', 'edge', 'friction'}


def arc_hull(point: FloatArray, phi: float) -> FloatArray:
    """Points whose convex hull contains ``R(theta) point`` for all |theta| <= phi (< pi/2)."""
    if phi == 0 or not np.any(point):
        return np.array([point])
    c, s = math.cos(phi), math.sin(phi)
    rotated = [np.array([c * point[0] - sg * s * point[1], sg * s * point[0] + c * point[1]])
               for sg in (-1, 1)]
    return np.array([*rotated, point / c])   # the tangents at the arc's ends meet at point / cos(phi)


def reachable(point: FloatArray, rho: float, phi: float) -> BaseGeometry:
    """Convex set containing every ``R(theta) point + delta`` (rotation about O, then translation)."""
    corners = np.array([[dx, dy] for dx in (-rho, rho) for dy in (-rho, rho)])
    pts = (arc_hull(point, phi)[:, None, :] + corners[None, :, :]).reshape(-1, 2)
    return MultiPoint([tuple(p) for p in pts]).convex_hull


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


def _segment_points(geometry: BaseGeometry) -> list[list[float]]:
    if geometry.is_empty:
        return []
    if isinstance(geometry, Point):
        return [[geometry.x, geometry.y]]
    coords = list(geometry.coords) if isinstance(geometry, LineString) else list(geometry.convex_hull.coords)
    return [[float(x), float(y)] for x, y in dict.fromkeys(coords)][:2]


def derive_contact(polygons: dict[str, FloatArray], vertex: tuple[str, int], edge: tuple[str, int],
                   rho: float, phi: float) -> tuple[list[list[float]], float, float]:
    """(region, normal, normal_uncertainty) of one basic contact; ValueError if it cannot occur."""
    v_part, v_index = vertex
    e_part, e_index = edge
    poly = polygons[e_part]
    a, b = poly[e_index], poly[(e_index + 1) % len(poly)]
    if v_part == MOVING:   # vertex-edge: the point is the vertex, wherever the static edge is
        v = polygons[MOVING][v_index]
        return [[float(v[0]), float(v[1])]], outward_normal(poly, e_index), phi
    s = polygons[v_part][v_index]   # edge-vertex: a static vertex on a moving edge
    region = LineString([tuple(a), tuple(b)]).intersection(reachable(s, rho, phi))
    points = _segment_points(region)
    if not points:
        raise ValueError('the static vertex cannot reach the moving edge under the given uncertainty')
    return points, normal_angle(outward_normal(poly, e_index) + math.pi), 0.0


def explicit_from_geometric(data: dict[str, Any], where: Where) -> dict[str, Any]:
    """The explicit task dict equivalent to a geometric one (``where`` reports errors)."""
    where.keys(data, '', TOP_KEYS, {'task', 'moving', 'static', 'basic_contacts', 'situations'})
    polygons: dict[str, FloatArray] = {}
    moving = where.mapping(data['moving'], 'moving')
    where.keys(moving, 'moving', {'polygon'}, {'polygon'})
    polygons[MOVING] = parse_polygon(where, moving['polygon'], 'moving.polygon')
    static = where.mapping(data['static'], 'static')
    if not static:
        where.fail('static', 'expected at least one static part', static)
    for name, spec in static.items():
        where.name(name, f'static.{name}')
        if name == MOVING:
            where.fail(f'static.{name}', f"'{MOVING}' is the held part's name", name)
        spec = where.mapping(spec, f'static.{name}')
        where.keys(spec, f'static.{name}', {'polygon'}, {'polygon'})
        polygons[name] = parse_polygon(where, spec['polygon'], f'static.{name}.polygon')
    unc = where.mapping(data.get('uncertainty', {}), 'uncertainty')
    where.keys(unc, 'uncertainty', {'position', 'orientation'}, set())
    rho = where.number(unc.get('position', 0.0), 'uncertainty.position', minimum=0.0)
    phi = where.number(unc.get('orientation', 0.0), 'uncertainty.orientation', minimum=0.0)
    if phi >= math.pi / 4:
        where.fail('uncertainty.orientation', 'must be < pi/4 rad', phi)
    friction = where.number(data.get('friction', 0.0), 'friction', minimum=0.0)
    contacts_in = where.mapping(data['basic_contacts'], 'basic_contacts')
    if not contacts_in:
        where.fail('basic_contacts', 'expected at least one basic contact', contacts_in)
    contacts_out: dict[str, Any] = {}
    for name, spec in contacts_in.items():
        path = f'basic_contacts.{name}'
        where.name(name, path)
        spec = where.mapping(spec, path)
        where.keys(spec, path, CONTACT_KEYS, {'vertex', 'edge'})
        vertex = _feature(where, spec['vertex'], f'{path}.vertex', polygons)
        edge = _feature(where, spec['edge'], f'{path}.edge', polygons)
        if (vertex[0] == MOVING) == (edge[0] == MOVING):
            where.fail(path, f"one of vertex and edge must be on '{MOVING}' and the other on a static part",
                       {'vertex': list(vertex), 'edge': list(edge)})
        try:
            region, normal, spread = derive_contact(polygons, vertex, edge, rho, phi)
        except ValueError as exc:
            where.fail(path, str(exc), {'vertex': list(vertex), 'edge': list(edge)})
        contacts_out[name] = {
            'region': region, 'normal': normal,
            'friction': where.number(spec.get('friction', friction), f'{path}.friction', minimum=0.0),
            'normal_uncertainty': spread}
    out = {'task': data['task'], 'basic_contacts': contacts_out, 'situations': data['situations']}
    for key in ('frame_id', 'description'):
        if key in data:
            out[key] = data[key]
    return out


def _feature(where: Where, value: Any, path: str, polygons: dict[str, FloatArray]) -> tuple[str, int]:
    if not isinstance(value, list) or len(value) != 2:
        where.fail(path, 'expected [part, index]', value)
    part, index = value
    if part not in polygons:
        where.fail(path, f'unknown part; parts: {sorted(polygons)}', part)
    if isinstance(index, bool) or not isinstance(index, int):
        where.fail(path, 'index must be an integer', index)
    count = len(polygons[part])
    if not 0 <= index < count:
        where.fail(path, f'index out of range: {part} has {count} vertices and edges (0..{count - 1})', index)
    return part, index
