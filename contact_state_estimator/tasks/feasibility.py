"""Where the parts can be: the relative poses at which a set of basic contacts holds, without penetration.

The task frame is the moving part's.  A static part's actual pose is its
drawn one rotated by ``theta`` about a centre ``c`` and translated by
``delta``: a drawn point ``s`` is at ``c + R(theta) (s - c) + delta``, with
``|theta| <= phi`` and ``|delta_x|, |delta_y| <= rho``.

- A **vertex-edge** contact (moving vertex ``v`` on static edge ``a -> b``)
  holds when ``v = c + R(theta)(a + t (b - a) - c) + delta`` for some
  ``t`` in [0, 1].
- An **edge-vertex** contact (static vertex ``s`` on moving edge ``p -> q``)
  holds when ``c + R(theta)(s - c) + delta = p + t (q - p)``.

For a fixed ``theta`` each contact asks ``delta`` to lie on a segment of the
``delta`` plane, so the method is: contact constraints solved in ``theta``,
then intervals in ``delta``.

1. For each ``theta`` of a grid over ``[-phi, phi]``, the contacts' lines are
   intersected: two independent lines fix ``delta``; if all are parallel,
   ``delta`` slides along one line.  The other lines give signed
   *consistency residuals* of ``theta``.
2. With residuals, the feasible ``theta`` are isolated: the roots of the
   residuals (sign changes on the grid, refined by bisection), at which all
   residuals must vanish.  Without, ``theta`` ranges over intervals, whose
   ends are refined by bisection.
3. At each candidate pose the point (or the sliding segment, sampled) must
   lie within every contact's segment and the translation box, and the parts
   must not overlap: the intersection area of the moving polygon with every
   static part of the same pose group must be below a sliver of depth
   :data:`TOL` along its perimeter.

Everything is exact up to :data:`TOL` (0.1 um) in position and 1e-12 rad in
the refined angles; the only sampling is along a sliding segment (9 points)
for the overlap test, and the grid that brackets the roots.

Static parts share one pose unless a part has an ``uncertainty`` of its own:
it then forms its own group with an independent pose.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations
import math
from typing import Callable, Mapping, Sequence

import numpy as np
import shapely
from shapely.geometry import Polygon

from .. import compiled
from ..geometry.cones import FloatArray

#: Positions within this distance count as touching (m); overlaps deeper than this are refused.
TOL = 1e-7
#: A contact whose gap is below this counts as touching (m): a pose where another contact is a few
#: micrometres off is the same situation for any force sensor, so "exactly these contacts" needs the
#: others further away than this.
CLEARANCE = 1e-5
#: Angle samples over [-phi, phi] that bracket roots and interval ends.
GRID = 121
#: Bisection steps when refining a root or an interval end.
BISECTIONS = 50
#: Points sampled along a sliding segment for the overlap test.
SLIDE_SAMPLES = 9
#: Candidates checked for overlap at a time when only existence is asked.
FIRST_CHUNK = 16
#: Lines whose unit normals' cross product is below this count as parallel.
PARALLEL = 1e-9
VERTEX_EDGE, EDGE_VERTEX = 'vertex_edge', 'edge_vertex'


@dataclass(frozen=True)
class Uncertainty:
    """The bounds on a static part's pose relative to the moving part."""

    position: float = 0.0                      #: rho, m, on each axis
    orientation: float = 0.0                   #: phi, rad
    centre: tuple[float, float] = (0.0, 0.0)   #: c, the rotation centre, task frame

    def scaled(self, factor: float) -> Uncertainty:
        """The same bounds times ``factor`` (the orientation kept below pi/2)."""
        return Uncertainty(self.position * factor, min(self.orientation * factor, math.pi / 2 - 1e-6),
                           self.centre)


@dataclass(frozen=True)
class ContactGeometry:
    """One basic contact between the moving part and a static part."""

    name: str
    kind: str             #: VERTEX_EDGE or EDGE_VERTEX
    part: str             #: the static part
    point: FloatArray     #: VERTEX_EDGE: the moving vertex v; EDGE_VERTEX: the static vertex s (drawn)
    a: FloatArray         #: VERTEX_EDGE: the static edge's start (drawn); EDGE_VERTEX: the moving edge's start
    b: FloatArray         #: ... and end
    edge_normal: float    #: VERTEX_EDGE: outward normal of the drawn static edge; EDGE_VERTEX: inward
                          #: normal of the moving edge (the direction of the force on the moving part)


