"""The tracker against a brute-force sum over every state path, and its documented behaviour."""

from __future__ import annotations

from itertools import product
import math
from pathlib import Path

import numpy as np
import pytest

from contact_state_estimator import Situation, Task, load_task
from contact_state_estimator.estimation.tracking import PENALTY_STEP, Tracker, TrackingSettings, prior, successors
from contact_state_estimator.tasks.synthetic import random_task
from contact_state_estimator.tasks.taskfile import task_from_dict

ROOT = Path(__file__).resolve().parents[2]


def path_weight(task: Task, settings: TrackingSettings, path: tuple[int, ...], flags: np.ndarray,
                stamps: np.ndarray) -> float:
    """The joint probability of one state path and the observations, written from the documented model."""
    sets = [frozenset(s.contacts) for s in task.situations]
    n = np.array([len(s) for s in sets], dtype=float)
    pi = settings.contact_penalty ** n
    pi = pi / pi.sum()
    allowed = [[a != b and (a < b or b < a) for b in sets] for a in sets]
    z = max(sum(pi[j] for j in range(len(sets)) if allowed[i][j]) for i in range(len(sets)))
    weight = pi[path[0]] * (1.0 if flags[0, path[0]] else settings.leak)
    for k in range(1, len(path)):
        dt = stamps[k] - stamps[k - 1]
        stay = math.exp(-dt / settings.mean_dwell)
        i, j = path[k - 1], path[k]
        moves = [(1 - stay) * pi[m] / z if allowed[i][m] else 0.0 for m in range(len(sets))]
        step = (1 - sum(moves)) if i == j else moves[j]
        like = (1.0 if flags[k, j] else settings.leak) * settings.contact_penalty ** (n[j] * dt / PENALTY_STEP)
        weight *= step * like
    return weight


@pytest.mark.parametrize('seed', range(6))
def test_the_filter_equals_the_sum_over_every_path(seed):
    rng = np.random.default_rng(seed)
    task = random_task(rng, n_contacts=2, max_size=2)   # free, c0, c1, c0+c1
    settings = TrackingSettings(mean_dwell=rng.uniform(0.002, 0.05), leak=rng.uniform(0.001, 0.3),
                                contact_penalty=rng.uniform(0.5, 1.0))
    steps = 5
    flags = rng.uniform(size=(steps, len(task.situations))) < 0.5
    stamps = np.cumsum(rng.uniform(0.0005, 0.004, steps))
    tracker = Tracker(task, settings)
    for k in range(steps):
        tracker.step(flags[k], float(stamps[k]))
        joint = np.zeros(len(task.situations))
        for path in product(range(len(task.situations)), repeat=k + 1):
            joint[path[-1]] += path_weight(task, settings, path, flags[:k + 1], stamps[:k + 1])
        np.testing.assert_allclose(tracker.belief, joint / joint.sum(), rtol=1e-9, atol=1e-15)


def test_the_transitions_keep_the_prior_stationary():
    task = load_task(ROOT / 'config' / 'tasks' / 'block_in_corner.yaml')
    tracker = Tracker(task, TrackingSettings())
    move = tracker._move
    np.testing.assert_allclose(move.sum(axis=1), 1.0)
    np.testing.assert_allclose(tracker.prior @ move, tracker.prior, atol=1e-15)


def corner() -> Task:
    return load_task(ROOT / 'config' / 'tasks' / 'block_in_corner_explicit.yaml')


def flags_of(task: Task, names: list[str]) -> np.ndarray:
    return np.array([n in names for n in task.situation_names])


def test_ties_go_to_the_simpler_situation_and_a_superset_wins_when_only_it_fits():
    task = corner()
    tracker = Tracker(task, TrackingSettings())
    both = flags_of(task, ['v1_on_floor', 'bottom_on_floor', 'seated'])
    for k in range(50):
        tracker.step(both, k * 1e-3)
    assert task.situation_names[tracker.estimate] == 'v1_on_floor'
    only = flags_of(task, ['bottom_on_floor', 'seated'])
    for k in range(50, 55):
        tracker.step(only, k * 1e-3)
    assert task.situation_names[tracker.estimate] == 'bottom_on_floor'


