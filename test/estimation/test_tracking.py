"""The tracker against a brute-force sum over every state path, and its documented behaviour."""

from __future__ import annotations

from itertools import product
import math
from pathlib import Path

import numpy as np
import pytest

from contact_state_estimator import Task, load_task
from contact_state_estimator.estimation.parameters import SPECS
from contact_state_estimator.estimation.tracking import (
    EACH_MORE,
    NONE,
    OUTLIER_RUN,
    SIDEWAYS,
    Tracker,
    TrackingSettings,
    hidden_force,
    successors,
    transitions,
    unloaded,
)
from contact_state_estimator.tasks.synthetic import random_task
from contact_state_estimator.tasks.taskfile import task_from_dict

ROOT = Path(__file__).resolve().parents[2]
TASKS = sorted((ROOT / 'config' / 'tasks').glob('*.yaml'))


def reference_rho(task: Task, settings: TrackingSettings) -> dict[str, float]:
    """Each contact's chance of hiding its force, found by bisection on the box (not by the formula)."""
    out = {}
    yaw = settings.sensor_pose[2]
    c, s = math.cos(yaw), math.sin(yaw)
    to_task = np.array([[c, -s, 0.0], [s, c, 0.0], [settings.sensor_pose[0] * s - settings.sensor_pose[1] * c,
                                                       settings.sensor_pose[0] * c + settings.sensor_pose[1] * s, 1.0]])
    for contact in task.contacts:
        point = contact.region.mean(axis=0)
        f = np.array([math.cos(contact.normal), math.sin(contact.normal)])
        unit = np.linalg.solve(to_task, [f[0], f[1], point[0] * f[1] - point[1] * f[0]])
        low, high = 0.0, 1e9
        for _ in range(200):   # the largest force whose wrench stays in the box
            mid = 0.5 * (low + high)
            low, high = (mid, high) if np.all(np.abs(mid * unit) <= np.asarray(settings.eps)) else (low, mid)
        out[contact.name] = 1.0 - math.exp(-low / settings.force_scale)
    return out


def likelihoods(task: Task, settings: TrackingSettings, fused: np.ndarray) -> np.ndarray:
    """The documented likelihood of every situation for one sample's fused flags, written out directly."""
    rho = reference_rho(task, settings)
    sets = [frozenset(s.contacts) for s in task.situations]
    minimal = [fused[t] and not any(fused[u] and sets[u] < sets[t] for u in range(len(sets)))
               for t in range(len(sets))]
    out = []
    for s, members in enumerate(sets):
        factor = 0.0
        if fused[s]:
            factor = max([math.prod(rho[c] for c in members - sets[t]) for t in range(len(sets))
                          if minimal[t] and sets[t] <= members] or [0.0])
        glitch = settings.outlier_rate / len(sets)   # a glitch that looks like one given situation's sample
        out.append((1 - glitch) * factor + glitch)
    return np.array(out)


def step_probability(task: Task, settings: TrackingSettings, i: int, j: int, dt: float) -> float:
    """P(situation j at this sample | i at the last, dt s before), written from the documented model."""
    sets = [frozenset(s.contacts) for s in task.situations]
    dwell = task.dwell.get(task.situation_names[i], settings.mean_dwell)
    stay = math.exp(-dt / dwell)
    if i == j:
        return stay
    names = task.situation_names
    if names[i] in task.transitions:
        allowed = [names.index(n) for n in task.transitions[names[i]]]
        return (1 - stay) / len(allowed) if j in allowed else 0.0
    weight = [0.0 if k == i else EACH_MORE ** (len(sets[k] ^ sets[i]) - 1)
              * (1.0 if sets[k] < sets[i] or sets[i] < sets[k] else SIDEWAYS) for k in range(len(sets))]
    return (1 - stay) * weight[j] / sum(weight)


def evidence(settings: TrackingSettings, dt: float | None) -> float:
    """The documented share of an independent sample: 1 for the first, min(1, max(dt, 0.1 ms) / correlation)."""
    if dt is None or settings.correlation_time == 0:
        return 1.0
    return min(1.0, max(dt, 1e-4) / settings.correlation_time)


def path_weight(task: Task, settings: TrackingSettings, path: tuple[int, ...], like: np.ndarray,
                stamps: np.ndarray) -> float:
    """The joint probability of one state path and the observations."""
    weight = like[0, path[0]] / len(task.situations)
    for k in range(1, len(path)):
        dt = stamps[k] - stamps[k - 1]
        weight *= step_probability(task, settings, path[k - 1], path[k], dt) * like[k, path[k]] ** evidence(settings, dt)
    return weight


