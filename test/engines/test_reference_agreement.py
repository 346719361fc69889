"""Property test: the dual-plane classifier against the LP reference.

Each category builds seeded random tasks around one awkward case and checks
every (wrench, situation) cell, with both engines (the paper's conditions
and the separating-axis test).  Cells within 1e-4 (relative box scale) of
a boundary are excluded and counted.  Run with ``-s`` to see the counts.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from random_tasks import random_contact, random_task, random_wrenches
from reference import reference_compatible

from contact_state_estimator import Situation, Task
from contact_state_estimator.tasks.task import ENGINES

CELLS_PER_CATEGORY = 1000


def _task_of(rng: np.random.Generator, kinds: list[str], normals: list[float | None] | None = None,
             max_size: int = 3) -> Task:
    from itertools import combinations
    normals = normals or [None] * len(kinds)
    contacts = [random_contact(rng, f'c{i}', kind, normal) for i, (kind, normal) in
                enumerate(zip(kinds, normals))]
    situations = [Situation('free', ())]
    names = [c.name for c in contacts]
    for size in range(1, max_size + 1):
        situations += [Situation('+'.join(c), c) for c in combinations(names, size)]
    return Task('t', contacts, situations)


def _make(category: str, rng: np.random.Generator) -> Task:
    if category == 'mixed':
        return random_task(rng, n_contacts=int(rng.integers(2, 4)))
    if category == 'origin':   # regions containing O, points at O: force lines through O
        kinds = [str(rng.choice(['around_origin', 'at_origin', 'segment', 'point'])) for _ in range(3)]
        kinds[0] = str(rng.choice(['around_origin', 'at_origin']))
        return _task_of(rng, kinds)
    if category == 'points_segments':
        return _task_of(rng, [str(rng.choice(['point', 'segment'])) for _ in range(3)])
    if category == 'rays':     # frictionless rays and zero-width cones
        return _task_of(rng, [str(rng.choice(['ray', 'ray', 'point', 'segment'])) for _ in range(3)])
    if category == 'opposed':  # opposed contacts allow internal forces
        return random_task(rng, n_contacts=int(rng.integers(2, 4)), opposed=True)
    if category == 'four_contacts':  # Proposition 5
        base = rng.uniform(-math.pi, math.pi)
        normals: list[float | None] = [base, base + math.pi, None, None]
        return _task_of(rng, [str(rng.choice(['point', 'segment', 'ray'])) for _ in range(4)],
                        normals, max_size=4)
    raise AssertionError(category)


@pytest.mark.parametrize('category', ['mixed', 'origin', 'points_segments', 'rays', 'opposed',
                                      'four_contacts'])
def test_classifier_matches_lp_reference(category: str) -> None:
    rng = np.random.default_rng(sum(map(ord, category)))
    cells = excluded = compatible = 0
    disagreements = []
    while cells < CELLS_PER_CATEGORY:
        task = _make(category, rng)
        eps = rng.uniform(0.02, 0.3, 3)
        wrenches = random_wrenches(rng, task, eps, 6)
        got = {engine: task.classify_batch(wrenches, eps, engine=engine) for engine in ENGINES}
        by_name = {c.name: c for c in task.contacts}
        for i, wrench in enumerate(wrenches):
            for j, situation in enumerate(task.situations):
                cells += 1
                ref = reference_compatible([by_name[n] for n in situation.contacts], wrench, eps)
                if ref is None:
                    excluded += 1
                    continue
                compatible += ref
                for engine, flags in got.items():
                    if ref != bool(flags[i, j]):
                        disagreements.append((engine, situation.name, wrench.tolist(), eps.tolist(), ref))
    print(f'\n{category}: {cells} cells, {compatible} compatible, {excluded} excluded near a '
          f'boundary, {len(disagreements)} disagreements')
    assert not disagreements, disagreements[:5]
    # Both answers must be well represented, or the test proves little.
    assert 0.1 * cells < compatible < 0.9 * cells
    assert excluded < 0.01 * cells
