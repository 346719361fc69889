"""Wrenches drawn from a situation's own model (for demos, tests, benchmarks)."""

from __future__ import annotations

from itertools import combinations
import math
from typing import Sequence

import numpy as np

from ..geometry.cones import FloatArray
from ..geometry.contact import BasicContact
from .task import Situation, Task


def sample_point(rng: np.random.Generator, region: FloatArray) -> FloatArray:
    """A random point of a point, segment or convex polygon."""
    weights = rng.dirichlet(np.ones(len(region)))
    return np.asarray(weights @ region)


def sample_wrench(
    rng: np.random.Generator, contacts: Sequence[BasicContact],
    magnitude: tuple[float, float] = (0.2, 5.0),
) -> FloatArray:
    """Sum of one model wrench per contact (each at a random point and direction)."""
    total = np.zeros(3)
    for contact in contacts:
        lo, hi = contact.direction_range
        total += contact.wrench(sample_point(rng, contact.region), rng.uniform(lo, hi),
                                rng.uniform(*magnitude))
    return total


def labelled_samples(
    rng: np.random.Generator, task: Task, eps: FloatArray, per_situation: int,
    magnitude: tuple[float, float] = (0.5, 8.0),
) -> list[tuple[str, FloatArray]]:
    """``per_situation`` noisy model wrenches of every situation, in file order.

    Each is a model wrench plus uniform noise within ``eps``, so the true
    situation is always among the compatible ones.
    """
    out = []
    for j, situation in enumerate(task.situations):
        contacts = task.contacts_of(j)   # a situation's own contacts, where it has them
        for _ in range(per_situation):
            noise = rng.uniform(-1.0, 1.0, 3) * np.asarray(eps)
            out.append((situation.name, sample_wrench(rng, contacts, magnitude) + noise))
    return out


# Seeded random tasks covering the awkward cases (tests and benchmarks).
KINDS = ('point', 'segment', 'triangle', 'quad', 'around_origin', 'at_origin', 'ray')


def random_region(rng: np.random.Generator, kind: str) -> FloatArray:
    """A random region of one of the KINDS (all convex)."""
    centre = rng.uniform(-1.0, 1.0, 2)
    if kind in ('point', 'ray'):
        return centre[None, :]
    if kind == 'at_origin':
        return np.zeros((1, 2))
    if kind == 'segment':
        return np.array([centre, centre + rng.uniform(-0.5, 0.5, 2)])
    if kind == 'around_origin':
        centre = rng.uniform(-0.05, 0.05, 2)
    count = 3 if kind == 'triangle' else 4
    # Points on an ellipse, spread all round: convex, and around its centre.
    angles = rng.uniform(0, 2 * math.pi) + 2 * math.pi * np.arange(count) / count
    angles += rng.uniform(-0.3, 0.3, count)
    axes = rng.uniform(0.1, 0.5, 2)
    return np.asarray(centre + np.c_[axes[0] * np.cos(angles), axes[1] * np.sin(angles)])


def random_contact(rng: np.random.Generator, name: str, kind: str,
                   normal: float | None = None) -> BasicContact:
    """A contact with a random region of ``kind``, friction and normal uncertainty."""
    if normal is None:
        normal = rng.uniform(-math.pi, math.pi)
    if kind == 'ray':
        return BasicContact(name, random_region(rng, kind), normal, 0.0, 0.0)
    friction = 0.0 if rng.random() < 0.25 else rng.uniform(0.0, 0.8)
    spread = 0.0 if rng.random() < 0.4 else rng.uniform(0.0, 0.15)
    return BasicContact(name, random_region(rng, kind), normal, friction, spread)


def random_task(rng: np.random.Generator, n_contacts: int = 4, opposed: bool = False,
                max_size: int = 3) -> Task:
    """Random contacts and every situation of up to ``max_size`` of them."""
    contacts: list[BasicContact] = []
    for i in range(n_contacts):
        kind = KINDS[rng.integers(len(KINDS))]
        normal = None
        if opposed and i % 2 == 1:   # opposite to the previous one: internal forces
            normal = contacts[-1].normal + math.pi + rng.uniform(-0.05, 0.05)
        contacts.append(random_contact(rng, f'c{i}', kind, normal))
    names = [c.name for c in contacts]
    situations = [Situation('free', ())]
    for size in range(1, max_size + 1):
        for combo in combinations(names, size):
            situations.append(Situation('+'.join(combo), combo))
    return Task('random', contacts, situations)


def random_wrenches(rng: np.random.Generator, task: Task, eps: FloatArray, count: int) -> FloatArray:
    """A mix: model samples plus noise, random directions, small torques, near zero."""
    rows: list[FloatArray] = []
    for _ in range(count):
        pick = rng.random()
        if pick < 0.5:
            contacts = task.contacts_of(int(rng.integers(len(task.situations))))
            w = sample_wrench(rng, contacts) + rng.uniform(-3, 3, 3) * eps
        elif pick < 0.75:
            w = rng.normal(size=3)
            w *= rng.uniform(0.1, 3.0) / np.linalg.norm(w)
        elif pick < 0.92:   # box straddling tau = 0
            w = np.r_[rng.normal(size=2) * rng.uniform(0.1, 2.0), rng.uniform(-1, 1) * eps[2]]
        else:               # box containing or grazing the origin
            w = rng.uniform(-1.5, 1.5, 3) * eps
        rows.append(w)
    return np.array(rows)