@pytest.mark.parametrize('compiled', [False, True])
@pytest.mark.parametrize('seed', range(6))
def test_the_filter_equals_the_sum_over_every_path(seed, compiled):
    rng = np.random.default_rng(seed)
    task = random_task(rng, n_contacts=2, max_size=2)   # free, c0, c1, c0+c1
    if seed % 2:   # a dwell of its own for one situation
        task.dwell = {task.situation_names[1]: float(rng.uniform(0.002, 0.02))}
    settings = TrackingSettings(mean_dwell=rng.uniform(0.002, 0.05), force_scale=rng.uniform(0.05, 20.0),
                                outlier_rate=rng.uniform(0.001, 0.3), eps=tuple(rng.uniform(0.01, 0.5, 3)),
                                correlation_time=(0.0, 0.002, 0.01)[seed % 3],
                                sensor_pose=(0.0, 0.0, 0.0) if seed < 3 else tuple(rng.uniform(-0.5, 0.5, 3)))
    steps = 5
    flags = rng.uniform(size=(steps, len(task.situations))) < 0.5
    stamps = np.cumsum(rng.uniform(0.0005, 0.004, steps))
    stamps[2] = stamps[1]   # a repeated stamp: it counts as MIN_EVIDENCE_STEP
    tracker = Tracker(task, settings)
    if not compiled:
        tracker.loops = None
    elif tracker.loops is None:
        pytest.skip('numba is not installed')
    like = np.array([likelihoods(task, settings, f) for f in flags])
    for k in range(steps):
        tracker.step(flags[k], float(stamps[k]))
        joint = np.zeros(len(task.situations))
        for path in product(range(len(task.situations)), repeat=k + 1):
            joint[path[-1]] += path_weight(task, settings, path, like[:k + 1], stamps[:k + 1])
        np.testing.assert_allclose(tracker.belief, joint / joint.sum(), rtol=1e-9, atol=1e-15)


def test_the_hidden_force_is_where_the_nominal_wrench_leaves_the_box():
    task = corner()
    settings = TrackingSettings(eps=(0.0625, 0.0625, 0.000665))
    rho = reference_rho(task, settings)
    np.testing.assert_allclose(unloaded(task, settings), [rho[c.name] for c in task.contacts], rtol=1e-9)
    v1 = next(c for c in task.contacts if c.name == 'v1_floor')   # near (-0.04, -0.03), pushed up: tau ~ -0.04 f
    x, y = v1.region.mean(axis=0)
    lever = abs(x * math.sin(v1.normal) - y * math.cos(v1.normal))
    assert lever == pytest.approx(0.04, abs=0.003)
    assert hidden_force(v1, settings.eps) == pytest.approx(0.000665 / lever)   # the torque's resolution decides


def corner() -> Task:
    return load_task(ROOT / 'config' / 'tasks' / 'block_in_corner_explicit.yaml')


def flags_of(task: Task, names: list[str]) -> np.ndarray:
    return np.array([n in names for n in task.situation_names])


def supersets_of(task: Task, name: str) -> list[str]:
    base = set(task.situations[task.situation_names.index(name)].contacts)
    return [s.name for s in task.situations if base <= set(s.contacts)]


def test_transitions_break_or_make_any_contacts_at_once_and_sideways_moves_are_rarer():
    task = corner()
    move = transitions(task)
    np.testing.assert_allclose(move.sum(axis=1), 1.0)
    names = task.situation_names
    seated, free = names.index('seated'), names.index('free')
    assert move[seated, free] > 0   # all four contacts broken in one step
    v1 = names.index('v1_on_floor')
    # made at once, less likely than one: EACH_MORE for each contact beyond the first
    assert move[free, seated] == pytest.approx(EACH_MORE ** 3 * move[free, v1])
    assert move[seated, free] == pytest.approx(EACH_MORE ** 3 * move[seated, names.index('bottom_flat_v1_wall')])
    one, other = names.index('v1_on_floor'), names.index('v2_on_floor')   # break v1, make v2: sideways
    assert move[one, other] == pytest.approx(SIDEWAYS * EACH_MORE * move[one, free])   # two contacts changed
    assert np.all(np.diag(move) == 0)


