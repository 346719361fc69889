"""The configuration test: which situations can hold near a measured pose of the moving part.

A situation is *configuration-compatible* with a measured pose when one pose
within the measurement's error bound (and the task's own uncertainty of the
static parts) makes all its basic contacts hold without the parts
overlapping.  It is the feasibility test of the task file
(:mod:`.feasibility`), solved around the measured pose instead of the drawn
one.

A *situation* is the set of contacts that touch: a pose where its contacts
hold but another contact holds too is not a pose of that situation.

The pose is that of the moving part in the frame in which the static parts
are drawn (the task frame at the drawn configuration): ``(0, 0, 0)`` is the
drawn configuration, and the static parts are taken to be where they are
drawn, so the only error is the measurement's.  (The task file's own
``uncertainty`` says where the parts may meet, for the force model; it is
not used here.)  The test is conservative: the bounds it solves with contain
every pose the measurement allows (a box around the position error's disc),
so a situation that can hold is never excluded.

Poses are tested per cell of a grid (as wide as the error bound), with the
bounds widened by half a cell, and the results cached: while the part rests
or moves slowly, the test costs a dictionary look-up.  A coarser grid
(:data:`COARSE` times wider) gives a looser but still sound answer for every
pose of its larger cells: the node uses it while a pose's own cell is being
solved.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
import math
import threading
from typing import Callable, Sequence

import numpy as np

from .. import compiled
from ..geometry.cones import BoolArray, FloatArray
from .enumeration import exactly
from .feasibility import (
    BISECTIONS,
    CLEARANCE,
    EDGE_VERTEX,
    GRID,
    PARALLEL,
    SLIDE_SAMPLES,
    TOL,
    ContactGeometry,
    Scene,
    Solver,
    Uncertainty,
)
from .geometric import TaskGeometry

#: Cells kept in the cache (each a few hundred bytes).
CACHE_CELLS = 4096
#: A cell is this fraction of the error bound wide (per axis).
CELL_FRACTION = 1.0
#: Smallest cell, m and rad (a zero bound still gets a finite grid).
MIN_CELL = 1e-5
#: The coarse grid's cells are this many times wider (per axis) than the fine ones.
COARSE = 3.0


@dataclass(frozen=True)
class PlanarPose:
    """The moving part's measured pose in the plane: position (m) and yaw (rad)."""

    x: float
    y: float
    yaw: float


@dataclass(frozen=True)
class PoseBounds:
    """The measurement's own error bound."""

    position: float      #: m, on the length of the position error
    orientation: float   #: rad


def _rotation(angle: float) -> FloatArray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def solver_bounds(bounds: PoseBounds) -> Uncertainty:
    """The solver's bounds for a measurement error bound.

    A rotation about the moving part's origin, and a translation box that holds the position error's disc.
    """
    return Uncertainty(bounds.position, bounds.orientation, (0.0, 0.0))


def scene_at(geometry: TaskGeometry, pose: PlanarPose, bounds: PoseBounds,
             ) -> tuple[Scene, list[ContactGeometry]]:
    """The scene and contacts seen from the moving part at ``pose``, with the combined bounds."""
    to_moving = _rotation(-pose.yaw)
    origin = np.array([pose.x, pose.y])

    def moved(points: FloatArray) -> FloatArray:
        return np.asarray((np.asarray(points) - origin) @ to_moving.T)

    scene = geometry.scene
    static = {name: moved(poly) for name, poly in scene.static.items()}
    groups = {g: solver_bounds(bounds) for g in scene.groups}
    contacts = []
    for c in geometry.contacts.values():
        if c.kind == EDGE_VERTEX:   # a static vertex on a moving edge
            contacts.append(ContactGeometry(c.name, c.kind, c.part, moved(c.point), c.a, c.b, c.edge_normal))
        else:                       # a moving vertex on a static edge, whose normal turns with it
            contacts.append(ContactGeometry(c.name, c.kind, c.part, c.point, moved(c.a), moved(c.b),
                                            c.edge_normal - pose.yaw))
    return scene.rigidly_moved(static, groups), contacts


