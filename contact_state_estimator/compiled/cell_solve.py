"""One pose cell's configuration test for one situation, as one loop: the feasibility solver's steps, compiled.

:func:`clear_pose_exists` answers what
:func:`..tasks.configuration.compatible_at` asks of the numpy solver
(:mod:`..tasks.feasibility`, ``refine=False``) for one pose group: is there a
pose within the bounds at which the ``members`` contacts hold, the parts do
not overlap, and every other contact of the group is more than ``clearance``
away?  It takes the same steps on the same angle grid, with the same
tolerances: the lines of the contacts per angle, the most independent pair,
the roots of the first active residual (regula falsi, Illinois), the
intersection or sliding segment at each angle, the overlap of convex parts
(:func:`.inner_loops.clipped_area`, as :func:`.inner_loops.convex_overlap`), the free ends
of a partly blocked slide, and the angles at which the pair turns parallel.
Where numpy evaluates every angle and then asks whether any pose is clear,
this loop stops at the first clear pose.

Plain Python over numpy arrays, so that numba compiles it (``nogil``: a cell
solved on the worker thread leaves the interpreter to the input threads); it
also runs uncompiled, slowly (the tests compare it with the numpy solver
both ways).  Contact kinds: 0 a moving vertex on a static edge, 1 a static
vertex on a moving edge.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from . import _calling
from .inner_loops import clipped_area

VERTEX_EDGE, EDGE_VERTEX = 0, 1


def _line(kind: int, point: np.ndarray, start: np.ndarray, end: np.ndarray, cx: float, cy: float,
          cos: float, sin: float) -> tuple[float, float, float, float]:
    """(A, B - A) of the translations at which the contact holds, at the rotation (cos, sin) about c."""
    if kind == VERTEX_EDGE:   # v = c + R(a + t (b - a) - c) + delta
        ax, ay = start[0] - cx, start[1] - cy
        bx, by = end[0] - cx, end[1] - cy
        a0 = point[0] - cx - (cos * ax - sin * ay)
        a1 = point[1] - cy - (sin * ax + cos * ay)
        b0 = point[0] - cx - (cos * bx - sin * by)
        b1 = point[1] - cy - (sin * bx + cos * by)
        return a0, a1, b0 - a0, b1 - a1
    sx, sy = point[0] - cx, point[1] - cy   # c + R(s - c) + delta = p + t (q - p)
    mx, my = cx + cos * sx - sin * sy, cy + sin * sx + cos * sy
    return start[0] - mx, start[1] - my, end[0] - start[0], end[1] - start[1]


def _lines(kinds: np.ndarray, points: np.ndarray, starts: np.ndarray, ends: np.ndarray, rows: np.ndarray,
           cx: float, cy: float, theta: float, out: np.ndarray) -> None:
    """``out[m]`` = (Ax, Ay, Ux, Uy, length, Nx, Ny, d) of contact ``rows[m]`` at ``theta``."""
    cos, sin = math.cos(theta), math.sin(theta)
    for m in range(rows.shape[0]):
        r = rows[m]
        a0, a1, u0, u1 = _line(kinds[r], points[r], starts[r], ends[r], cx, cy, cos, sin)
        length = math.sqrt(u0 * u0 + u1 * u1)
        if not length > 0.0:
            length = 1.0
        n0, n1 = -u1 / length, u0 / length
        out[m, 0], out[m, 1], out[m, 2], out[m, 3] = a0, a1, u0, u1
        out[m, 4], out[m, 5], out[m, 6], out[m, 7] = length, n0, n1, n0 * a0 + n1 * a1


def _cross(lines: np.ndarray, i: int, j: int) -> float:
    return float(lines[i, 5] * lines[j, 6] - lines[i, 6] * lines[j, 5])


def _delta(lines: np.ndarray, i: int, j: int, parallel: float) -> tuple[float, float]:
    """The translation on lines i and j (NaN where they are parallel); without a pair (i < 0), A of line 0."""
    if i < 0:
        return lines[0, 0], lines[0, 1]
    a, b, c, e = lines[i, 5], lines[i, 6], lines[j, 5], lines[j, 6]
    det = a * e - b * c
    if not abs(det) > parallel:
        return math.nan, math.nan
    return (e * lines[i, 7] - b * lines[j, 7]) / det, (a * lines[j, 7] - c * lines[i, 7]) / det


def _residual(lines: np.ndarray, m: int, dx: float, dy: float) -> float:
    return float(lines[m, 5] * dx + lines[m, 6] * dy - lines[m, 7])


def _choose_pair(lines: np.ndarray, k: int, parallel: float) -> tuple[int, int]:
    """The pair at one angle: the first with the largest cross product above ``parallel``, else (-1, -1)."""
    best_i, best_j, score = -1, -1, parallel
    for i in range(k):
        for j in range(i + 1, k):
            value = abs(_cross(lines, i, j))
            if value > score:
                best_i, best_j, score = i, j, value
    return best_i, best_j


def _overlaps(parts: np.ndarray, part_start: np.ndarray, clip: np.ndarray, cx: float, cy: float, theta: float,
              dx: float, dy: float, tol: float, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether a static part of the group, at (theta, delta), overlaps the moving part more than ``tol`` deep."""
    cos, sin = math.cos(theta), math.sin(theta)
    n = clip.shape[0]
    left, right, low, high = math.inf, -math.inf, math.inf, -math.inf
    for e in range(n):
        left, right = min(left, clip[e, 0]), max(right, clip[e, 0])
        low, high = min(low, clip[e, 1]), max(high, clip[e, 1])
    for p in range(part_start.shape[0] - 1):
        k = part_start[p + 1] - part_start[p]
        x_low, x_high, y_low, y_high = math.inf, -math.inf, math.inf, -math.inf
        for j in range(k):
            x, y = parts[part_start[p] + j, 0] - cx, parts[part_start[p] + j, 1] - cy
            a[j, 0] = cx + cos * x - sin * y + dx
            a[j, 1] = cy + sin * x + cos * y + dy
            x_low, x_high = min(x_low, a[j, 0]), max(x_high, a[j, 0])
            y_low, y_high = min(y_low, a[j, 1]), max(y_high, a[j, 1])
        # the part's bounding box clear of the moving part's: no overlap (the clip would find none either)
        if x_high <= left or x_low >= right or y_high <= low or y_low >= high:
            continue
        area, length = clipped_area(clip, a, k, b)
        if 2.0 * area > tol * max(length, 1e-300):
            return True
    return False