def test_a_contact_that_breaks_is_followed_at_once():
    """The first failure: after a break the fused set still holds the supersets, and only the new one is minimal."""
    task = corner()
    tracker = Tracker(task, TrackingSettings())
    names = task.situation_names
    for k in range(300):
        tracker.step(flags_of(task, ['seated']), k * 1e-3)
    assert tracker.estimate_name == 'seated'
    broken = flags_of(task, supersets_of(task, 'bottom_on_floor'))   # the wall contacts carry no force
    for k in range(300, 320):
        tracker.step(broken, k * 1e-3)
        if k >= 310:   # within 10 ms at 1 kHz
            assert tracker.estimate_name == 'bottom_on_floor', k
    lifted = flags_of(task, names)   # everything breaks: free is minimal
    for k in range(320, 330):
        tracker.step(lifted, k * 1e-3)
    assert tracker.estimate_name == 'free'


def test_noise_only_samples_stay_free_and_an_outlier_costs_two_samples_at_most():
    """The second failure: uninformative samples with outliers among them must not drift into contact.

    A glitch that looks like one contact being made is, by the model, about as likely a real contact:
    the estimate may follow it for that sample, and hold it for one more (HOLD), never longer.
    """
    task = corner()
    tracker = Tracker(task, TrackingSettings())
    rng = np.random.default_rng(4)
    everything = np.ones(len(task.situations), dtype=bool)
    estimates, outliers = [], []
    for k in range(3000):
        outliers.append(rng.uniform() < 0.01)
        if outliers[-1]:   # an outlier: a random informative sample
            row = flags_of(task, supersets_of(task, str(rng.choice(task.situation_names[1:]))))
        else:
            row = everything
        estimates.append(tracker.step(row, k * 1e-3))
    off = np.array(estimates) != task.situation_names.index('free')
    assert off.mean() < 0.01
    for start in np.flatnonzero(off & ~np.r_[False, off[:-1]]):   # each run away from free
        assert outliers[start] and not off[start + 2:start + 3].any(), start


@pytest.mark.parametrize('truth', ['v1_on_floor', 'bottom_on_floor', 'left_edge_on_wall', 'seated'])
def test_with_force_alone_a_decisive_sample_is_followed(truth):
    """The third failure: where the truth is the only minimal fused situation, the estimate is the truth."""
    task = corner()
    tracker = Tracker(task, TrackingSettings())
    everything = np.ones(len(task.situations), dtype=bool)
    for k in range(100):
        tracker.step(everything, k * 1e-3)
    decisive = flags_of(task, supersets_of(task, truth))
    for k in range(100, 200):
        tracker.step(decisive, k * 1e-3)
        if k >= 110:   # within 10 ms at 1 kHz
            assert tracker.estimate_name == truth, k


def random_flags(rng: np.random.Generator, task: Task, n: int) -> np.ndarray:
    """Flags as samples give them: a situation's supersets, often; sometimes nothing, or anything."""
    out = np.zeros((n, len(task.situations)), dtype=bool)
    current = 0
    for k in range(n):
        if rng.uniform() < 0.02:
            current = int(rng.integers(len(task.situations)))
        roll = rng.uniform()
        if roll < 0.05:
            out[k] = False   # nothing compatible
        elif roll < 0.1:
            out[k] = rng.uniform(size=len(task.situations)) < 0.3
        else:
            out[k] = flags_of(task, supersets_of(task, task.situation_names[current]))
    return out


@pytest.mark.parametrize('seed', range(8))
def test_the_estimate_leaves_the_fused_set_only_for_a_short_run(seed):
    rng = np.random.default_rng(100 + seed)
    task = random_task(rng, n_contacts=int(rng.integers(2, 5)), max_size=3)
    settings = TrackingSettings(mean_dwell=float(rng.uniform(0.01, 2.0)), force_scale=float(rng.uniform(0.1, 50)),
                                outlier_rate=float(rng.uniform(1e-4, 0.5)))
    tracker = Tracker(task, settings)
    flags = random_flags(rng, task, 2000)
    outside = 0
    stamps = np.cumsum(rng.uniform(1e-4, 5e-3, len(flags)))
    for row, stamp in zip(flags, stamps):
        estimate = tracker.step(row, float(stamp))
        inside = estimate >= 0 and row[estimate]
        outside = 0 if inside else outside + 1
        assert outside <= OUTLIER_RUN or (estimate == NONE) == (not row.any()), (outside, estimate)
        if outside > OUTLIER_RUN and row.any():
            assert row[estimate]
        assert np.isfinite(tracker.belief).all() and tracker.belief.sum() == pytest.approx(1.0)


