"""The single-sample path of the separating-axis engine equals its batch path (and so the LP reference)."""

import numpy as np
import pytest
from random_tasks import random_task, random_wrenches

from contact_state_estimator import load_task


@pytest.mark.parametrize('opposed', [False, True])
def test_one_sample_equals_the_batch(opposed):
    rng = np.random.default_rng(31 + opposed)
    unbounded = 0
    for _ in range(30):
        task = random_task(rng, n_contacts=int(rng.integers(2, 5)), opposed=opposed)
        kernel = task._kernel(None)
        unbounded += int((~kernel._member_bool.any(axis=0)).sum())
        eps = rng.uniform(0.02, 0.3, 3)
        wrenches = random_wrenches(rng, task, eps, 40)
        batch = task.classify_batch(wrenches, eps)
        for w, row in zip(wrenches, batch):
            assert task.flags_one(w, eps).tolist() == row.tolist()
            assert task.classify(w, eps) == [n for n, ok in zip(task.situation_names, row) if ok]
    if opposed:
        assert unbounded > 0   # pieces that are all of wrench space were exercised


def test_epsilon_changes_between_calls_are_seen():
    task = load_task('config/tasks/block_in_corner.yaml')
    w = np.array([0.0, 3.0, 0.12 + 0.01])
    assert 'v2_on_floor' not in task.classify(w, np.array([0.0625, 0.0625, 0.001]))
    assert 'v2_on_floor' in task.classify(w, np.array([0.0625, 0.0625, 0.02]))
    assert 'v2_on_floor' not in task.classify(w, np.array([0.0625, 0.0625, 0.001]))