@dataclass(frozen=True)
class Scene:
    """The parts: the moving polygon, the static polygons, and each static part's pose group."""

    moving: FloatArray
    static: Mapping[str, FloatArray]
    groups: Mapping[str, Uncertainty]     #: group name -> its bounds
    group_of: Mapping[str, str]           #: static part -> group name
    check_overlap: bool = True            #: False: the paper's per-contact view (each contact on its own)
    #: Filled in by :meth:`rigidly_moved` (what stays the same when the static parts move), else computed here.
    _derived: tuple[Polygon, FloatArray | None, dict[str, bool]] | None = field(default=None, repr=False,
                                                                                compare=False)

    def __post_init__(self) -> None:
        if self._derived is None:
            # Convex parts (the usual case) are clipped by the compiled loop, where it is there: 10-50x shapely's
            # vectorised intersection on a few hundred poses.  The moving polygon, counter-clockwise, is the clip.
            moving = np.asarray(self.moving, dtype=np.float64)
            ccw = moving if _signed_area(moving) > 0 else moving[::-1]
            object.__setattr__(self, '_derived', (
                Polygon(self.moving), np.ascontiguousarray(ccw) if _convex(moving) else None,
                {name: _convex(np.asarray(p, dtype=np.float64)) for name, p in self.static.items()}))

    @property
    def _moving_poly(self) -> Polygon:
        assert self._derived is not None
        return self._derived[0]

    @property
    def _clip(self) -> FloatArray | None:
        """The moving polygon, counter-clockwise, if it is convex (the compiled clip), else None."""
        assert self._derived is not None
        return self._derived[1]

    @property
    def _convex(self) -> dict[str, bool]:
        """Static part -> whether it is convex."""
        assert self._derived is not None
        return self._derived[2]

    def rigidly_moved(self, static: Mapping[str, FloatArray], groups: Mapping[str, Uncertainty]) -> Scene:
        """The same parts, each static one moved rigidly to ``static`` (so still convex or not), with ``groups``."""
        return Scene(self.moving, static, groups, dict(self.group_of), self.check_overlap, self._derived)

    def convex_arrays(self, group: str) -> tuple[FloatArray, FloatArray, np.ndarray] | None:
        """(clip, parts, part_start) for :mod:`..compiled.cell_solve`, or None if a part of ``group`` is not convex.

        ``clip``: the moving polygon, counter-clockwise; ``parts``: the group's static polygons one after
        another, polygon p being ``parts[part_start[p]:part_start[p + 1]]``.
        """
        clip = self._clip
        members = self.parts_of(group)
        if clip is None or not all(self._convex[p] for p in members):
            return None
        polygons = [np.asarray(self.static[p], dtype=np.float64).reshape(-1, 2) for p in members]
        start = np.cumsum([0] + [len(p) for p in polygons]).astype(np.int64)
        parts = np.ascontiguousarray(np.vstack(polygons)) if polygons else np.zeros((0, 2))
        return clip, parts, start

    def without_overlap(self) -> Scene:
        """The same scene, with the parts free to overlap (contacts considered one by one)."""
        return Scene(self.moving, self.static, self.groups, self.group_of, check_overlap=False)

    def parts_of(self, group: str) -> list[str]:
        """The static parts that move together in ``group``."""
        return [p for p, g in self.group_of.items() if g == group]

    def overlaps(self, group: str, thetas: FloatArray, deltas: FloatArray, only: str | None = None) -> np.ndarray:
        """(N,) True where some static part of ``group`` (or just ``only``), at pose i, overlaps the moving part.

        An overlap counts when it is more than :data:`TOL` deep on average (twice its area over its
        perimeter): thinner slivers are the parts touching, up to rounding.
        """
        unc = self.groups[group]
        c = np.asarray(unc.centre)
        out = np.zeros(len(thetas), dtype=bool)
        if not len(thetas) or not self.check_overlap:
            return out
        rot = _rotations(thetas)
        loops = compiled.loops()
        clip = self._clip
        for part in [only] if only is not None else self.parts_of(group):
            pts = np.asarray(self.static[part])
            moved = c + np.einsum('nij,mj->nmi', rot, pts - c) + deltas[:, None, :]
            if loops is not None and loops.convex_overlap is not None and clip is not None \
                    and self._convex[part]:
                area, perimeter = loops.convex_overlap(clip, np.ascontiguousarray(moved, dtype=np.float64))
            else:
                common = shapely.intersection(self._moving_poly, shapely.polygons(moved))
                area, perimeter = shapely.area(common), shapely.length(common)
            out |= 2 * area > TOL * np.maximum(perimeter, 1e-300)
        return out