def test_an_empty_fused_set_for_longer_than_a_run_gives_no_estimate():
    task = corner()
    tracker = Tracker(task, TrackingSettings())
    held = flags_of(task, supersets_of(task, 'v2_on_floor'))
    for k in range(100):
        tracker.step(held, k * 1e-3)
    nothing = np.zeros(len(task.situations), dtype=bool)
    for k in range(OUTLIER_RUN):   # a short run: held
        assert tracker.step(nothing, (100 + k) * 1e-3) == task.situation_names.index('v2_on_floor')
    assert tracker.step(nothing, 0.2) == NONE and tracker.estimate_name == '' and tracker.probability == 0.0
    assert tracker.step(held, 0.201) == task.situation_names.index('v2_on_floor')


@pytest.mark.parametrize('compiled', [False, True])
def test_situations_no_sample_told_apart_tie_and_the_first_listed_wins(compiled):
    """v1_on_floor and v2_on_floor seen alike: equal posteriors up to rounding.  The estimate is the first
    listed at every step, whichever arithmetic runs (numpy or numba)."""
    task = corner()
    tracker = Tracker(task, TrackingSettings(mean_dwell=0.05))
    if not compiled:
        tracker.loops = None
    elif tracker.loops is None:
        pytest.skip('numba is not installed')
    names = task.situation_names
    both = flags_of(task, supersets_of(task, 'v1_on_floor') + supersets_of(task, 'v2_on_floor'))
    for k in range(300):
        tracker.step(both, k * 1.3e-3)
        if k >= 5:
            assert names[tracker.estimate] == 'v1_on_floor', k
    v1, v2 = names.index('v1_on_floor'), names.index('v2_on_floor')
    assert tracker.belief[v1] == pytest.approx(tracker.belief[v2], rel=1e-12)


def test_compiled_and_numpy_agree_on_long_random_sequences():
    task = corner()
    rng = np.random.default_rng(9)
    flags = random_flags(rng, task, 3000)
    stamps = np.cumsum(rng.uniform(1e-4, 3e-3, len(flags)))
    fast, slow = Tracker(task, TrackingSettings()), Tracker(task, TrackingSettings())
    if fast.loops is None:
        pytest.skip('numba is not installed')
    slow.loops = None
    for row, stamp in zip(flags, stamps):
        assert fast.step(row, float(stamp)) == slow.step(row, float(stamp))
        np.testing.assert_allclose(fast.belief, slow.belief, rtol=1e-9, atol=1e-300)


def test_one_outlier_does_not_move_the_estimate():
    task = corner()
    tracker = Tracker(task, TrackingSettings())
    held = flags_of(task, supersets_of(task, 'v2_on_floor'))
    for k in range(200):
        tracker.step(held, k * 1e-3)
    assert task.situation_names[tracker.estimate] == 'v2_on_floor'
    tracker.step(flags_of(task, supersets_of(task, 'v1_on_wall')), 0.2)   # an outlier
    assert task.situation_names[tracker.estimate] == 'v2_on_floor'
    for k in range(201, 260):
        tracker.step(held, k * 1e-3)
    assert task.situation_names[tracker.estimate] == 'v2_on_floor'


def test_an_uninformative_sample_favours_free_by_the_hidden_force_over_the_scale():
    task = corner()
    settings = TrackingSettings(outlier_rate=1e-9)
    tracker = Tracker(task, settings)
    names = task.situation_names
    everything = np.ones(len(names), dtype=bool)
    before = tracker.belief.copy()
    tracker.step(everything, 0.0)   # dt 0: the likelihood alone
    rho = dict(zip((c.name for c in task.contacts), unloaded(task, settings)))
    ratio = tracker.belief[names.index('v1_on_floor')] / tracker.belief[names.index('free')]
    assert ratio == pytest.approx(before[1] / before[0] * rho['v1_floor'], rel=1e-6)
    x = hidden_force(task.contacts[0], settings.eps) / settings.force_scale
    assert rho['v1_floor'] == pytest.approx(x, rel=x)   # 1 - exp(-x) = x (1 - x / 2 + ...)


def test_time_in_estimate_and_reset():
    task = corner()
    tracker = Tracker(task, TrackingSettings())
    free = flags_of(task, task.situation_names)   # everything fits: free, the simplest
    for k in range(10):
        tracker.step(free, 10.0 + k * 0.01)
    assert tracker.estimate_name == 'free'
    assert tracker.time_in_estimate(10.09) == pytest.approx(0.09)
    for k in range(4):
        tracker.step(flags_of(task, supersets_of(task, 'v1_on_floor')), 10.1 + k * 0.01)
    assert tracker.estimate_name == 'v1_on_floor'
    assert tracker.time_in_estimate(10.13) < 0.04
    tracker.reset()
    np.testing.assert_allclose(tracker.belief, tracker.prior)
    assert tracker.last_stamp is None and tracker.outside == 0


