"""Feasibility, enumeration and the derived domains, against an independent physical model.

For several geometric tasks, the situations are enumerated from the parts; then, for every
situation, joint poses inside the bounds at which all its contacts hold are found by the test's own
least-squares sampler (test/physical.py), reaction wrenches are built from the actual contact points
and normals there, with forces in the actual friction cones, and each must be compatible with its
situation (soundness), in both derivations (per_situation and per_contact).
"""

from __future__ import annotations

import copy
import functools
from pathlib import Path
import zlib

import numpy as np
from physical import Model
import pytest
import yaml

from contact_state_estimator.tasks.enumeration import feasible_situations, reachable_contacts
from contact_state_estimator.tasks.geometric import parse_scene
from contact_state_estimator.tasks.taskfile import task_from_dict
from contact_state_estimator.tasks.validation import Where

ROOT = Path(__file__).resolve().parents[2]
EPS = np.array([0.01, 0.01, 1e-4])      # N, N, N*m: small against forces of a few N

TASKS = {
    'corner': yaml.safe_load((ROOT / 'config' / 'tasks' / 'block_in_corner.yaml').read_text()),
    'peg_in_hole': {
        'task': 'peg_in_hole',
        'moving': {'polygon': [[-0.01, -0.03], [0.01, -0.03], [0.01, 0.03], [-0.01, 0.03]]},
        'static': {'left': {'polygon': [[-0.05, -0.06], [-0.0105, -0.06], [-0.0105, -0.01], [-0.05, -0.01]]},
                   'right': {'polygon': [[0.0105, -0.06], [0.05, -0.06], [0.05, -0.01], [0.0105, -0.01]]}},
        'uncertainty': {'position': 0.001, 'orientation': 0.01}, 'friction': 0.2},
    'slope_with_stop': {   # a block on a slope (drawn in the block's frame) against a slanted stop
        'task': 'slope_with_stop',
        'moving': {'polygon': [[-0.03, -0.02], [0.03, -0.02], [0.03, 0.02], [-0.03, 0.02]]},
        'static': {'slope': {'polygon': [[-0.08, -0.06], [0.1, -0.06], [0.1, -0.02], [-0.08, -0.02]]},
                   'stop': {'polygon': [[-0.08, -0.02], [-0.03, -0.02], [-0.036, 0.005], [-0.08, 0.005]]}},
        'uncertainty': {'position': 0.0015, 'orientation': 0.03}, 'friction': 0.3},
    'triangle_on_wall': {
        'task': 'triangle_on_wall',
        'moving': {'polygon': [[0.0, -0.02], [0.04, 0.0], [0.0, 0.02]]},
        'static': {'wall': {'polygon': [[-0.05, -0.06], [0.0, -0.06], [0.0, 0.06], [-0.05, 0.06]]}},
        'uncertainty': {'position': 0.002, 'orientation': 0.3}, 'friction': 0.4},
    'far_tool_tip': {   # the tip 0.52 m from the task origin: a small turn moves the plate a lot there
        'task': 'far_tool_tip',
        'moving': {'polygon': [[0.5, -0.005], [0.52, 0.0], [0.5, 0.005]]},
        'static': {'plate': {'polygon': [[0.52, -0.005], [0.6, -0.005], [0.6, 0.05], [0.52, 0.05]]},
                   'floor': {'polygon': [[0.45, -0.05], [0.6, -0.05], [0.6, -0.005], [0.45, -0.005]]}},
        'uncertainty': {'position': 0.001, 'orientation': 0.005, 'centre': [0.0, 0.0]}, 'friction': 0.3},
}


def enumerated(data: dict, max_contacts: int = 3) -> dict:
    """The task with every reachable contact and feasible situation (up to ``max_contacts``)."""
    where = Where(data['task'])
    _, scene = parse_scene(data, where)
    contacts, solver = reachable_contacts(scene)
    names = [c.name for c in contacts]
    out = copy.deepcopy({k: v for k, v in data.items() if k not in ('basic_contacts', 'situations')})
    out['basic_contacts'] = {c.name: {'vertex': list(c.vertex), 'edge': list(c.edge)} for c in contacts}
    out['situations'] = {'+'.join(s) or 'free': list(s) for s in feasible_situations(solver, names, max_contacts)}
    return out


#: Random starts of the independent sampler per situation, and the poses that are enough (the tests need one a
#: situation to find it, and a dozen for its wrenches: the sampler stops there instead of running every start).
ATTEMPTS = 60
ENOUGH = 12


#: The corner's situations go up to four contacts (seated): the same 16 as the shipped file.
MAX_CONTACTS = {'corner': 4}


@functools.cache
def enumerated_task(name: str) -> dict:
    """``enumerated(TASKS[name])``, once per process."""
    return enumerated(TASKS[name], MAX_CONTACTS.get(name, 3))


@functools.cache
def sampled_poses(name: str, members: tuple[str, ...]) -> list:
    """The independent sampler's joint poses of a situation of the enumerated task (``ATTEMPTS`` starts).

    Once per process, with its own seed per task and situation: each test that needs the poses of a
    situation gets the same ones whichever ran first, and the sampler (the slow part) runs once per
    situation, not once per test.
    """
    rng = np.random.default_rng(zlib.crc32(f'{name}:{"+".join(members)}'.encode()))
    model = Model(enumerated_task(name))
    found = model.poses(list(members), rng, attempts=ATTEMPTS, enough=ENOUGH)
    if len(found) < ENOUGH:   # a sliver of poses (two contacts that hold together at few angles): more starts
        found += model.poses(list(members), rng, attempts=2 * ATTEMPTS, enough=ENOUGH - len(found))
    return found