def _signed_area(points: FloatArray) -> float:
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _convex(points: FloatArray) -> bool:
    """Whether a simple polygon is convex (every turn the same way; straight runs allowed)."""
    d = np.roll(points, -1, axis=0) - points
    turns = d[:, 0] * np.roll(d[:, 1], -1) - d[:, 1] * np.roll(d[:, 0], -1)
    return bool(np.all(turns >= -1e-15) or np.all(turns <= 1e-15))


def _rotations(thetas: FloatArray) -> FloatArray:
    c, s = np.cos(thetas), np.sin(thetas)
    rot = np.empty((*np.shape(thetas), 2, 2))
    rot[..., 0, 0], rot[..., 0, 1], rot[..., 1, 0], rot[..., 1, 1] = c, -s, s, c
    return rot


def contact_segments(contact: ContactGeometry, unc: Uncertainty, thetas: FloatArray) -> tuple[FloatArray, ...]:
    """(A, B): for each theta, the segment of translations delta at which the contact holds (t = 0, 1)."""
    rot = _rotations(thetas)
    c = np.asarray(unc.centre)

    def moved(p: FloatArray) -> FloatArray:
        return np.asarray(np.einsum('nij,j->ni', rot, np.asarray(p) - c))

    if contact.kind == VERTEX_EDGE:      # v = c + R(a + t (b - a) - c) + delta
        v = np.asarray(contact.point)
        return v - c - moved(contact.a), v - c - moved(contact.b)
    s_moved = c + moved(contact.point)    # c + R(s - c) + delta = p + t (q - p)
    return np.asarray(contact.a) - s_moved, np.asarray(contact.b) - s_moved


@dataclass
class PoseSet:
    """Feasible poses of one group for one set of contacts: samples, and what they imply."""

    thetas: FloatArray                   #: (N,) angles of the feasible samples
    deltas: FloatArray                   #: (N, 2) translations
    params: dict[str, FloatArray]        #: contact -> (N,) its t at each sample
    isolated: bool = False               #: theta is fixed by the contacts (a root), not free in an interval
    free: np.ndarray | None = None       #: (N,) the sample itself is free of overlap (else only its angle)

    @property
    def free_mask(self) -> np.ndarray:
        """(N,) True for the samples that are themselves overlap-free poses."""
        return self.free if self.free is not None else np.ones(len(self.thetas), dtype=bool)

    @property
    def feasible(self) -> bool:
        """True when some pose exists."""
        return len(self.thetas) > 0

    def theta_range(self) -> tuple[float, float]:
        """The range of theta over the feasible poses."""
        return float(self.thetas.min()), float(self.thetas.max())

    def param_range(self, name: str) -> tuple[float, float]:
        """The range of a contact's segment parameter t over the feasible poses."""
        values = self.params[name]
        return float(values.min()), float(values.max())


class _Lines:
    """The contacts' lines at each theta: unit normals n, offsets d, segment ends, directions."""

    def __init__(self, contacts: Sequence[ContactGeometry], unc: Uncertainty, thetas: FloatArray) -> None:
        self.names = [c.name for c in contacts]
        ends = [contact_segments(c, unc, thetas) for c in contacts]
        self.A = np.stack([a for a, _ in ends], 1)                  # (T, k, 2)
        self.U = np.stack([b - a for a, b in ends], 1)              # (T, k, 2) directions
        length = np.linalg.norm(self.U, axis=-1)                    # (T, k)
        self.length = np.where(length > 0, length, 1.0)
        self.N = np.stack([-self.U[..., 1], self.U[..., 0]], -1) / self.length[..., None]
        self.d = np.einsum('tki,tki->tk', self.N, self.A)

    def params_of(self, delta: FloatArray) -> FloatArray:
        """(T, k): each contact's t at the translations ``delta`` (T, 2)."""
        return np.asarray(np.einsum('tki,tki->tk', delta[:, None, :] - self.A, self.U) / self.length ** 2)


