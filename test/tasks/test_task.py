"""Classification behaviour on hand-made and shipped tasks."""

import math
from pathlib import Path

import numpy as np
import pytest
from random_tasks import random_task, random_wrenches

from contact_state_estimator import BasicContact, Situation, Task, TaskError, load_task
from contact_state_estimator.tasks.synthetic import sample_wrench

CORNER = Path(__file__).resolve().parents[2] / 'config' / 'tasks' / 'block_in_corner.yaml'
EPS = (0.05, 0.05, 0.01)


@pytest.fixture(scope='module')
def floor_task() -> Task:
    """A frictionless point on the floor at x = 1 and a friction contact at the origin."""
    contacts = [
        BasicContact('ray', [[1.0, 0.0]], math.pi / 2),
        BasicContact('at_o', [[0.0, 0.0]], math.pi / 2, friction=0.3),
        BasicContact('seg', [[-1.0, 0.0], [-2.0, 0.0]], math.pi / 2, friction=0.1),
    ]
    situations = [Situation('free', ()), Situation('ray', ('ray',)), Situation('at_o', ('at_o',)),
                  Situation('seg', ('seg',)), Situation('ray+seg', ('ray', 'seg'))]
    return Task('floor', contacts, situations)


@pytest.mark.parametrize(('wrench', 'expected'), [
    ((0.0, 0.0, 0.0), ['free', 'ray', 'at_o', 'seg', 'ray+seg']),   # box contains the origin
    ((0.0, 2.0, 2.0), ['ray', 'ray+seg']),                             # tau = x fy at x = 1
    ((0.3, 2.0, 0.0), ['at_o']),                                       # line through O, tau = 0
    ((0.0, 2.0, -3.0), ['seg', 'ray+seg']),                            # x = -1.5 on the segment
    ((0.0, 2.0, -0.5), ['ray+seg']),                                   # only a sum of the two
    ((0.0, -2.0, 0.0), []),                                            # pulling: nothing
    ((0.0, 2.0, 0.005), ['at_o', 'ray+seg']),                          # straddles tau = 0
])
def test_hand_computed_cases(floor_task, wrench, expected):
    assert floor_task.classify(wrench, EPS) == expected


def test_frictionless_ray_is_exact_to_the_resolution(floor_task):
    assert 'ray' in floor_task.classify((0.0, 2.0, 2.0 + 0.0099), EPS)
    assert 'ray' not in floor_task.classify((0.0, 2.0, 2.0 + 0.0101 + 0.05), EPS)


def test_names_and_order(floor_task):
    assert floor_task.name == 'floor'
    assert floor_task.situation_names == ['free', 'ray', 'at_o', 'seg', 'ray+seg']


@pytest.mark.parametrize('bad', [(math.nan, 0, 0), (0, math.inf, 0), (1, 2)])
def test_non_finite_or_malformed_wrench_is_a_value_error(floor_task, bad):
    with pytest.raises(ValueError):
        floor_task.classify(bad, EPS)
    with pytest.raises(ValueError):
        floor_task.classify_batch([bad], EPS)


@pytest.mark.parametrize(('eps', 'message'), [
    ((-0.1, 0.1, 0.1), 'ex must be finite and >= 0'),
    ((0.1, math.nan, 0.1), 'ey must be finite and >= 0'),
    ((0.1, 0.1), 'expected 3 numbers'),
    (('a', 'b', 'c'), 'expected 3 numbers'),
])
def test_bad_epsilon_is_a_task_error(floor_task, eps, message):
    with pytest.raises(TaskError, match=message):
        floor_task.classify((0, 1, 0), eps)


def test_empty_batch(floor_task):
    assert floor_task.classify_batch(np.zeros((0, 3)), EPS).shape == (0, 5)


@pytest.mark.parametrize('seed', range(6))
def test_classify_and_batch_agree(seed):
    rng = np.random.default_rng(100 + seed)
    task = random_task(rng, n_contacts=4, opposed=seed % 2 == 1)
    eps = rng.uniform(0.02, 0.3, 3)
    wrenches = random_wrenches(rng, task, eps, 60)
    batch = task.classify_batch(wrenches, eps)
    for row, wrench in zip(batch, wrenches):
        assert task.classify(wrench, eps) == [n for n, ok in zip(task.situation_names, row) if ok]


