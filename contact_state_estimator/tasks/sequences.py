"""Labelled assembly sequences with ground truth, made from a geometric task's own model.

A *chain* scripts the situations the moving part goes through, each for a
while (for the corner task: from free space to seated, by several routes).
For each segment the generator picks a pose at which exactly the segment's
contacts hold (the feasibility solver's poses within the task's bounds,
choosing the one that keeps the other contacts furthest away; free space is a
pose clear of every static part).  Then, sample by sample:

- **wrench**: each contact of the segment pushes the moving part at its actual
  contact point, along the actual normal of the touching edge at that pose,
  turned within its friction cone, with a magnitude that varies slowly; the
  sum is the physical reaction wrench (task frame, torque about O);
- **sensor noise**: uniform within ``noise`` times the preset's epsilon;
- **outliers**: rare samples with ``outlier_size`` times epsilon of noise;
- **near-zero force**: in some contact segments a short pause where the
  forces shrink to almost nothing (the robot eases off);
- **pose stream**: the moving part's pose in the static parts' drawn frame
  (what the node's ``pose`` topic carries), at its own rate, with noise
  within ``pose_noise`` times the pose bound.

Everything is seeded, so a sequence is reproducible from its chain and seed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Sequence

import numpy as np

from ..errors import TaskError
from ..geometry.cones import FloatArray
from .configuration import PoseBounds
from .enumeration import holds
from .feasibility import EDGE_VERTEX, ContactGeometry, Scene, Solver, Uncertainty
from .geometric import SHARED
from .task import Task

#: The ATI Mini45 preset's epsilon (config/sensors/ati_mini45_si_145_5.yaml).
MINI45_EPS = (0.0625, 0.0625, 0.000665)

#: Scripted chains for the corner task (config/tasks/block_in_corner.yaml): (situation, seconds).
CORNER_CHAINS: dict[str, list[tuple[str, float]]] = {
    'via_v1': [('free', 0.4), ('v1_on_floor', 0.6), ('bottom_on_floor', 0.6), ('seated', 0.8)],
    'via_v2': [('free', 0.4), ('v2_on_floor', 0.6), ('bottom_on_floor', 0.6), ('seated', 0.8)],
    'via_wall': [('free', 0.4), ('v1_on_wall', 0.6), ('left_edge_on_wall', 0.6), ('seated', 0.8)],
    'via_step': [('free', 0.4), ('v1_on_floor', 0.5), ('leaning_on_step', 0.6), ('seated', 0.8)],
}


@dataclass(frozen=True)
class SequenceSettings:
    """How a sequence is sampled and disturbed."""

    rate: float = 1000.0                       #: wrench samples per second
    pose_rate: float = 250.0                   #: poses per second
    eps: tuple[float, float, float] = MINI45_EPS
    noise: float = 0.8                         #: sensor noise half-width, fraction of eps
    force: tuple[float, float] = (1.0, 4.0)    #: N, range of each contact's mean force
    outlier_rate: float = 0.002                #: share of samples that are outliers
    outlier_size: float = 20.0                 #: their noise, times eps
    pause: float = 0.04                        #: s, a near-zero-force pause in about half the contact segments
    pause_scale: float = 0.01                  #: the forces' scale during a pause
    pose_bounds: PoseBounds = PoseBounds(0.001, 0.01)
    pose_noise: float = 0.8                    #: pose noise, fraction of the pose bound
    free_clearance: float = 0.01               #: m, gap of every contact in free space
    reach: float = 0.015                       #: m, how far a segment may be from the drawn pose (see below)


@dataclass
class LabelledSequence:
    """A generated sequence: samples with their true situation, and the pose stream."""

    names: list[str]                 #: the task's situations
    stamps: FloatArray               #: (N,) s
    wrenches: FloatArray             #: (N, 3) task frame, noise included
    truth: np.ndarray                #: (N,) index of the true situation
    pose_stamps: FloatArray          #: (M,) s
    poses: FloatArray                #: (M, 3) x, y, yaw of the moving part, noise included
    segments: list[tuple[float, float, str]] = field(default_factory=list)   #: (start, end, situation)
    outliers: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))   #: (N,)


def _gap(contact: ContactGeometry, theta: float, delta: FloatArray, centre: FloatArray) -> float:
    """Distance between the contact's point and its edge at the pose (static points moved)."""
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[c, -s], [s, c]])

    def moved(p: FloatArray) -> FloatArray:
        return np.asarray(centre + rot @ (np.asarray(p) - centre) + delta)

    if contact.kind == EDGE_VERTEX:
        point, a, b = moved(contact.point), np.asarray(contact.a), np.asarray(contact.b)
    else:
        point, a, b = np.asarray(contact.point), moved(contact.a), moved(contact.b)
    ab = b - a
    t = float(np.clip(np.dot(point - a, ab) / max(float(np.dot(ab, ab)), 1e-300), 0.0, 1.0))
    return float(np.hypot(*(a + t * ab - point)))