def _pair(lines: _Lines) -> tuple[int, int] | None:
    """The two most independent lines (one pair for every theta), or None if all are parallel everywhere.

    Preferred: the pair that stays furthest from parallel over the grid.  A pair that turns parallel
    somewhere is used if no other is independent: at those angles delta is undetermined (NaN, so
    infeasible there: a set of measure zero).
    """
    k = len(lines.names)
    best, score, fallback, fallback_score = None, PARALLEL, None, PARALLEL
    for i, j in combinations(range(k), 2):
        cross = np.abs(lines.N[:, i, 0] * lines.N[:, j, 1] - lines.N[:, i, 1] * lines.N[:, j, 0])
        if float(cross.min()) > score:
            best, score = (i, j), float(cross.min())
        if float(cross.max()) > fallback_score:
            fallback, fallback_score = (i, j), float(cross.max())
    return best if best is not None else fallback


def _residuals(lines: _Lines, pair: tuple[int, int] | None) -> tuple[FloatArray, FloatArray]:
    """(delta (T, 2) on the base line(s), residuals (T, k) of every line at that delta)."""
    if pair is not None:
        i, j = pair
        (a, b), (c, e) = lines.N[:, i].T, lines.N[:, j].T           # [a b; c e] delta = [d_i; d_j]
        det = a * e - b * c
        det = np.where(np.abs(det) > PARALLEL, det, np.nan)
        delta = np.stack([(e * lines.d[:, i] - b * lines.d[:, j]) / det,
                          (a * lines.d[:, j] - c * lines.d[:, i]) / det], -1)
    else:
        delta = lines.A[:, 0].copy()                                # a point of line 0 (slides along it)
    residual = np.einsum('tki,ti->tk', lines.N, delta) - lines.d
    return delta, residual


def _slide_interval(lines: _Lines, box: float) -> tuple[FloatArray, FloatArray]:
    """All lines parallel: the interval of s with delta = A_0 + s U_0 on every segment and in the box."""
    a0, u0 = lines.A[:, 0], lines.U[:, 0]
    lo = np.zeros(len(a0)) - TOL / lines.length[:, 0]
    hi = np.ones(len(a0)) + TOL / lines.length[:, 0]
    for m in range(1, len(lines.names)):
        # t_m(s) = ((a0 + s u0 - A_m) . U_m) / |U_m|^2, linear in s
        base = np.einsum('ti,ti->t', a0 - lines.A[:, m], lines.U[:, m]) / lines.length[:, m] ** 2
        slope = np.einsum('ti,ti->t', u0, lines.U[:, m]) / lines.length[:, m] ** 2
        margin = TOL / lines.length[:, m]
        with np.errstate(divide='ignore', invalid='ignore'):
            s1, s2 = (-margin - base) / slope, (1 + margin - base) / slope
        flat = np.abs(slope) < 1e-15
        within = (base >= -margin) & (base <= 1 + margin)
        lo = np.where(flat, np.where(within, lo, np.inf), np.maximum(lo, np.minimum(s1, s2)))
        hi = np.where(flat, hi, np.minimum(hi, np.maximum(s1, s2)))
    for axis in (0, 1):
        with np.errstate(divide='ignore', invalid='ignore'):
            s1, s2 = (-box - TOL - a0[:, axis]) / u0[:, axis], (box + TOL - a0[:, axis]) / u0[:, axis]
        flat = np.abs(u0[:, axis]) < 1e-15
        inside = np.abs(a0[:, axis]) <= box + TOL
        lo = np.where(flat, np.where(inside, lo, np.inf), np.maximum(lo, np.minimum(s1, s2)))
        hi = np.where(flat, hi, np.minimum(hi, np.maximum(s1, s2)))
    return lo, hi