def _distance_to_segment(p: FloatArray, a: FloatArray, b: FloatArray) -> float:
    px, py, ax, ay, bx, by = float(p[0]), float(p[1]), float(a[0]), float(a[1]), float(b[0]), float(b[1])
    ux, uy = bx - ax, by - ay
    t = min(max(((px - ax) * ux + (py - ay) * uy) / max(ux * ux + uy * uy, 1e-300), 0.0), 1.0)
    return math.hypot(ax + t * ux - px, ay + t * uy - py)


def out_of_reach(scene: Scene, contacts: Sequence[ContactGeometry]) -> set[str]:
    """The contacts whose point is further from their edge than any pose within the bounds can close.

    Over the bounds a static point moves by at most ``sqrt(2) rho + phi r`` (``r`` its distance
    from the rotation centre), so a larger gap cannot close: a cheap, sound first cut.
    """
    far = set()
    for c in contacts:
        unc = scene.groups[scene.group_of[c.part]]
        static = [c.a, c.b] if c.kind != EDGE_VERTEX else [c.point]
        reach = math.sqrt(2.0) * unc.position + unc.orientation * max(
            math.hypot(float(p[0]) - unc.centre[0], float(p[1]) - unc.centre[1]) for p in static)
        if _distance_to_segment(c.point, c.a, c.b) > reach + 2 * TOL:
            far.add(c.name)
    return far


def compatible_at(geometry: TaskGeometry, situations: Sequence[Sequence[str]], pose: PlanarPose,
                  bounds: PoseBounds, use_compiled: bool = True) -> BoolArray:
    """``(S,)``: the configuration-compatible situations at ``pose`` (exact for these bounds).

    A situation is the set of contacts that touch, so it is compatible when a
    pose within the bounds makes its contacts hold, without overlap, with each
    of the task's other contacts more than :data:`CLEARANCE` away (a seated
    block's three-contact subsets are never alone: where they hold, the fourth
    holds too).  A situation without
    derived contacts (free, or contacts given explicitly) needs only its
    derived contacts not to hold: free is compatible unless every pose within
    the bounds has some contact touching.

    With the compiled loops (and convex parts), each situation is one call of
    :func:`..compiled.cell_solve.clear_pose_exists`, the same steps as the numpy
    solver's in one loop; ``use_compiled`` False takes the numpy solver.
    """
    scene, contacts = scene_at(geometry, pose, bounds)
    far = out_of_reach(scene, contacts)
    cell = compiled.cell_loop() if use_compiled else None
    if cell is not None:
        answer = _compiled_answer(cell, scene, contacts, far, situations)
        if answer is not None:
            return answer
    solver = Solver(scene, contacts, refine=False)
    names = list(geometry.contacts)
    out = np.ones(len(situations), dtype=bool)
    for j, members in enumerate(situations):
        derived = [m for m in members if m in geometry.contacts]
        others = [m for m in names if m not in derived and m not in far]
        if not derived:
            continue   # free: some pose within the bounds touches nothing (checked by the task file)
        out[j] = not far.intersection(derived) and solver.feasible(derived) and \
            exactly(solver, derived, others)
    return out


def _compiled_answer(cell: Callable[..., bool], scene: Scene, contacts: Sequence[ContactGeometry], far: set[str],
                     situations: Sequence[Sequence[str]]) -> BoolArray | None:
    """:func:`compatible_at` by the compiled loop, or None where a part is not convex (the numpy solver's case)."""
    arrays = {g: scene.convex_arrays(g) for g in scene.groups}
    if any(a is None for a in arrays.values()):
        return None
    index = {c.name: i for i, c in enumerate(contacts)}
    group_of = {c.name: scene.group_of[c.part] for c in contacts}
    kinds = np.array([1 if c.kind == EDGE_VERTEX else 0 for c in contacts], dtype=np.int64)
    points, starts, ends = (np.array([np.asarray(getattr(c, f), dtype=np.float64) for c in contacts],
                                     dtype=np.float64).reshape(-1, 2) for f in ('point', 'a', 'b'))
    out = np.ones(len(situations), dtype=bool)
    for j, members in enumerate(situations):
        derived = [m for m in members if m in index]
        if not derived:
            continue
        if far.intersection(derived):
            out[j] = False
            continue
        for group in sorted({group_of[m] for m in derived}):
            mine = sorted(m for m in derived if group_of[m] == group)   # the solver's order (pair, slide base)
            others = [n for n in index if n not in derived and n not in far and group_of[n] == group]
            rows = np.array([index[n] for n in mine + others], dtype=np.int64)
            clip, parts, part_start = arrays[group]   # type: ignore[misc]
            unc = scene.groups[group]
            if not cell(kinds, points, starts, ends, rows, len(mine), float(unc.position), float(unc.orientation),
                        float(unc.centre[0]), float(unc.centre[1]), parts, part_start, clip, CLEARANCE, TOL,
                        PARALLEL, GRID, BISECTIONS, SLIDE_SAMPLES):
                out[j] = False
                break
    return out


