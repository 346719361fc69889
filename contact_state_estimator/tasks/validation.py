"""Validation helpers shared by the task-file readers: errors name file, key and value."""

from __future__ import annotations

import math
from typing import Any, NoReturn

import numpy as np
from shapely.geometry import Polygon

from ..errors import TaskError, shown

#: Coordinates are in metres and must lie within +-this (a part larger than 2 km is a unit mistake).
COORDINATE_MAX = 1e3
#: Angles (rad) must lie within +-this: 90 is surely degrees.
ANGLE_MAX = 4 * math.pi
#: Longest task, contact or situation name.
NAME_MAX = 200
#: Points closer than this (m) are one point (a region or polygon may not repeat one).
POINT_TOL = 1e-12


#: Most convex cones the domains of a task may need (each costs a hull and a few axes).
MAX_CONES = 20_000


class Where:
    """The file being read, for error messages."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, path: str, what: str, value: Any = None, show: bool = True) -> NoReturn:
        """Raise TaskError: file, key path, what is wrong, and the value."""
        text = f' (got {shown(value)})' if show else ''
        path = path if path.isprintable() else repr(path)   # a key with a line break stays on one line
        raise TaskError(f'{self.source}: {path}: {what}{text}')

    def mapping(self, value: Any, path: str) -> dict[Any, Any]:
        """``value`` if it is a mapping."""
        if not isinstance(value, dict):
            self.fail(path, 'expected a mapping', value)
        return value

    def keys(self, value: dict[Any, Any], path: str, allowed: set[str], required: set[str]) -> None:
        """Refuse unknown keys and missing required ones."""
        for key in value:
            if key not in allowed:
                self.fail(f'{path}.{key}' if path else str(key),
                          f'unknown key; expected one of {sorted(allowed)}', key)
        for key in sorted(required - set(value)):
            self.fail(f'{path}.{key}' if path else key, 'missing required key', show=False)

    def name(self, value: Any, path: str) -> str:
        """``value`` if it is a non-empty string."""
        if not isinstance(value, str) or not value.strip():
            self.fail(path, 'expected a non-empty name', value)
        if not value.isprintable() or len(value) > NAME_MAX:
            self.fail(path, f'a name must be printable text (no line breaks or tabs) of at most {NAME_MAX} '
                      'characters', value)
        return value

    def number(self, value: Any, path: str, minimum: float | None = None,
               maximum: float | None = None) -> float:
        """``value`` as a finite float, within ``[minimum, maximum]`` where given."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(path, 'expected a number', value)
        try:
            number = float(value)
        except OverflowError:   # an integer with hundreds of digits
            self.fail(path, 'expected a finite number', f'{str(value)[:20]}... ({len(str(value))} digits)',
                      show=True)
        if not math.isfinite(number):
            self.fail(path, 'expected a finite number', value)
        if minimum is not None and number < minimum:
            self.fail(path, f'must be >= {minimum:g}', value)
        if maximum is not None and number > maximum:
            self.fail(path, f'must be <= {maximum:g}', value)
        return number


def parse_point(where: Where, value: Any, path: str) -> list[float]:
    """A point [x, y] of two finite numbers within +-COORDINATE_MAX (m)."""
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        where.fail(path, 'expected a point [x, y]', value)
    return [where.number(v, f'{path}[{i}]', -COORDINATE_MAX, COORDINATE_MAX) for i, v in enumerate(value)]


def parse_points(where: Where, value: Any, path: str) -> np.ndarray:
    """A non-empty list of distinct points [[x, y], ...]."""
    if not isinstance(value, (list, tuple)) or not value:
        where.fail(path, 'expected a list of 1 or more points [[x, y], ...]', value)
    pts = np.array([parse_point(where, p, f'{path}[{i}]') for i, p in enumerate(value)])
    for i in range(len(pts)):
        for j in range(i):
            if np.array_equal(pts[i], pts[j]):
                where.fail(f'{path}[{i}]', f'repeats point {j}', value[i])
    return pts


def check_simple(where: Where, pts: np.ndarray, value: Any, path: str) -> Polygon:
    """The polygon of ``pts`` (3 or more points), if it has area and does not cross itself."""
    if len(pts) < 3:
        where.fail(path, 'a polygon needs at least 3 points', value)
    if np.linalg.matrix_rank(pts - pts[0]) < 2:
        where.fail(path, 'polygon has zero area (all points on one line)', value)
    polygon = Polygon(pts)
    if not polygon.exterior.is_simple or not polygon.is_valid:
        where.fail(path, 'polygon is self-intersecting', value)
    return polygon


def parse_polygon(where: Where, value: Any, path: str) -> np.ndarray:
    """A simple polygon (convex or not), vertex order kept as given."""
    pts = parse_points(where, value, path)
    check_simple(where, pts, value, path)
    return pts
