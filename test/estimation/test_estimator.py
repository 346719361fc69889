"""The estimator's batch and single-sample paths agree, and follow the documented skip rules."""

import math
from pathlib import Path

import numpy as np
import pytest

from contact_state_estimator.estimation.estimator import (
    FRAME_MISMATCH,
    NON_FINITE,
    OK,
    SPREAD_SETS,
    Estimator,
    build_config,
)
from contact_state_estimator.tasks.synthetic import random_task

ROOT = Path(__file__).resolve().parents[2]
TASK = str(ROOT / 'config' / 'tasks' / 'block_in_corner.yaml')


def _estimator(**values):
    return Estimator(build_config({'task_file': TASK, **values}))


@pytest.mark.parametrize('params', [
    {},
    {'sensor_pose': [0.02, -0.01, 0.4], 'reaction_sign': -1, 'plane': 'yz'},
    {'bias.force': [1.0, -2.0, 0.5], 'bias.torque': [0.01, 0.02, -0.03], 'plane': 'zx', 'frame_id': 'ft'},
    {'epsilon.fx': 3.0, 'epsilon.fy': 3.0, 'epsilon.tau': 0.2},
])
def test_sample_equals_the_batch_row(params):
    estimator = _estimator(**params)
    rng = np.random.default_rng(7)
    force = rng.normal(0, 4, (300, 3))
    torque = rng.normal(0, 0.15, (300, 3))
    force[::17] = 0.0
    torque[::17] = 0.0     # the zero wrench (unless biased)
    force[5, 2] = math.nan
    torque[9, 0] = math.inf
    force[11] = [1e308, -1e308, 1e308]
    frames = ['ft' if i % 7 else 'other' for i in range(300)]
    batch = estimator.classify(force, torque, frames)
    seen = set()
    for i in range(300):
        one = estimator.sample([*force[i], *torque[i]], frames[i])
        assert one.status == batch.status[i]
        seen.add(one.status)
        if one.status == OK:
            assert one.compatible.tolist() == batch.compatible[i].tolist()
            assert one.minimal.tolist() == batch.minimal[i].tolist()
            assert one.uninformative == bool(batch.uninformative[i])
            assert one.wrench == pytest.approx(batch.wrench[i].tolist(), rel=1e-12, abs=1e-12)
    assert OK in seen and NON_FINITE in seen
    assert (FRAME_MISMATCH in seen) == bool(params.get('frame_id'))


def test_nan_in_an_axis_outside_the_plane_is_skipped():
    estimator = _estimator()
    batch = estimator.classify([[0.0, 3.0, math.nan]], [[0.0, 0.0, 0.12]])   # force.z: not in plane xy
    assert batch.status.tolist() == [NON_FINITE]
    assert estimator.sample([0.0, 3.0, 0.0, math.nan, 0.0, 0.12], '').status == NON_FINITE


def test_random_tasks_sample_equals_batch():
    rng = np.random.default_rng(3)
    for _ in range(10):
        task = random_task(rng, n_contacts=3, opposed=True)
        estimator = Estimator(build_config({'task_file': 'x', 'epsilon.fx': 0.1, 'epsilon.fy': 0.1,
                                            'epsilon.tau': 0.05}, loader=lambda _, t=task: t))
        six = rng.normal(0, 1, (50, 6))
        batch = estimator.classify(six[:, :3], six[:, 3:])
        for i in range(50):
            one = estimator.sample(six[i].tolist(), '')
            assert one.compatible.tolist() == batch.compatible[i].tolist()


def test_a_warmed_estimator_keeps_the_minimal_sets_of_the_same_task_only():
    old_config = build_config({'task_file': TASK})
    old = Estimator(old_config)
    rng = np.random.default_rng(4)
    six = rng.normal(0, 4, (200, 6))
    six[:, 3:] *= 0.04
    for row in six:
        old.sample(row.tolist(), '')
    assert old._minimal_of
    new_config = build_config({'task_file': TASK, 'epsilon.tau': 0.3}, previous=old_config)   # same Task object
    new = Estimator(new_config)
    new.warm_from(old)
    assert new._minimal_of == old._minimal_of and new._minimal_of is not old._minimal_of
    batch = new.classify(six[:, :3], six[:, 3:])   # and still right under its own epsilon
    for i, row in enumerate(six):
        one = new.sample(row.tolist(), '')
        assert one.compatible.tolist() == batch.compatible[i].tolist()
        assert one.minimal.tolist() == batch.minimal[i].tolist()
    reloaded = Estimator(build_config({'task_file': TASK}))   # the same file loaded again: another Task
    reloaded.warm_from(old)
    assert reloaded._minimal_of == {}


@pytest.mark.parametrize('params', [
    {},
    {'sensor_pose': [0.02, -0.01, 0.4], 'reaction_sign': -1, 'plane': 'yz'},
    {'bias.force': [1.0, -2.0, 0.5], 'bias.torque': [0.01, 0.02, -0.03], 'plane': 'zx'},
    {'epsilon.fx': 3.0, 'epsilon.fy': 3.0, 'epsilon.tau': 0.2},
])
def test_the_likely_sets_are_distinct_cached_and_cover_most_samples(params):
    estimator = _estimator(**params)
    sets = estimator.likely_sets()
    keys = [(compatible.tobytes(), uninformative) for compatible, _, uninformative in sets]
    assert 0 < len(keys) == len(set(keys)) <= SPREAD_SETS
    for compatible, minimal, _ in sets:
        assert minimal.tolist() == estimator.minimal(compatible).tolist()
        assert estimator._minimal_of[compatible.tobytes()] is minimal   # cached for the single-sample path
    rng = np.random.default_rng(7)
    batch = estimator.classify(rng.normal(0, 4, (2000, 3)), rng.normal(0, 0.15, (2000, 3)))
    seen = [(row.tobytes(), bool(flat)) for row, flat in zip(batch.compatible, batch.uninformative)]
    assert np.mean([key in set(keys) for key in seen]) >= 0.9   # (0.92 to 1.0 in these four)
    zero = estimator.sample([*estimator.config.bias_force, *estimator.config.bias_torque], '')
    assert (zero.key, zero.uninformative) in set(keys)   # no contact: the zero wrench
    assert estimator.likely_sets() is not sets and [(c.tobytes(), u) for c, _, u in estimator.likely_sets()] == keys
