"""Seeded random tasks and wrenches covering the awkward cases."""

from __future__ import annotations

from itertools import combinations
import math

import numpy as np

from contact_state_estimator import BasicContact, Situation, Task
from contact_state_estimator.synthetic import sample_wrench

KINDS = ('point', 'segment', 'triangle', 'quad', 'around_origin', 'at_origin', 'ray')


def random_region(rng: np.random.Generator, kind: str) -> np.ndarray:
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
    return centre + np.c_[axes[0] * np.cos(angles), axes[1] * np.sin(angles)]


def random_contact(rng: np.random.Generator, name: str, kind: str, normal: float | None = None) -> BasicContact:
    if normal is None:
        normal = rng.uniform(-math.pi, math.pi)
    if kind == 'ray':
        return BasicContact(name, random_region(rng, kind), normal, 0.0, 0.0)
    friction = 0.0 if rng.random() < 0.25 else rng.uniform(0.0, 0.8)
    spread = 0.0 if rng.random() < 0.4 else rng.uniform(0.0, 0.15)
    return BasicContact(name, random_region(rng, kind), normal, friction, spread)


def random_task(rng: np.random.Generator, n_contacts: int = 4, opposed: bool = False,
                max_size: int = 3) -> Task:
    contacts = []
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


def random_wrenches(rng: np.random.Generator, task: Task, eps: np.ndarray, count: int) -> np.ndarray:
    """A mix: model samples plus noise, random directions, small torques, near zero."""
    rows = []
    for _ in range(count):
        pick = rng.random()
        if pick < 0.5:
            situation = task.situations[rng.integers(len(task.situations))]
            contacts = [c for c in task.contacts if c.name in situation.contacts]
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