class Solver:
    """Feasibility of sets of basic contacts in one scene (memoised per group and contact set)."""

    def __init__(self, scene: Scene, contacts: Sequence[ContactGeometry], refine: bool = True,
                 first: bool = False) -> None:
        """A solver for ``contacts`` in ``scene``.

        ``refine``: find the exact ends of feasible angle intervals (needed for
        the ranges a contact spans, not for whether a pose exists).  ``first``:
        stop at the first feasible poses found (enough to know that one exists).
        """
        self.scene = scene
        self.refine = refine
        self.first = first
        self.contacts = {c.name: c for c in contacts}
        self._memo: dict[tuple[str, frozenset[str], float], PoseSet] = {}

    def group_of(self, name: str) -> str:
        """The pose group of a contact (its static part's)."""
        return self.scene.group_of[self.contacts[name].part]

    def feasible(self, names: Sequence[str], scale: float = 1.0) -> bool:
        """Whether one pose (per group) makes all the named contacts hold without overlap."""
        return all(p.feasible for p in self.poses(names, scale).values())

    def poses(self, names: Sequence[str], scale: float = 1.0) -> dict[str, PoseSet]:
        """Per pose group: the feasible poses of that group's contacts among ``names``."""
        by_group: dict[str, list[str]] = {}
        for name in names:
            by_group.setdefault(self.group_of(name), []).append(name)
        return {g: self._group_poses(g, frozenset(members), scale) for g, members in by_group.items()}

    def _group_poses(self, group: str, members: frozenset[str], scale: float) -> PoseSet:
        key = (group, members, scale)
        if key not in self._memo:
            unc = self.scene.groups[group].scaled(scale) if scale != 1.0 else self.scene.groups[group]
            self._memo[key] = solve(self.scene, group, [self.contacts[n] for n in sorted(members)], unc,
                                    self.refine, self.first)
        return self._memo[key]


def solve(scene: Scene, group: str, contacts: Sequence[ContactGeometry], unc: Uncertainty,
          refine: bool = True, first: bool = False) -> PoseSet:
    """The feasible poses of ``group`` at which all ``contacts`` hold (see the module's method).

    ``refine`` False skips the bisection of interval ends (step 2's second case): the poses found
    on the grid already show that a pose exists.  ``first`` keeps only the first chunk of feasible
    poses found.
    """
    names = [c.name for c in contacts]
    phi = unc.orientation
    grid = np.linspace(-phi, phi, GRID) if phi > 0 else np.zeros(1)
    lines = _Lines(contacts, unc, grid)
    pair = _pair(lines) if len(contacts) >= 2 else None
    _, residual = _residuals(lines, pair) if contacts else (None, np.zeros((len(grid), 0)))
    extra = [m for m in range(len(contacts)) if pair is None or m not in pair]
    if pair is None:
        extra = extra[1:]   # line 0 is the base of the slide
    active = [m for m in extra if float(np.abs(residual[:, m]).max()) > TOL]   # the others always hold
    if active:
        thetas = _roots(contacts, unc, grid, residual, pair, active)
        isolated = True
    else:
        thetas = grid
        isolated = False
    poses = _poses_at(scene, group, contacts, unc, thetas, pair, names, first=first)
    if refine and not isolated and poses.feasible and phi > 0:
        poses = _refine_ends(scene, group, contacts, unc, grid, pair, names, poses)
    # Where the chosen pair turns parallel, its intersection is undefined: solve those angles apart.
    special = [_solve_single(scene, group, contacts, unc, theta, names) for theta in _parallel_angles(
        contacts, unc, grid, lines, pair)]
    special = [s for s in special if s.feasible]
    if special:
        poses = _merge([poses, *special], names)
        isolated = isolated and True
    poses.isolated = isolated
    return poses


def _merge(sets: Sequence[PoseSet], names: list[str]) -> PoseSet:
    return PoseSet(np.concatenate([s.thetas for s in sets]), np.vstack([s.deltas for s in sets]),
                   {n: np.concatenate([s.params[n] for s in sets]) for n in names},
                   free=np.concatenate([s.free_mask for s in sets]))


def _cross(lines: _Lines, pair: tuple[int, int]) -> FloatArray:
    i, j = pair
    return np.asarray(lines.N[:, i, 0] * lines.N[:, j, 1] - lines.N[:, i, 1] * lines.N[:, j, 0])


def _parallel_angles(contacts: Sequence[ContactGeometry], unc: Uncertainty, grid: FloatArray, lines: _Lines,
                     pair: tuple[int, int] | None) -> list[float]:
    """The angles at which the pair's lines are parallel (grid zeros and refined sign changes)."""
    if pair is None:
        return []
    cross = _cross(lines, pair)
    out = [float(t) for t, v in zip(grid, cross) if abs(v) <= PARALLEL]
    for k in np.flatnonzero(np.sign(cross[:-1]) * np.sign(cross[1:]) < 0):
        lo, hi, f_lo = float(grid[k]), float(grid[k + 1]), cross[k]
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            value = _cross(_Lines(contacts, unc, np.array([mid])), pair)[0]
            if np.sign(value) == np.sign(f_lo):
                lo, f_lo = mid, value
            else:
                hi = mid
        out.append(0.5 * (lo + hi))
    return out