# The tests of one task share its sampled poses: under pytest-xdist (--dist loadgroup) they run on one worker.
@pytest.fixture(scope='module', params=[pytest.param(name, marks=pytest.mark.xdist_group(name))
                                        for name in sorted(TASKS)])
def case(request):
    data = enumerated_task(request.param)
    tasks = {mode: task_from_dict({**data, 'domains': mode}, request.param) for mode in ('per_situation',
                                                                                          'per_contact')}
    return request.param, data, tasks


def test_every_enumerated_contact_and_situation_is_found_by_the_independent_sampler(case):
    name, data, _ = case
    for sname, members in data['situations'].items():
        if members:
            assert sampled_poses(name, tuple(members)), (name, sname)
    assert len(data['basic_contacts']) >= 2 and any(len(m) >= 2 for m in data['situations'].values())


def test_physical_wrenches_are_compatible_with_their_situation(case):
    name, data, tasks = case
    model = Model(data)
    rng = np.random.default_rng(2)
    checked = 0
    for sname, members in data['situations'].items():
        if not members:
            continue
        poses = sampled_poses(name, tuple(members))
        for theta, delta in poses:
            for _ in range(4):
                w = model.wrench(members, theta, delta, rng)
                for mode, task in tasks.items():
                    assert sname in task.classify(w, EPS), (name, mode, sname, theta, delta.tolist(), w.tolist())
                checked += 1
    assert checked >= 100


def test_pairs_the_enumeration_refuses_have_no_pose(case):
    name, data, _ = case
    model = Model(data)
    rng = np.random.default_rng(3)
    names = list(data['basic_contacts'])
    feasible = {frozenset(m) for m in data['situations'].values()}
    refused = [[a, b] for i, a in enumerate(names) for b in names[i + 1:] if frozenset((a, b)) not in feasible]
    for pair in refused[:6]:
        assert not model.poses(pair, rng, attempts=30), (name, pair)


def test_the_enumeration_of_the_plain_corner():
    data = yaml.safe_load((ROOT / 'config' / 'examples' / 'block_in_plain_corner.yaml').read_text())
    out = enumerated(data, max_contacts=4)
    assert sorted(out['basic_contacts']) == ['v0_floor', 'v0_wall', 'v1_floor', 'v3_wall']   # short, unique
    assert len(out['situations']) == 16   # every subset of the four: the drawn pose has them all at once


def test_the_shipped_corner_has_exactly_the_enumerated_situations():
    data = TASKS['corner']
    out = enumerated(data, max_contacts=4)
    shipped = {frozenset((data['basic_contacts'][c]['vertex'][0], *map(str, data['basic_contacts'][c]['vertex']),
                          *map(str, data['basic_contacts'][c]['edge'])) for c in members)
               for members in data['situations'].values()}
    found = {frozenset((out['basic_contacts'][c]['vertex'][0], *map(str, out['basic_contacts'][c]['vertex']),
                        *map(str, out['basic_contacts'][c]['edge'])) for c in members)
             for members in out['situations'].values()}
    assert shipped == found


def tightness(data: dict, mode: str, samples: int = 40) -> tuple[float, int]:
    """Share of the wrenches drawn inside the project's domains that no joint pose produces.

    The joint poses are the sampler's (:func:`sampled_poses`), the same for both modes.
    """
    from contact_state_estimator.tasks.synthetic import sample_wrench
    task = task_from_dict({**data, 'domains': mode}, 'corner')
    model = Model(data)
    rng = np.random.default_rng(5)
    unproducible = total = 0
    for j, situation in enumerate(task.situations):
        members = list(situation.contacts)
        if len(members) < 2:
            continue
        poses = sampled_poses('corner', situation.contacts)
        for _ in range(samples):
            w = sample_wrench(rng, task.contacts_of(j))
            total += 1
            unproducible += not model.producible(members, poses, w, tol=1e-3 * np.linalg.norm(w))
    return unproducible / total, total


@pytest.mark.xdist_group('corner')
def test_per_situation_domains_are_tighter_than_per_contact_ones(capsys):
    data = enumerated_task('corner')   # the shipped file's 16 situations, with the enumeration's names
    before, n = tightness(data, 'per_contact')
    after, _ = tightness(data, 'per_situation')
    with capsys.disabled():
        print(f'\ncorner, multi-contact situations, {n} wrenches drawn in the domains: not producible by any '
              f'joint pose: per_contact {100 * before:.1f} %, per_situation {100 * after:.1f} %')
    assert after < before


@pytest.mark.parametrize('steps', [0, 1, 4, 5, 6, 11, 50, 70])
def test_bisect_takes_the_plain_loops_steps(steps):
    """feasibility.bisect (several levels a call) ends where the plain one-mid-a-step loop ends, bit for bit,
    for a test whose answers are not monotone, brackets either way round, and brackets down to adjacent floats."""
    from contact_state_estimator.tasks.feasibility import bisect

    def holds(x):
        return np.sin(3e3 * np.asarray(x)) > -0.3

    rng = np.random.default_rng(steps)
    good = rng.uniform(-0.1, 0.1, 40)
    bad = good + rng.choice([-1, 1], 40) * rng.uniform(1e-12, 1e-2, 40)
    good[:3] = [0.02, -0.0, 1e-300]
    bad[:3] = [np.nextafter(0.02, 1.0), 5e-324, 0.0]   # already adjacent, or as small as floats go
    calls = []
    found = bisect(lambda x: calls.append(len(x)) or holds(x), good, bad, steps)
    for k in range(len(good)):
        g, b = float(good[k]), float(bad[k])
        for _ in range(steps):
            mid = 0.5 * (g + b)
            g, b = (mid, b) if holds(mid) else (g, mid)
        assert found[k] == g, k
    assert len(calls) <= -(-steps // 5)   # five levels a call, fewer once every bracket is down to one float