class ConfigurationTest:
    """The configuration-compatible situations of a task at measured poses, cached per pose cell."""

    def __init__(self, geometry: TaskGeometry, situations: Sequence[Sequence[str]], bounds: PoseBounds,
                 cell: tuple[float, float] | None = None) -> None:
        """The test for measurements within ``bounds``; cells (m, rad) as wide as the bounds unless given."""
        self.geometry = geometry
        self.situations = [tuple(s) for s in situations]
        self.bounds = bounds
        self.cell = cell or (max(bounds.position * CELL_FRACTION, MIN_CELL),
                             max(bounds.orientation * CELL_FRACTION, MIN_CELL))
        # Any pose of a cell is within half a cell diagonal of its centre.
        self._cell_bounds = PoseBounds(bounds.position + self.cell[0] * math.sqrt(0.5),
                                       bounds.orientation + self.cell[1] * 0.5)
        self._cache: OrderedDict[tuple[int, int, int], BoolArray] = OrderedDict()
        self._lock = threading.Lock()   #: the cache is changed by one thread at a time (a look-up needs no lock)
        self.solved = 0   #: cells solved so far (the rest were cache hits)
        self._coarse: ConfigurationTest | None = None

    @property
    def coarse(self) -> ConfigurationTest:
        """The same test on a grid :data:`COARSE` times wider: looser answers, each sound for its whole cell."""
        if self._coarse is None:
            self._coarse = ConfigurationTest(self.geometry, self.situations, self.bounds,
                                             (COARSE * self.cell[0], COARSE * self.cell[1]))
        return self._coarse

    def neighbours(self, pose: PlanarPose) -> list[PlanarPose]:
        """The centres of the 26 cells around ``pose``'s, nearest first (what the pose may move into next)."""
        q, r = self.cell
        key = self.cell_of(pose)
        out = []
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for dt in (-1, 0, 1):
                    if dx or dy or dt:
                        centre = PlanarPose((key[0] + dx) * q, (key[1] + dy) * q, (key[2] + dt) * r)
                        distance = ((centre.x - pose.x) / q) ** 2 + ((centre.y - pose.y) / q) ** 2 + \
                            ((centre.yaw - pose.yaw) / r) ** 2
                        out.append((distance, centre))
        return [c for _, c in sorted(out, key=lambda item: item[0])]
    def cell_of(self, pose: PlanarPose) -> tuple[int, int, int]:
        """The grid cell of ``pose``."""
        q, r = self.cell
        return round(pose.x / q), round(pose.y / q), round(pose.yaw / r)

    def cached(self, pose: PlanarPose) -> BoolArray | None:
        """The result for ``pose``'s cell if it has been solved, else None (never solves)."""
        return self._cache.get(self.cell_of(pose))

    def compatible(self, pose: PlanarPose) -> BoolArray:
        """``(S,)``: the configuration-compatible situations at ``pose`` (solved once per cell)."""
        key = self.cell_of(pose)
        hit = self._cache.get(key)
        if hit is not None:
            with self._lock:
                if key in self._cache:
                    self._cache.move_to_end(key)
            return hit
        q, r = self.cell
        centre = PlanarPose(key[0] * q, key[1] * q, key[2] * r)
        result = compatible_at(self.geometry, self.situations, centre, self._cell_bounds)
        result.setflags(write=False)
        with self._lock:
            self._cache[key] = result
            self.solved += 1
            if len(self._cache) > CACHE_CELLS:
                self._cache.popitem(last=False)
        return result