def _solve_single(scene: Scene, group: str, contacts: Sequence[ContactGeometry], unc: Uncertainty,
                  theta: float, names: list[str]) -> PoseSet:
    """The feasible poses at one angle, choosing the pair (or the slide) for that angle alone."""
    at = np.array([theta])
    lines = _Lines(contacts, unc, at)
    pair = _pair(lines)
    _, residual = _residuals(lines, pair)
    others = [m for m in range(len(contacts)) if pair is None or m not in pair]
    if pair is None:
        others = others[1:]
    if any(abs(float(residual[0, m])) > TOL for m in others):
        return PoseSet(np.zeros(0), np.zeros((0, 2)), {n: np.zeros(0) for n in names})
    return _poses_at(scene, group, contacts, unc, at, pair, names)


def _roots(contacts: Sequence[ContactGeometry], unc: Uncertainty, grid: FloatArray, residual: FloatArray,
           pair: tuple[int, int] | None, active: list[int]) -> FloatArray:
    """The angles at which every active residual vanishes (roots of the first, checked on the others)."""
    first = active[0]
    r = residual[:, first]
    candidates: list[float] = [float(t) for t, v in zip(grid, r) if abs(v) <= TOL]
    brackets = np.flatnonzero(np.sign(r[:-1]) * np.sign(r[1:]) < 0)
    if len(brackets):   # every bracket at once, by regula falsi (Illinois): one evaluation per step for all
        lo, hi = grid[brackets].astype(np.float64), grid[brackets + 1].astype(np.float64)
        f_lo, f_hi = r[brackets].astype(np.float64), r[brackets + 1].astype(np.float64)
        side = np.zeros(len(lo), dtype=np.int64)   # which end was kept last: -1 lo, 1 hi
        for _ in range(BISECTIONS):
            with np.errstate(invalid='ignore', divide='ignore'):
                x = hi - f_hi * (hi - lo) / (f_hi - f_lo)
            x = np.where(np.isfinite(x) & (x > lo) & (x < hi), x, 0.5 * (lo + hi))
            value = _residuals(_Lines(contacts, unc, x), pair)[1][:, first]
            left = np.sign(value) == np.sign(f_lo)   # the root is in [x, hi]
            f_hi = np.where(left & (side == 1), 0.5 * f_hi, f_hi)    # Illinois: halve the end kept twice
            f_lo = np.where(~left & (side == -1), 0.5 * f_lo, f_lo)
            lo, f_lo = np.where(left, x, lo), np.where(left, value, f_lo)
            hi, f_hi = np.where(left, hi, x), np.where(left, f_hi, value)
            side = np.where(left, 1, -1)
            if np.all((value == 0.0) | (hi - lo <= 4e-16 * np.maximum(np.abs(hi), 1e-300))):
                break   # (to the last bits, as the bisection it replaced)
        candidates += np.where(np.abs(f_lo) <= np.abs(f_hi), lo, hi).tolist()
    if not candidates:
        return np.zeros(0)
    thetas = np.array(candidates)
    _, res = _residuals(_Lines(contacts, unc, thetas), pair)
    keep = np.all(np.abs(res[:, active]) <= TOL, axis=1)
    return np.array(sorted(set(thetas[keep].tolist())))


def _residual_at(contacts: Sequence[ContactGeometry], unc: Uncertainty, theta: float,
                 pair: tuple[int, int] | None, m: int) -> float:
    lines = _Lines(contacts, unc, np.array([theta]))
    _, res = _residuals(lines, pair)
    return float(res[0, m])


