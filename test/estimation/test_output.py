"""Output modes: which inputs become results, and how many inputs each stands for."""

import numpy as np
import pytest

from contact_state_estimator.estimation.output import Emission, OutputPolicy


def _run(policy, sets, times):
    """Feed one input per step; return [(input index or 'held', samples)] with held resolved to its input."""
    out, held = [], None
    for k, (key, now) in enumerate(zip(sets, times)):
        for e in policy.step(bytes([key]), now):
            out.append((k if e.row == 0 else held, e.samples))
        held = k if policy.pending else None
    return out


def test_every_sample_publishes_each_input_once():
    policy = OutputPolicy('every_sample', 0.1)
    assert _run(policy, [1, 1, 2], [0, 0, 0]) == [(0, 1), (1, 1), (2, 1)]


def test_on_change_closes_the_old_run_then_publishes_the_change_at_once():
    policy = OutputPolicy('on_change', 10.0)
    got = _run(policy, [1, 1, 1, 2, 2, 1], [0.0, 0.1, 0.2, 0.3, 0.4, 0.5])
    assert got == [(0, 1), (2, 2), (3, 1), (4, 1), (5, 1)]
    assert sum(n for _, n in got) == 6


def test_on_change_publishes_at_least_every_max_period():
    policy = OutputPolicy('on_change', 0.25)
    times = np.arange(10) * 0.1
    got = _run(policy, [7] * 10, times)
    assert got == [(0, 1), (3, 3), (6, 3), (9, 3)]


def test_flush_while_the_input_is_silent():
    policy = OutputPolicy('on_change', 0.25)
    policy.step(b'a', 0.0)
    policy.step(b'a', 0.1)
    assert policy.flush(0.2) is None
    assert policy.flush(0.3) == Emission(-1, 1)
    assert policy.flush(1.0) is None


@pytest.mark.parametrize('mode', ['every_sample', 'on_change'])
def test_batch_choose_equals_stepping(mode):
    rng = np.random.default_rng(2)
    flags = rng.random((200, 5)) < 0.1
    flags[50:120] = flags[50]
    ok = rng.random(200) > 0.1
    times = np.cumsum(rng.uniform(0, 0.05, 200))
    a, b = OutputPolicy(mode, 0.2), OutputPolicy(mode, 0.2)
    batched, held = [], None
    for start in range(0, 200, 7):   # batches of 7 at the time of their last sample
        rows = slice(start, start + 7)
        emissions, hold = a.choose(ok[rows], flags[rows], times[rows][-1])
        for e in emissions:
            batched.append((start + e.row if e.row >= 0 else held, e.samples))
        if hold >= 0:
            held = start + hold
    stepped, held = [], None
    for start in range(0, 200, 7):
        for i in range(start, min(start + 7, 200)):
            if not ok[i]:
                continue
            for e in b.step(flags[i].tobytes(), times[min(start + 6, 199)]):
                stepped.append((i if e.row == 0 else held, e.samples))
            held = i if b.pending else held
    assert batched == stepped
    assert sum(n for _, n in batched) + a.pending == int(ok.sum())