@pytest.mark.parametrize('seed', range(6))
def test_soundness_model_wrench_plus_noise_is_compatible(seed):
    rng = np.random.default_rng(200 + seed)
    task = random_task(rng, n_contacts=4, opposed=seed % 2 == 1, max_size=4)
    by_name = {c.name: c for c in task.contacts}
    eps = rng.uniform(0.01, 0.2, 3)
    for column, situation in enumerate(task.situations):
        contacts = [by_name[n] for n in situation.contacts]
        wrenches = np.array([sample_wrench(rng, contacts) + rng.uniform(-1, 1, 3) * eps
                             for _ in range(40)])
        assert task.classify_batch(wrenches, eps)[:, column].all(), situation.name


@pytest.mark.parametrize('seed', range(4))
def test_subset_monotonicity(seed):
    rng = np.random.default_rng(300 + seed)
    task = random_task(rng, n_contacts=4, max_size=4)
    eps = rng.uniform(0.02, 0.3, 3)
    flags = task.classify_batch(random_wrenches(rng, task, eps, 150), eps)
    sets = [frozenset(s.contacts) for s in task.situations]
    for a, small in enumerate(sets):
        for b, big in enumerate(sets):
            if small <= big:
                assert not np.any(flags[:, a] & ~flags[:, b]), (task.situation_names[a],
                                                                 task.situation_names[b])


def test_corner_task_shape_and_its_own_wrenches():
    task = load_task(CORNER)
    assert task.name == 'block_in_corner' and task.frame_id == 'block'
    assert len(task.situation_names) == 16
    rng = np.random.default_rng(7)
    eps = np.array([0.0625, 0.0625, 0.0007])
    for j, situation in enumerate(task.situations):
        w = sample_wrench(rng, task.contacts_of(j)) + eps * 0.9
        assert situation.name in task.classify(w, eps)


@pytest.mark.parametrize('seed', range(6))
def test_lazy_paper_recursion_agrees_with_the_vectorised_kernel(seed):
    from contact_state_estimator.engines.lazy_paper import classify_one
    rng = np.random.default_rng(400 + seed)
    task = random_task(rng, n_contacts=4, opposed=seed % 2 == 1, max_size=4)
    eps = rng.uniform(0.02, 0.3, 3)
    wrenches = random_wrenches(rng, task, eps, 80)
    batch = task.classify_batch(wrenches, eps)
    for row, wrench in zip(batch, wrenches):
        assert classify_one(task.domains, task.targets, wrench, eps) == row.tolist()


def test_unknown_engine_is_refused(floor_task):
    with pytest.raises(ValueError, match='engine must be one of'):
        floor_task.classify((0, 1, 0), EPS, engine='fast')


@pytest.mark.parametrize('seed', range(6))
def test_minimal_matches_its_definition_by_brute_force(seed):
    """``minimal``: compatible situations with no compatible proper sub-situation (by contact sets)."""
    rng = np.random.default_rng(900 + seed)
    task = random_task(rng, n_contacts=int(rng.integers(2, 5)), max_size=int(rng.integers(1, 4)))
    if seed % 2:   # a duplicate contact set and a superset named out of order
        task = Task('dup', task.contacts, [*task.situations, Situation('again', task.situations[1].contacts),
                                           Situation('all', tuple(c.name for c in task.contacts))])
    eps = rng.uniform(0.02, 0.3, 3)
    wrenches = random_wrenches(rng, task, eps, 40)
    flags = task.classify_batch(wrenches, eps)
    minimal = task.minimal_flags(flags)
    sets = [set(s.contacts) for s in task.situations]
    for row, mins in zip(flags, minimal):
        compatible = [j for j, ok in enumerate(row) if ok]
        expected = [j for j in compatible if not any(sets[k] < sets[j] for k in compatible)]
        assert [j for j, ok in enumerate(mins) if ok] == expected
        names = [task.situation_names[j] for j in compatible]
        assert task.minimal(names) == [task.situation_names[j] for j in expected]
    assert minimal.any(axis=1).sum() == flags.any(axis=1).sum()   # something compatible: something minimal


@pytest.mark.parametrize('matrix', [np.eye(2), [[1, 2, 3]], np.zeros((3, 3)), [[np.nan] * 3] * 3, 'abc',
                                    [[1, 0, 0], [0, 1, 0], [2, 0, 0]]])
def test_seen_from_refuses_what_is_not_an_invertible_3x3(matrix):
    task = load_task(CORNER.with_name('block_in_corner_explicit.yaml'))
    with pytest.raises(TaskError, match='seen_from'):
        task.seen_from(matrix)