class SequenceGenerator:
    """Sequences of one geometric task (one pose group: the static parts move together)."""

    def __init__(self, task: Task, settings: SequenceSettings | None = None) -> None:
        if task.geometry is None:
            raise TaskError(f'{task.name}: sequences need a geometric task file (the parts)')
        if set(task.geometry.scene.groups) != {SHARED} and len(task.geometry.scene.groups) != 1:
            raise TaskError(f'{task.name}: sequences need the static parts to share one pose')
        self.task = task
        self.settings = settings or SequenceSettings()
        self.geometry = task.geometry
        self.solver = Solver(task.geometry.scene, list(task.geometry.contacts.values()))
        self.unc = next(iter(task.geometry.scene.groups.values()))
        # A vertex-edge contact's wrenches depend on the angle only, so its situations may sit further
        # away (a block on the floor, far from the wall); a static vertex on a moving edge touches it
        # where the translation puts it, so those stay within the task's bounds.
        scene = task.geometry.scene
        wide = {g: Uncertainty(max(u.position, self.settings.reach), u.orientation, u.centre)
                for g, u in scene.groups.items()}
        self.wide = Solver(Scene(scene.moving, scene.static, wide, scene.group_of),
                           list(task.geometry.contacts.values()))
        self.friction = {c.name: c.friction for c in task.contacts}

    def segment_pose(self, members: Sequence[str], rng: np.random.Generator) -> tuple[float, FloatArray]:
        """A pose (theta, delta) where exactly ``members`` hold, the others as far away as possible."""
        others = [c for c in self.geometry.contacts.values() if c.name not in members]
        centre = np.asarray(self.unc.centre)
        if not members:
            return self._free_pose(centre)
        vertex_edge = all(self.geometry.contacts[m].kind != EDGE_VERTEX for m in members)
        solver = self.wide if vertex_edge else self.solver
        poses = next(iter(solver.poses(list(members)).values()))
        ok = poses.free_mask.copy()
        for c in others:
            ok &= ~holds(c, self.unc, poses.thetas, poses.deltas)
        if not ok.any():
            raise TaskError(f'{self.task.name}: no pose has exactly the contacts {list(members)}')
        index = np.flatnonzero(ok)
        gaps = np.array([min([_gap(c, float(poses.thetas[i]), poses.deltas[i], centre) for c in others] or [1.0])
                         for i in index])
        best = index[gaps >= 0.8 * gaps.max()]   # among the clearest, one at random
        k = int(rng.choice(best))
        return float(poses.thetas[k]), poses.deltas[k].copy()

    def _free_pose(self, centre: FloatArray) -> tuple[float, FloatArray]:
        """Static parts moved away (the moving part lifted clear), every contact at least free_clearance off."""
        distance = 1.5 * self.settings.free_clearance
        for scale in (1.0, 2.0, 4.0, 8.0):
            for angle in np.linspace(-math.pi, math.pi, 36, endpoint=False):
                delta = scale * distance * np.array([math.cos(angle), math.sin(angle)])
                if min(_gap(c, 0.0, delta, centre) for c in self.geometry.contacts.values()) < \
                        self.settings.free_clearance:
                    continue
                if not self.geometry.scene.overlaps(SHARED if SHARED in self.geometry.scene.groups else
                                                    next(iter(self.geometry.scene.groups)),
                                                    np.zeros(1), delta[None, :])[0]:
                    return 0.0, delta
        raise TaskError(f'{self.task.name}: found no pose clear of the static parts')

    def _contact_frame(self, c: ContactGeometry, theta: float, delta: FloatArray) -> tuple[FloatArray, float]:
        """(contact point, direction of the force on the moving part) at the pose."""
        centre = np.asarray(self.unc.centre)
        if c.kind == EDGE_VERTEX:
            cs, sn = math.cos(theta), math.sin(theta)
            point = centre + np.array([[cs, -sn], [sn, cs]]) @ (np.asarray(c.point) - centre) + delta
            return point, c.edge_normal
        return np.asarray(c.point), c.edge_normal + theta

    def pose_of(self, theta: float, delta: FloatArray) -> tuple[float, float, float]:
        """The moving part's pose (x, y, yaw) in the drawn frame, for static parts at (theta, delta)."""
        centre = np.asarray(self.unc.centre)
        cs, sn = math.cos(theta), math.sin(theta)
        rot = np.array([[cs, -sn], [sn, cs]])
        shift = centre - rot @ centre + delta            # drawn point s is at rot s + shift (moving frame)
        origin = -(rot.T @ shift)                        # the moving origin in the drawn frame
        return float(origin[0]), float(origin[1]), -theta

    def generate(self, chain: Sequence[tuple[str, float]], seed: int) -> LabelledSequence:
        """The sequence of ``chain`` ((situation, seconds) in order), reproducible from ``seed``."""
        s = self.settings
        rng = np.random.default_rng(seed)
        names = self.task.situation_names
        eps = np.asarray(s.eps)
        stamps, wrenches, truth, poses, segments = [], [], [], [], []
        t0 = 0.0
        dt, pose_dt = 1.0 / s.rate, 1.0 / s.pose_rate
        pose_bound = np.array([s.pose_bounds.position / math.sqrt(2)] * 2 + [s.pose_bounds.orientation])
        for situation, seconds in chain:
            if situation not in names:
                raise TaskError(f'{self.task.name}: no situation {situation!r}')
            members = self.task.situations[names.index(situation)].contacts
            theta, delta = self.segment_pose(members, rng)
            n = max(1, int(round(seconds * s.rate)))
            t = t0 + np.arange(n) * dt
            total = np.zeros((n, 3))
            scale = np.ones(n)
            if members and rng.uniform() < 0.5:
                start = rng.uniform(0.2, 0.7) * seconds
                scale[(t - t0 >= start) & (t - t0 < start + s.pause)] = s.pause_scale
            for name in members:
                c = self.geometry.contacts[name]
                point, normal = self._contact_frame(c, theta, delta)
                half = 0.95 * math.atan(self.friction[name])
                mean = rng.uniform(*s.force)
                magnitude = mean * (1 + 0.3 * np.sin(2 * math.pi * (t - t0) / rng.uniform(0.2, 0.6)
                                                     + rng.uniform(0, 2 * math.pi))) * scale
                angle = normal + half * np.sin(2 * math.pi * (t - t0) / rng.uniform(0.3, 0.9)
                                               + rng.uniform(0, 2 * math.pi))
                fx, fy = magnitude * np.cos(angle), magnitude * np.sin(angle)
                total += np.stack([fx, fy, point[0] * fy - point[1] * fx], axis=1)
            stamps.append(t)
            wrenches.append(total)
            truth.append(np.full(n, names.index(situation)))
            segments.append((t0, t0 + n * dt, situation))
            poses.append(np.array(self.pose_of(theta, delta)))
            t0 += n * dt
        # One pose clock over the whole sequence; each pose is its segment's, plus noise.
        pose_t = np.arange(0.0, t0 - 1e-12, pose_dt)
        starts = np.array([a for a, _, _ in segments])
        exact = np.vstack(poses)[np.searchsorted(starts, pose_t + 1e-12, side='right') - 1]
        noisy = exact + rng.uniform(-1, 1, exact.shape) * pose_bound * s.pose_noise
        all_w = np.vstack(wrenches)
        noise = rng.uniform(-1, 1, all_w.shape) * eps * s.noise
        outliers = rng.uniform(size=len(all_w)) < s.outlier_rate
        noise[outliers] = rng.uniform(-1, 1, (int(outliers.sum()), 3)) * eps * s.outlier_size
        return LabelledSequence(names, np.concatenate(stamps), all_w + noise, np.concatenate(truth),
                                pose_t, noisy, segments, outliers)
