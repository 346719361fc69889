"""Wrenches drawn from a situation's own model (for demos, tests, benchmarks)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np

from .cones import FloatArray
from .contact import BasicContact

if TYPE_CHECKING:
    from .task import Task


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
    by_name = {c.name: c for c in task.contacts}
    out = []
    for situation in task.situations:
        contacts = [by_name[name] for name in situation.contacts]
        for _ in range(per_situation):
            noise = rng.uniform(-1.0, 1.0, 3) * np.asarray(eps)
            out.append((situation.name, sample_wrench(rng, contacts, magnitude) + noise))
    return out