def _clear(lines: np.ndarray, k: int, count: int, dx: float, dy: float, clearance: float) -> bool:
    """Whether every other contact (lines k..count-1) is more than ``clearance`` from holding at delta."""
    for m in range(k, count):
        a0, a1, u0, u1 = lines[m, 0], lines[m, 1], lines[m, 2], lines[m, 3]
        length2 = max(u0 * u0 + u1 * u1, 1e-300)
        t = min(max(((dx - a0) * u0 + (dy - a1) * u1) / length2, 0.0), 1.0)
        if math.hypot(dx - (a0 + t * u0), dy - (a1 + t * u1)) <= clearance:
            return False
    return True


def _clear_pose_at(kinds: np.ndarray, points: np.ndarray, starts: np.ndarray, ends: np.ndarray,
                   rows: np.ndarray, k: int, pi: int, pj: int, rho: float, cx: float, cy: float,
                   theta: float, parts: np.ndarray, part_start: np.ndarray, clip: np.ndarray, clearance: float,
                   tol: float, parallel: float, slide_samples: int, bisections: int, lines: np.ndarray,
                   a: np.ndarray, b: np.ndarray) -> bool:
    """Whether some pose at ``theta`` (the pair's intersection, or a sliding segment) is feasible and clear."""
    count = rows.shape[0]
    _lines(kinds, points, starts, ends, rows, cx, cy, theta, lines)
    if pi >= 0:
        dx, dy = _delta(lines, pi, pj, parallel)
        if not (abs(dx) <= rho + tol and abs(dy) <= rho + tol):
            return False
        for m in range(k):
            t = ((dx - lines[m, 0]) * lines[m, 2] + (dy - lines[m, 1]) * lines[m, 3]) / lines[m, 4] ** 2
            margin = tol / lines[m, 4]
            if not (t >= -margin and t <= 1.0 + margin):
                return False
        # (the clearance first: it is the cheaper test)
        return _clear(lines, k, count, dx, dy, clearance) and \
            not _overlaps(parts, part_start, clip, cx, cy, theta, dx, dy, tol, a, b)
    # All lines parallel: delta = A_0 + s U_0 over the interval of s on every segment and in the box.
    a0x, a0y, u0x, u0y, l0 = lines[0, 0], lines[0, 1], lines[0, 2], lines[0, 3], lines[0, 4]
    lo, hi = -tol / l0, 1.0 + tol / l0
    for m in range(1, k):
        base = ((a0x - lines[m, 0]) * lines[m, 2] + (a0y - lines[m, 1]) * lines[m, 3]) / lines[m, 4] ** 2
        slope = (u0x * lines[m, 2] + u0y * lines[m, 3]) / lines[m, 4] ** 2
        margin = tol / lines[m, 4]
        if abs(slope) < 1e-15:
            if not (base >= -margin and base <= 1.0 + margin):
                lo = math.inf
        else:
            s1, s2 = (-margin - base) / slope, (1.0 + margin - base) / slope
            lo, hi = max(lo, min(s1, s2)), min(hi, max(s1, s2))
    for axis in range(2):
        origin, along = (a0x, u0x) if axis == 0 else (a0y, u0y)
        if abs(along) < 1e-15:
            if not abs(origin) <= rho + tol:
                lo = math.inf
        else:
            s1, s2 = (-rho - tol - origin) / along, (rho + tol - origin) / along
            lo, hi = max(lo, min(s1, s2)), min(hi, max(s1, s2))
    if not hi >= lo:
        return False
    previous_free, previous_s = False, 0.0
    for q in range(slide_samples):
        s = lo + (hi - lo) * (q / (slide_samples - 1)) if slide_samples > 1 else lo
        free = not _overlaps(parts, part_start, clip, cx, cy, theta, a0x + s * u0x, a0y + s * u0y, tol, a, b)
        if free and _clear(lines, k, count, a0x + s * u0x, a0y + s * u0y, clearance):
            return True
        if q > 0 and free != previous_free:   # the free part ends between the samples: find its end
            good, bad = (s, previous_s) if free else (previous_s, s)
            for _ in range(bisections // 2):
                mid = 0.5 * (good + bad)
                if _overlaps(parts, part_start, clip, cx, cy, theta, a0x + mid * u0x, a0y + mid * u0y, tol, a, b):
                    bad = mid
                else:
                    good = mid
            if _clear(lines, k, count, a0x + good * u0x, a0y + good * u0y, clearance):
                return True
        previous_free, previous_s = free, s
    return False


def _residual_at(kinds: np.ndarray, points: np.ndarray, starts: np.ndarray, ends: np.ndarray, rows: np.ndarray,
                 pi: int, pj: int, m: int, cx: float, cy: float, theta: float, parallel: float,
                 lines: np.ndarray) -> float:
    _lines(kinds, points, starts, ends, rows, cx, cy, theta, lines)
    dx, dy = _delta(lines, pi, pj, parallel)
    return _residual(lines, m, dx, dy)


def _sign(x: float) -> float:
    return math.nan if x != x else (1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0))


