"""Wrenches drawn from a situation's own model (for demos, tests, benchmarks)."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .cones import FloatArray
from .contact import BasicContact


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
