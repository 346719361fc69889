"""Labelled wrench sequences from an independent physical model, made to be hard for a tracker.

Independent of the package's feasibility code and of its own sequence generator
(``contact_state_estimator.tasks.sequences``): joint poses come from
``physical.Model`` (bounded least squares on the contact equations, shapely for
overlaps), and a segment's true situation is what touches at its pose, checked
here by the gaps of every contact.  Per sample:

- each touching contact pushes at its actual point, along the actual normal
  turned within its friction cone, with a magnitude that varies slowly; some
  contacts carry small forces (a few times the least force the box shows);
- sensor noise is uniform within ``noise`` times epsilon; ``outlier_rate`` of
  the samples (0.5-1 %) are glitches of 5-40 times epsilon;
- the chain is a random walk over the situations that a pose of the model
  holds exactly: it breaks contacts as often as it makes them (two or more at
  once too), dwells 100-300 ms in each, and goes through stretches of free
  motion with noise only;
- the pose stream (the moving part in the static parts' drawn frame, with
  noise within the node's pose bounds) can be kept or dropped.

Everything is seeded: a sequence is reproducible from its task, seed and settings.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import functools
import math
from pathlib import Path
import zlib

import numpy as np
from physical import Model
import yaml

ROOT = Path(__file__).resolve().parents[1]
#: The evaluation's tasks: geometric task files shipped with the package.
TASK_FILES = {name: ROOT / 'config' / 'tasks' / f'{name}.yaml'
              for name in ('block_in_corner', 'peg_in_hole', 'block_on_slope')}
#: The resolution box of the evaluation (N, N, N*m), as a new user's first try.
EPS = (0.1, 0.1, 0.002)
#: A contact touches when its gap is below this (m); a pose is a segment's when every other gap exceeds CLEAR.
TOUCH, CLEAR = 1e-7, 2e-4


@dataclass(frozen=True)
class Settings:
    """How a sequence is sampled and disturbed."""

    rate: float = 1000.0               #: wrench samples per second
    pose_rate: float = 500.0           #: poses per second
    eps: tuple[float, float, float] = EPS
    noise: float = 0.9                 #: noise half-width, a fraction of eps
    force: tuple[float, float] = (0.5, 5.0)   #: N, a contact's mean force
    small: float = 0.25                #: share of the contacts that carry small forces
    small_force: tuple[float, float] = (3.0, 8.0)   #: a small force's mean, times the least force the box shows
    outlier_rate: tuple[float, float] = (0.005, 0.01)
    dwell: tuple[float, float] = (0.1, 0.3)   #: s, time in a segment
    free: tuple[float, float] = (0.15, 0.4)   #: s, a stretch of free motion
    segments: int = 16                 #: segments in a chain (free stretches included)
    pose_noise: tuple[float, float] = (0.0008, 0.008)   #: m, rad: noise within the node's default bounds
    attempts: int = 24                 #: the sampler's random starts per situation (after a first 8)


@dataclass
class Sequence:
    """A labelled sequence of one task."""

    task: str
    names: list[str]                 #: the task's situations
    stamps: np.ndarray               #: (N,) s
    wrenches: np.ndarray             #: (N, 3) task frame
    truth: np.ndarray                #: (N,) situation index
    pose_stamps: np.ndarray          #: (M,) s
    poses: np.ndarray                #: (M, 3) x, y, yaw of the moving part in the drawn frame
    outliers: np.ndarray             #: (N,) bool
    segments: list[tuple[float, float, str]] = field(default_factory=list)

    def without_poses(self) -> Sequence:
        """The same samples, with no pose stream."""
        return Sequence(self.task, self.names, self.stamps, self.wrenches, self.truth, np.zeros(0),
                        np.zeros((0, 3)), self.outliers, self.segments)


def _distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = float(np.clip(np.dot(p - a, ab) / max(float(np.dot(ab, ab)), 1e-300), 0.0, 1.0))
    return float(np.hypot(*(a + t * ab - p)))


class Generator:
    """Sequences of one geometric task file (its static parts moving together)."""

    def __init__(self, name: str, settings: Settings | None = None) -> None:
        self.name = name
        self.data = yaml.safe_load(TASK_FILES[name].read_text())
        self.settings = settings or Settings()
        self.model = Model(self.data)
        self.situations = {k: tuple(v) for k, v in self.data['situations'].items()}
        self.names = list(self.situations)
        part = next(iter(self.model.parts.values()))
        self.centre = part.centre

    def gap(self, contact: str, theta: float, delta: np.ndarray) -> float:
        """The distance between a contact's point and its edge, static parts at (theta, delta)."""
        c = self.model.contacts[contact]
        p = self.model.parts[c.part]
        if c.kind == 'vertex_edge':
            return _distance(c.point, *(self.model.place(p, theta, delta, np.array([c.a, c.b]))))
        return _distance(self.model.place(p, theta, delta, c.point[None, :])[0], c.a, c.b)

    def touching(self, theta: float, delta: np.ndarray) -> frozenset[str]:
        """The contacts that touch at a pose."""
        return frozenset(n for n in self.model.contacts if self.gap(n, theta, delta) <= 1e-6)

    @functools.cache   # noqa: B019 - a generator lives as long as its run
    def exact_poses(self, situation: str) -> list[tuple[float, np.ndarray]]:
        """Poses at which exactly the situation's contacts touch (the others at least CLEAR away)."""
        members = self.situations[situation]
        if not members:
            return self._free_poses()
        rng = np.random.default_rng(zlib.crc32(f'{self.name}:{situation}'.encode()))
        others = [n for n in self.model.contacts if n not in members]
        exact: list[tuple[float, np.ndarray]] = []
        # A few starts first (most situations have many poses), then the full count for the hard ones.
        for attempts in (8, self.settings.attempts):
            found = self.model.poses(list(members), rng, attempts=attempts)
            exact += [(t, d) for t, d in found if all(self.gap(o, t, d) > CLEAR for o in others)]
            if len(exact) >= 3:
                break
        return exact

    def _free_poses(self) -> list[tuple[float, np.ndarray]]:
        """Poses with every gap over 0.3 mm and no overlap: the drawn one, and offsets up to 6 mm."""
        out = []
        for distance in (0.0, 0.0003, 0.001, 0.003, 0.006):
            for angle in np.linspace(0, 2 * math.pi, 1 if distance == 0 else 12, endpoint=False):
                delta = distance * np.array([math.cos(angle), math.sin(angle)])
                if all(self.gap(n, 0.0, delta) > 0.0003 for n in self.model.contacts) and \
                        self.model.overlap_free('', 0.0, delta):
                    out.append((0.0, delta))
        if not out:
            raise RuntimeError(f'{self.name}: no free pose found')
        return out

    def reachable(self) -> list[str]:
        """The situations with an exact pose (those a chain can visit)."""
        return [n for n in self.names if self.exact_poses(n)]

    def chain(self, rng: np.random.Generator) -> list[tuple[str, float]]:
        """A random walk: break or make contacts with equal chances (several at once too), free stretches."""
        s = self.settings
        usable = self.reachable()
        sets = {n: frozenset(self.situations[n]) for n in usable}
        free = next(n for n in usable if not sets[n])
        current, out = free, [(free, float(rng.uniform(*s.free)))]
        while len(out) < s.segments:
            below = [n for n in usable if sets[n] < sets[current]]
            above = [n for n in usable if sets[n] > sets[current]]
            options = below if below and (not above or rng.uniform() < 0.5) else above
            # any subset or superset: one contact or several at once, a change of k contacts 1/k as likely
            weights = np.array([1.0 / len(sets[n] ^ sets[current]) for n in options])
            current = options[int(rng.choice(len(options), p=weights / weights.sum()))]
            out.append((current, float(rng.uniform(*(s.free if current == free else s.dwell)))))
        return out

    def generate(self, seed: int, chain: list[tuple[str, float]] | None = None) -> Sequence:
        """One sequence from ``seed``: its chain (random, or the one given), poses, wrenches and pose stream."""
        s = self.settings
        rng = np.random.default_rng(seed)
        eps = np.asarray(s.eps)
        stamps, wrenches, truth, pose_rows, segments = [], [], [], [], []
        t0 = 0.0
        for situation, seconds in (self.chain(rng) if chain is None else chain):
            candidates = self.exact_poses(situation)
            theta, delta = candidates[int(rng.integers(len(candidates)))]
            assert self.touching(theta, delta) == frozenset(self.situations[situation]), situation
            n = max(1, int(round(seconds * s.rate)))
            t = np.arange(n) / s.rate
            total = np.zeros((n, 3))
            for name in self.situations[situation]:
                total += self._push(name, theta, delta, t, rng, eps)
            stamps.append(t0 + t)
            wrenches.append(total)
            truth.append(np.full(n, self.names.index(situation)))
            segments.append((t0, t0 + n / s.rate, situation))
            pose_rows.append(self._moving_pose(theta, delta))
            t0 += n / s.rate
        all_w = np.vstack(wrenches)
        noise = rng.uniform(-1, 1, all_w.shape) * eps * s.noise
        outliers = rng.uniform(size=len(all_w)) < rng.uniform(*s.outlier_rate)
        noise[outliers] = rng.uniform(-1, 1, (int(outliers.sum()), 3)) * eps * rng.uniform(5, 40, (int(outliers.sum()), 1))
        pose_t = np.arange(0.0, t0 - 1e-12, 1.0 / s.pose_rate)
        starts = np.array([a for a, _, _ in segments])
        exact = np.vstack(pose_rows)[np.searchsorted(starts, pose_t + 1e-12, side='right') - 1]
        bound = np.array([s.pose_noise[0] / math.sqrt(2)] * 2 + [s.pose_noise[1]])
        poses = exact + rng.uniform(-1, 1, exact.shape) * bound
        return Sequence(self.name, self.names, np.concatenate(stamps), all_w + noise, np.concatenate(truth), pose_t,
                        poses, outliers, segments)

    def _push(self, name: str, theta: float, delta: np.ndarray, t: np.ndarray, rng: np.random.Generator,
              eps: np.ndarray) -> np.ndarray:
        """(n, 3): one contact's reaction wrenches over a segment: actual point, a direction in the actual cone."""
        c = self.model.contacts[name]
        point, normal = self.model.contact_frame(c, theta, delta)
        half = 0.95 * math.atan(c.friction)
        unit = np.array([math.cos(normal), math.sin(normal), point[0] * math.sin(normal) - point[1] * math.cos(normal)])
        least = 1.0 / float(np.max(np.abs(unit) / eps))   # the force at which the wrench leaves the box
        mean = (rng.uniform(*self.settings.small_force) * least if rng.uniform() < self.settings.small
                else rng.uniform(*self.settings.force))
        magnitude = mean * (1 + 0.3 * np.sin(2 * math.pi * t / rng.uniform(0.1, 0.4) + rng.uniform(0, 2 * math.pi)))
        angle = normal + half * np.sin(2 * math.pi * t / rng.uniform(0.15, 0.5) + rng.uniform(0, 2 * math.pi))
        fx, fy = magnitude * np.cos(angle), magnitude * np.sin(angle)
        return np.stack([fx, fy, point[0] * fy - point[1] * fx], axis=1)

    def _moving_pose(self, theta: float, delta: np.ndarray) -> np.ndarray:
        """The moving part's (x, y, yaw) in the drawn frame, static parts at (theta, delta) in the moving one.

        A drawn point p is at q = c + R(theta)(p - c) + delta in the moving frame, so the moving origin is
        at p0 = c - R(theta)^T (c + delta) in the drawn frame, turned by -theta.
        """
        cs, sn = math.cos(theta), math.sin(theta)
        rot = np.array([[cs, -sn], [sn, cs]])
        origin = self.centre - rot.T @ (self.centre + delta)
        return np.array([origin[0], origin[1], -theta])