def test_a_task_file_can_restrict_the_transitions_and_give_dwells():
    data = {'task': 't', 'basic_contacts': {'a': {'region': [[0, 0]], 'normal': 1.57},
                                            'b': {'region': [[1, 0]], 'normal': 1.57}},
            'situations': {'free': [], 'A': ['a'], 'B': ['b'], 'AB': ['a', 'b']},
            'transitions': {'free': ['A'], 'AB': []}, 'dwell': {'AB': 2.5}}
    task = task_from_dict(data, 't.yaml')
    allowed = successors(task)
    names = task.situation_names
    assert [names[j] for j in np.flatnonzero(allowed[names.index('free')])] == ['A']
    assert not allowed[names.index('AB')].any()   # stays for ever
    assert [names[j] for j in np.flatnonzero(allowed[names.index('A')])] == ['free', 'B', 'AB']   # default: any
    assert task.dwell == {'AB': 2.5}
    tracker = Tracker(task, TrackingSettings())
    assert tracker._move[names.index('AB')].sum() == 0.0
    np.testing.assert_allclose(tracker._rate, [5.0, 5.0, 5.0, 0.4])


@pytest.mark.parametrize(('key', 'value', 'message'), [
    ('transitions', {'nope': []}, 'transitions.nope: unknown situation'),
    ('transitions', {'A': ['zz']}, r'transitions.A\[0\]: unknown situation'),
    ('transitions', {'A': ['A']}, 'does not follow itself'),
    ('transitions', {'A': 'B'}, 'expected a list'),
    ('dwell', {'nope': 1.0}, 'dwell.nope: unknown situation'),
    ('dwell', {'A': 0.0}, r'dwell.A: must be >= 0.0001'),
    ('dwell', {'A': 'long'}, 'dwell.A: expected a number'),
    ('dwell', {'A': float('nan')}, 'dwell.A: expected a finite number'),
    ('dwell', [1.0], 'dwell: expected a mapping'),
])
def test_bad_transitions_and_dwells_are_task_errors(key, value, message):
    from contact_state_estimator import TaskError
    data = {'task': 't', 'basic_contacts': {'a': {'region': [[0, 0]], 'normal': 1.57}},
            'situations': {'free': [], 'A': ['a'], 'B': []}, key: value}
    with pytest.raises(TaskError, match=message):
        task_from_dict(data, 't.yaml')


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


def _ends(name: str) -> list[tuple[str, float]]:
    spec = SPECS[name]
    low = spec.minimum if not spec.minimum_exclusive else math.nextafter(spec.minimum, math.inf)
    return [('low', low), ('high', spec.maximum)]


@pytest.mark.parametrize('task_file', TASKS, ids=lambda p: p.stem)
@pytest.mark.parametrize(('name', 'end'), [(n, e) for n in ('tracking.mean_dwell', 'tracking.force_scale',
                                                             'tracking.outlier_rate', 'tracking.correlation_time')
                                           for e in ('low', 'high')])
def test_every_tracking_parameter_at_both_ends_of_its_range_tracks(task_file, name, end):
    """Finite, normalised beliefs; a decisive situation is still reached (the model has no power that underflows)."""
    task = load_task(task_file)
    value = dict(_ends(name))[end]
    field = name.split('.')[1]
    tracker = Tracker(task, TrackingSettings(**{field: value}))
    rng = np.random.default_rng(1)
    flags = random_flags(rng, task, 400)
    for k, row in enumerate(flags):
        estimate = tracker.step(row, k * 1e-3)
        assert np.isfinite(tracker.belief).all() and tracker.belief.sum() == pytest.approx(1.0)
        assert estimate == NONE or 0 <= estimate < len(task.situations)
    # any situation is reachable from any: one that samples single out for long enough becomes the estimate
    target = task.situation_names[-1]
    for k in range(400, 2400):
        tracker.step(flags_of(task, supersets_of(task, target)), k * 1e-3)
    if name == 'tracking.mean_dwell' and end == 'high':   # an hour's dwell: the data must still win in 2 s
        assert tracker.estimate_name == target
    assert tracker.estimate_name == target