def clear_pose_exists(kinds: np.ndarray, points: np.ndarray, starts: np.ndarray, ends: np.ndarray,
                      rows: np.ndarray, k: int, rho: float, phi: float, cx: float, cy: float, parts: np.ndarray,
                      part_start: np.ndarray, clip: np.ndarray, clearance: float, tol: float, parallel: float,
                      grid_size: int, bisections: int, slide_samples: int) -> bool:
    """Whether the first ``k`` of the contacts ``rows`` hold at a pose within the bounds, overlap-free, the rest clear.

    ``kinds``, ``points``, ``starts``, ``ends``: every contact of the cell's scene (the fields of
    :class:`..tasks.feasibility.ContactGeometry`, kind 0 or 1).  ``rows``: the situation's contacts of one
    pose group first, then the group's other contacts that can reach.  ``parts``: the group's static
    polygons, convex, one after another (polygon p is ``parts[part_start[p]:part_start[p + 1]]``).
    ``clip``: the moving polygon, convex and counter-clockwise.  ``rho``, ``phi``, ``(cx, cy)``: the bounds.
    """
    count = rows.shape[0]
    size = part_start.shape[0]
    largest = 0
    for p in range(size - 1):
        largest = max(largest, part_start[p + 1] - part_start[p])
    a = np.empty((largest + clip.shape[0] + 1, 2))
    b = np.empty((largest + clip.shape[0] + 1, 2))
    lines = np.empty((max(count, 1), 8))
    n = grid_size if phi > 0.0 else 1
    grid = np.linspace(-phi, phi, n) if phi > 0.0 else np.zeros(1)
    table = np.empty((n, max(count, 1), 8))
    for t in range(n):
        _lines(kinds, points, starts, ends, rows, cx, cy, grid[t], table[t])
    # The pair that stays furthest from parallel over the grid (else the one that gets furthest).
    pi, pj = -1, -1
    fi, fj = -1, -1
    score, fallback = parallel, parallel
    for i in range(k):
        for j in range(i + 1, k):
            low, high = math.inf, -math.inf
            for t in range(n):
                value = abs(_cross(table[t], i, j))
                low, high = min(low, value), max(high, value)
            if low > score:
                pi, pj, score = i, j, low
            if high > fallback:
                fi, fj, fallback = i, j, high
    if pi < 0:
        pi, pj = fi, fj
    # The residuals of the other lines on the grid; the active ones must vanish (isolated angles).
    residual = np.empty((n, max(k, 1)))
    first = -1
    actives = np.zeros(max(k, 1), dtype=np.bool_)
    for m in range(k):
        if m == pi or m == pj or (pi < 0 and m == 0):
            continue
        worst = 0.0
        for t in range(n):
            dx, dy = _delta(table[t], pi, pj, parallel)
            residual[t, m] = _residual(table[t], m, dx, dy)
            value = abs(residual[t, m])
            if value != value:
                worst = math.nan
                break
            worst = max(worst, value)
        if worst > tol:
            actives[m] = True
            if first < 0:
                first = m
    thetas = np.empty(2 * n + 2)
    count_thetas = 0
    if first >= 0:
        for t in range(n):
            if abs(residual[t, first]) <= tol:
                thetas[count_thetas] = grid[t]
                count_thetas += 1
        for t in range(n - 1):
            if not _sign(residual[t, first]) * _sign(residual[t + 1, first]) < 0.0:
                continue
            lo, hi = grid[t], grid[t + 1]
            f_lo, f_hi = residual[t, first], residual[t + 1, first]
            side = 0
            for _ in range(bisections):
                x = hi - f_hi * (hi - lo) / (f_hi - f_lo) if f_hi != f_lo else math.nan
                if not (x == x and x > lo and x < hi):
                    x = 0.5 * (lo + hi)
                value = _residual_at(kinds, points, starts, ends, rows, pi, pj, first, cx, cy, x, parallel, lines)
                left = _sign(value) == _sign(f_lo)
                if left:
                    if side == 1:
                        f_hi = 0.5 * f_hi
                    lo, f_lo, side = x, value, 1
                else:
                    if side == -1:
                        f_lo = 0.5 * f_lo
                    hi, f_hi, side = x, value, -1
                if value == 0.0 or hi - lo <= 4e-16 * max(abs(hi), 1e-300):
                    break
            thetas[count_thetas] = lo if abs(f_lo) <= abs(f_hi) else hi
            count_thetas += 1
        # Keep the angles at which every active residual vanishes.
        kept = 0
        for q in range(count_thetas):
            _lines(kinds, points, starts, ends, rows, cx, cy, thetas[q], lines)
            dx, dy = _delta(lines, pi, pj, parallel)
            ok = True
            for m in range(k):
                if actives[m] and not abs(_residual(lines, m, dx, dy)) <= tol:
                    ok = False
                    break
            if ok:
                thetas[kept] = thetas[q]
                kept += 1
        count_thetas = kept
    else:
        for t in range(n):
            thetas[t] = grid[t]
        count_thetas = n
    for q in range(count_thetas):
        if _clear_pose_at(kinds, points, starts, ends, rows, k, pi, pj, rho, cx, cy, thetas[q], parts, part_start,
                          clip, clearance, tol, parallel, slide_samples, bisections, lines, a, b):
            return True
    # Where the pair turns parallel its intersection is undefined: those angles, each with its own pair.
    if pi < 0:
        return False
    specials = np.empty(2 * n)
    count_specials = 0
    for t in range(n):
        if abs(_cross(table[t], pi, pj)) <= parallel:
            specials[count_specials] = grid[t]
            count_specials += 1
    for t in range(n - 1):
        c0, c1 = _cross(table[t], pi, pj), _cross(table[t + 1], pi, pj)
        if not _sign(c0) * _sign(c1) < 0.0:
            continue
        lo, hi, f_lo = grid[t], grid[t + 1], c0
        for _ in range(bisections):
            mid = 0.5 * (lo + hi)
            _lines(kinds, points, starts, ends, rows, cx, cy, mid, lines)
            value = _cross(lines, pi, pj)
            if _sign(value) == _sign(f_lo):
                lo, f_lo = mid, value
            else:
                hi = mid
        specials[count_specials] = 0.5 * (lo + hi)
        count_specials += 1
    for q in range(count_specials):
        theta = specials[q]
        _lines(kinds, points, starts, ends, rows, cx, cy, theta, lines)
        si, sj = _choose_pair(lines, k, parallel)
        dx, dy = _delta(lines, si, sj, parallel)
        rejected = False
        for m in range(k):
            if m == si or m == sj or (si < 0 and m == 0):
                continue
            if abs(_residual(lines, m, dx, dy)) > tol:
                rejected = True
                break
        if not rejected and _clear_pose_at(kinds, points, starts, ends, rows, k, si, sj, rho, cx, cy, theta, parts,
                                           part_start, clip, clearance, tol, parallel, slide_samples, bisections,
                                           lines, a, b):
            return True
    return False


#: The helpers, in the order they are compiled (each may call those before it).
_HELPERS = ('clipped_area', '_line', '_lines', '_cross', '_delta', '_residual', '_choose_pair', '_overlaps', '_clear',
            '_sign', '_clear_pose_at', '_residual_at')


def compile_with(njit: Callable[..., Any], signature: Any) -> Any:
    """:func:`clear_pose_exists` compiled for ``signature`` by ``njit`` (``numba.njit``), its helpers bound.

    Compiled ``nogil`` and cached on disk; the helpers are compiled with it, for the types it calls them with.
    """
    bound: dict[str, Any] = {}
    for name in _HELPERS:
        bound[name] = njit(cache=True, nogil=True)(_calling(globals()[name], **bound))
    try:
        return njit(signature, cache=True, nogil=True)(_calling(clear_pose_exists, **bound))
    except RuntimeError:   # no writable cache directory: compile for this process only
        bound = {}
        for name in _HELPERS:
            bound[name] = njit(nogil=True)(_calling(globals()[name], **bound))
        return njit(signature, nogil=True)(_calling(clear_pose_exists, **bound))