@pytest.mark.parametrize('compiled', [False, True])
def test_situations_no_sample_told_apart_tie_and_the_first_listed_wins(compiled):
    """v1_on_floor and v2_on_floor (one contact each, the same prior) seen alike: equal posteriors up to
    rounding.  The estimate is the first listed at every step, whichever arithmetic runs (numpy or numba)."""
    task = corner()
    tracker = Tracker(task, TrackingSettings(mean_dwell=0.05))
    if not compiled:
        tracker.loops = None
    elif tracker.loops is None:
        pytest.skip('numba is not installed')
    names = task.situation_names
    both = flags_of(task, ['v1_on_floor', 'v2_on_floor'])
    none = np.zeros(len(names), dtype=bool)
    for k in range(300):
        tracker.step(none if k % 5 == 4 else both, k * 1.3e-3)
        if k >= 30:   # (free, the prior's favourite, first has to lose)
            assert names[tracker.estimate] == 'v1_on_floor', k
    v1, v2 = names.index('v1_on_floor'), names.index('v2_on_floor')
    assert tracker.belief[v1] == pytest.approx(tracker.belief[v2], rel=1e-12)


def test_one_outlier_does_not_move_the_estimate():
    task = corner()
    tracker = Tracker(task, TrackingSettings())
    held = flags_of(task, ['v2_on_floor', 'bottom_on_floor', 'seated'])
    for k in range(200):
        tracker.step(held, k * 1e-3)
    assert task.situation_names[tracker.estimate] == 'v2_on_floor'
    tracker.step(flags_of(task, ['v1_on_wall', 'seated']), 0.2)   # an outlier
    assert task.situation_names[tracker.estimate] == 'v2_on_floor'
    for k in range(201, 260):
        tracker.step(held, k * 1e-3)
    assert task.situation_names[tracker.estimate] == 'v2_on_floor'


def test_time_in_estimate_and_reset():
    task = corner()
    tracker = Tracker(task, TrackingSettings())
    free = flags_of(task, task.situation_names)   # everything fits: free, the simplest
    for k in range(10):
        tracker.step(free, 10.0 + k * 0.01)
    assert tracker.time_in_estimate(10.09) == pytest.approx(0.09)
    tracker.step(flags_of(task, ['v1_on_floor']), 10.1)
    tracker.step(flags_of(task, ['v1_on_floor']), 10.11)
    assert task.situation_names[tracker.estimate] == 'v1_on_floor'
    assert tracker.time_in_estimate(10.11) < 0.011
    tracker.reset()
    np.testing.assert_allclose(tracker.belief, tracker.prior)
    assert tracker.last_stamp is None


def test_a_task_file_can_restrict_the_transitions(tmp_path):
    data = {'task': 't', 'basic_contacts': {'a': {'region': [[0, 0]], 'normal': 1.57},
                                            'b': {'region': [[1, 0]], 'normal': 1.57}},
            'situations': {'free': [], 'A': ['a'], 'B': ['b'], 'AB': ['a', 'b']},
            'transitions': {'free': ['A'], 'AB': []}}
    task = task_from_dict(data, 't.yaml')
    allowed = successors(task)
    names = task.situation_names
    assert [names[j] for j in np.flatnonzero(allowed[names.index('free')])] == ['A']
    assert not allowed[names.index('AB')].any()   # stays for ever
    assert [names[j] for j in np.flatnonzero(allowed[names.index('A')])] == ['free', 'AB']   # default
    tracker = Tracker(task, TrackingSettings())
    assert tracker._move[names.index('AB'), names.index('AB')] == 1.0