def _free(scene: Scene, group: str, thetas: FloatArray, deltas: FloatArray, ok: np.ndarray,
          first: bool) -> np.ndarray:
    """``ok`` narrowed to the candidates free of overlap.

    All of them, or (``first``) those of the first chunk of candidates that has
    one: existence is all that caller needs.
    """
    if not first:
        out = ok.copy()
        if out.any():
            out[out] = ~scene.overlaps(group, thetas[out], deltas[out])
        return out
    out = np.zeros_like(ok)
    candidates = np.flatnonzero(ok)
    for start in range(0, len(candidates), FIRST_CHUNK):
        chunk = candidates[start:start + FIRST_CHUNK]
        free = ~scene.overlaps(group, thetas[chunk], deltas[chunk])
        if free.any():
            out[chunk[free]] = True
            break
    return out


def _poses_at(scene: Scene, group: str, contacts: Sequence[ContactGeometry], unc: Uncertainty,
              thetas: FloatArray, pair: tuple[int, int] | None, names: list[str], first: bool = False) -> PoseSet:
    """The feasible samples among ``thetas``: each theta's delta (or sliding segment), checked.

    ``first``: stop at the first chunk of candidates with a feasible one (and find no slide ends).
    """
    rho = unc.position
    empty = PoseSet(np.zeros(0), np.zeros((0, 2)), {n: np.zeros(0) for n in names})
    if not len(thetas):
        return empty
    if not contacts:   # no contact: the drawn pose (the scene is checked to be overlap-free there)
        return PoseSet(np.zeros(1), np.zeros((1, 2)), {})
    lines = _Lines(contacts, unc, thetas)
    if pair is not None:
        delta, _ = _residuals(lines, pair)
        params = lines.params_of(delta)
        margin = TOL / lines.length
        with np.errstate(invalid='ignore'):
            ok = np.all((params >= -margin) & (params <= 1 + margin), axis=1)
            ok &= np.all(np.abs(delta) <= rho + TOL, axis=1)
        t_all, d_all, p_all = thetas, delta, params
    else:
        lo, hi = _slide_interval(lines, rho)
        slide = hi >= lo
        fractions = np.linspace(0.0, 1.0, SLIDE_SAMPLES)
        lo, hi = np.where(slide, lo, 0.0), np.where(slide, hi, 0.0)
        s = lo[:, None] + (hi - lo)[:, None] * fractions[None, :]                  # (T, S)
        d_all = (lines.A[:, 0][:, None, :] + s[..., None] * lines.U[:, 0][:, None, :]).reshape(-1, 2)
        t_all = np.repeat(thetas, SLIDE_SAMPLES)
        rep = _Lines(contacts, unc, t_all)
        p_all = rep.params_of(d_all)
        ok = _free(scene, group, t_all, d_all, np.repeat(slide, SLIDE_SAMPLES), first)
        # Where a slide is partly free of overlap, find the ends of its free part by bisection.
        free = ok.reshape(-1, SLIDE_SAMPLES)
        rows, cols = np.nonzero(free[:, :-1] != free[:, 1:])
        if first and ok.any():
            rows = cols = np.zeros(0, dtype=int)
        ends_theta, ends_delta = [], []
        if len(rows):
            good = np.where(free[rows, cols], s[rows, cols], s[rows, cols + 1])
            bad = np.where(free[rows, cols], s[rows, cols + 1], s[rows, cols])
            a0, u0 = lines.A[rows, 0], lines.U[rows, 0]
            for _ in range(BISECTIONS // 2):
                mid = 0.5 * (good + bad)
                hit = scene.overlaps(group, thetas[rows], a0 + mid[:, None] * u0)
                good, bad = np.where(hit, good, mid), np.where(hit, mid, bad)
            ends_theta, ends_delta = [thetas[rows]], [a0 + good[:, None] * u0]
        keep_theta = np.concatenate([t_all[ok], *ends_theta])
        keep_delta = np.vstack([d_all[ok], *ends_delta])
        if not len(keep_theta):
            return empty
        params = _Lines(contacts, unc, keep_theta).params_of(keep_delta)
        return PoseSet(keep_theta, keep_delta, {n: params[:, i] for i, n in enumerate(names)})
    ok = _free(scene, group, t_all, d_all, ok, first)
    if not ok.any():
        return empty
    return PoseSet(t_all[ok], d_all[ok], {n: p_all[ok, i] for i, n in enumerate(names)})


def _refine_ends(scene: Scene, group: str, contacts: Sequence[ContactGeometry], unc: Uncertainty,
                 grid: FloatArray, pair: tuple[int, int] | None, names: list[str], poses: PoseSet) -> PoseSet:
    """Add the ends of the feasible theta intervals, found by bisection between grid points."""
    feasible_theta = set(np.round(poses.thetas, 15).tolist())
    inside = np.array([round(float(t), 15) in feasible_theta for t in grid])
    ends = np.flatnonzero(inside[:-1] != inside[1:])
    if not len(ends):
        return poses
    good = np.where(inside[ends], grid[ends], grid[ends + 1]).astype(np.float64)
    bad = np.where(inside[ends], grid[ends + 1], grid[ends]).astype(np.float64)

    def feasible_at(thetas: FloatArray) -> np.ndarray:   # (each angle's answer is its own: see _poses_at)
        if not contacts:
            return np.ones(len(thetas), dtype=bool)
        return np.isin(thetas, _poses_at(scene, group, contacts, unc, thetas, pair, names).thetas)

    ends_found = bisect(feasible_at, good, bad, BISECTIONS)
    # one end a call, as before: a slide's samples then come in the same order (each angle's, then its ends)
    extra = [_poses_at(scene, group, contacts, unc, np.array([t]), pair, names) for t in ends_found]
    return _merge([poses, *extra], names)


#: Bisection levels looked at in one call of the test: 2**LEVELS - 1 points a bracket.
LEVELS = 5


def bisect(holds: Callable[[FloatArray], np.ndarray], good: FloatArray, bad: FloatArray, steps: int) -> FloatArray:
    """Each bracket's ``good`` end after ``steps`` bisection steps (``holds(mid)``: the mid becomes good).

    The same numbers as the plain loop ``mid = 0.5 * (good + bad); good, bad = (mid, bad) if holds(mid)
    else (good, mid)``, step for step, when ``holds`` answers each point on its own.  It asks
    :data:`LEVELS` steps at a time: every mid the next levels could reach, in one vectorised call,
    then follows the answers down the tree.  It stops once every bracket is down to adjacent floats
    (the steps after change nothing).
    """
    good, bad = np.array(good, dtype=np.float64), np.array(bad, dtype=np.float64)
    done = 0
    while done < steps and len(good):
        levels = min(LEVELS, steps - done)
        # The tree of brackets (good end, bad end), breadth first: node k's children are 2k+1 (its mid held)
        # and 2k+2 (it did not).
        good_at, bad_at = np.empty((len(good), 2 ** levels - 1)), np.empty((len(good), 2 ** levels - 1))
        good_at[:, 0], bad_at[:, 0] = good, bad
        for k in range(2 ** (levels - 1) - 1):
            mid = 0.5 * (good_at[:, k] + bad_at[:, k])
            good_at[:, 2 * k + 1], bad_at[:, 2 * k + 1] = mid, bad_at[:, k]
            good_at[:, 2 * k + 2], bad_at[:, 2 * k + 2] = good_at[:, k], mid
        mids = 0.5 * (good_at + bad_at)
        answers = holds(mids.ravel()).reshape(mids.shape)
        node = np.zeros(len(good), dtype=np.int64)
        rows = np.arange(len(good))
        for _ in range(levels):
            held = answers[rows, node]
            good = np.where(held, mids[rows, node], good)
            bad = np.where(held, bad, mids[rows, node])
            node = np.where(held, 2 * node + 1, 2 * node + 2)
        done += levels
        mid = 0.5 * (good + bad)
        if np.all((mid == good) | (mid == bad)):
            break
    return good


Pose = tuple[float, float, float]   #: (theta, dx, dy)


def needed(solver: Solver, names: Sequence[str], largest: float = 200.0) -> tuple[float, dict[str, Pose]] | None:
    """The smallest factor on the bounds that makes ``names`` feasible, and a pose (theta, dx, dy) per group.

    None when even ``largest`` times the bounds is not enough (or the bounds are zero).
    """
    if solver.feasible(names, largest) is False:
        return None
    lo, hi = 1.0, largest
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        if solver.feasible(names, mid):
            hi = mid
        else:
            lo = mid
    poses = solver.poses(names, hi)
    example = {}
    for group, p in poses.items():
        k = int(np.argmin(np.abs(p.thetas) + np.abs(p.deltas).sum(axis=1) * 1e-3))
        example[group] = (float(p.thetas[k]), float(p.deltas[k, 0]), float(p.deltas[k, 1]))
    return hi, example