@pytest.mark.parametrize(('transitions', 'message'), [
    ({'nope': []}, 'transitions.nope: unknown situation'),
    ({'A': ['zz']}, r'transitions.A\[0\]: unknown situation'),
    ({'A': ['A']}, 'does not follow itself'),
    ({'A': 'B'}, 'expected a list'),
])
def test_bad_transitions_are_task_errors(transitions, message):
    from contact_state_estimator import TaskError
    data = {'task': 't', 'basic_contacts': {'a': {'region': [[0, 0]], 'normal': 1.57}},
            'situations': {'free': [], 'A': ['a'], 'B': []}, 'transitions': transitions}
    with pytest.raises(TaskError, match=message):
        task_from_dict(data, 't.yaml')


def test_prior_penalises_contacts():
    task = Task('t', corner().contacts, [Situation('free', ()), Situation('one', ('v1_floor',)),
                                         Situation('two', ('v1_floor', 'v2_floor'))])
    np.testing.assert_allclose(prior(task, 0.5), np.array([4, 2, 1]) / 7)


def test_a_rehearsal_leaves_the_tracker_alone_and_carrying_over_keeps_the_state():
    task = corner()
    tracker = Tracker(task, TrackingSettings())
    flags = flags_of(task, ['v1_on_floor', 'seated'])
    tracker.step(flags, 0.0)
    belief, stamp = tracker.belief.copy(), tracker.last_stamp
    twin = tracker.rehearsal()
    for k in range(1, 5):
        twin.step(flags_of(task, ['seated']), k * 1e-3)
    assert np.array_equal(tracker.belief, belief) and tracker.last_stamp == stamp
    other = Tracker(task, TrackingSettings(mean_dwell=0.1))
    other.carry_from(tracker)
    assert np.array_equal(other.belief, belief) and other.last_stamp == stamp
    expected = Tracker(task, TrackingSettings(mean_dwell=0.1))
    expected.step(flags, 0.0)
    expected.belief = belief.copy()
    assert other.step(flags, 2e-3) == expected.step(flags, 2e-3)
    np.testing.assert_array_equal(other.belief, expected.belief)


def test_jittered_steps_each_use_their_own_length():
    """Sensor stamps jitter: every step is carried by its own dt (no step length is shared or cached)."""
    task = corner()
    settings = TrackingSettings(mean_dwell=0.01)
    rng = np.random.default_rng(3)
    stamps = np.cumsum(rng.uniform(0.0008, 0.0012, 400))
    flags = rng.uniform(size=(400, len(task.situations))) < 0.5
    tracker = Tracker(task, settings)
    move = tracker._move
    belief = tracker.prior.copy()
    n = np.array([len(s.contacts) for s in task.situations], dtype=float)
    for k in range(400):
        tracker.step(flags[k], float(stamps[k]))
        if k:
            dt = stamps[k] - stamps[k - 1]
            stay = math.exp(-dt / settings.mean_dwell)
            belief = belief @ (stay * np.eye(len(belief)) + (1 - stay) * move)
        else:
            dt = 0.0
        like = np.where(flags[k], 1.0, settings.leak) * settings.contact_penalty ** (n * dt / PENALTY_STEP)
        belief = belief * like / (belief * like).sum()
        np.testing.assert_allclose(tracker.belief, belief, rtol=1e-12, atol=1e-300)


def test_a_penalty_of_zero_rules_out_every_contact():
    """contact_penalty 0 (the library allows it; the node parameter does not): only free situations remain."""
    task = corner()
    tracker = Tracker(task, TrackingSettings(contact_penalty=0.0))
    everything = np.ones(len(task.situations), dtype=bool)
    for k in range(3):
        tracker.step(everything, k * 1e-3)
        assert np.isfinite(tracker.belief).all() and tracker.belief.sum() == pytest.approx(1.0)
    free = [i for i, s in enumerate(task.situations) if not s.contacts]
    assert tracker.estimate in free
