"""The configuration test: against the feasibility solver, against an independent sampler, and its cache."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from contact_state_estimator import load_task
from contact_state_estimator.tasks.configuration import (
    ConfigurationTest,
    PlanarPose,
    PoseBounds,
    compatible_at,
    out_of_reach,
    scene_at,
)
from contact_state_estimator.tasks.enumeration import exactly
from contact_state_estimator.tasks.feasibility import CLEARANCE, Solver

ROOT = Path(__file__).resolve().parents[2]
TASK_FILE = ROOT / 'config' / 'tasks' / 'block_in_corner.yaml'


@pytest.fixture(scope='module')
def task():
    return load_task(TASK_FILE)


def situations(task):
    return [s.contacts for s in task.situations]


def test_at_the_drawn_pose_with_the_task_bounds_it_is_the_task_files_exact_feasibility(task):
    """Around (0, 0, 0) with the task's own bounds (centre O), the test is the loader's solver with exactness."""
    scene = task.geometry.scene
    unc = scene.groups['']
    got = compatible_at(task.geometry, situations(task), PlanarPose(0.0, 0.0, 0.0),
                        PoseBounds(unc.position, unc.orientation))
    solver = Solver(scene, list(task.geometry.contacts.values()))
    names = list(task.geometry.contacts)
    expected = [not members or (solver.feasible(list(members)) and
                                exactly(solver, list(members), [n for n in names if n not in members]))
                for members in situations(task)]
    assert got.tolist() == expected
    # The corner's three-contact situations never happen alone; nor do v1 in the corner and v2 tipped
    # against the step: where they hold, another contact is within CLEARANCE.
    assert sum(expected) == 10
    assert not any(got[j] for j, s in enumerate(task.situations) if len(s.contacts) == 3)


def test_far_from_everything_only_free(task):
    got = compatible_at(task.geometry, situations(task), PlanarPose(0.03, 0.03, 0.3), PoseBounds(0.001, 0.01))
    assert [n for n, ok in zip(task.situation_names, got) if ok] == ['free']


def test_on_the_floor_away_from_the_step(task):
    got = compatible_at(task.geometry, situations(task), PlanarPose(0.01, 0.0, 0.0), PoseBounds(0.001, 0.01))
    assert [n for n, ok in zip(task.situation_names, got) if ok] == ['free', 'v1_on_floor', 'v2_on_floor',
                                                                     'bottom_on_floor']


def test_the_reach_filter_only_drops_infeasible_contacts(task):
    rng = np.random.default_rng(3)
    for _ in range(20):
        pose = PlanarPose(*rng.uniform(-0.006, 0.006, 2), rng.uniform(-0.05, 0.05))
        scene, contacts = scene_at(task.geometry, pose, PoseBounds(0.001, 0.01))
        solver = Solver(scene, contacts)
        for name in out_of_reach(scene, contacts):
            assert not solver.feasible([name]), (pose, name)


def rot(theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def independent_exact_pose(data, members, pose, bounds, rng, tries=400):
    """Random poses near ``pose``: does one make exactly ``members`` touch (to 1e-9 m), without overlap?

    Independent of the package: the parts are placed with plain numpy and checked with shapely.
    """
    from scipy.optimize import least_squares
    from shapely.geometry import Polygon

    moving = np.array(data['moving']['polygon'], dtype=float)
    static = {k: np.array(v['polygon'], dtype=float) for k, v in data['static'].items()}
    contacts = data['basic_contacts']

    def place(q):   # the moving part's pose in the drawn frame -> static points in the moving frame
        x, y, yaw = q
        turn = rot(-yaw).T
        return {k: (v - (x, y)) @ turn for k, v in static.items()}

    def to_moving(q, point):   # one static point in the moving frame (as place does, in plain floats)
        c, s = math.cos(q[2]), math.sin(q[2])
        dx, dy = point[0] - q[0], point[1] - q[1]
        return c * dx + s * dy, -s * dx + c * dy

    def segment_gap(p, a, b):
        ex, ey = b[0] - a[0], b[1] - a[1]
        t = min(max(((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / (ex * ex + ey * ey), 0.0), 1.0)
        return math.hypot(a[0] + t * ex - p[0], a[1] + t * ey - p[1])

    ends = {}   # name -> (the vertex, the edge's two ends), each a moving point or a static one (placed by q)
    for name, spec in contacts.items():
        (vp, vi), (ep, ei) = spec['vertex'], spec['edge']
        poly = moving if vp != 'moving' else static[ep]
        ends[name] = (vp != 'moving', moving[vi] if vp == 'moving' else static[vp][vi], poly[ei],
                      poly[(ei + 1) % len(poly)])

    def gap(name, q):
        static_vertex, v, a, b = ends[name]
        if static_vertex:
            return segment_gap(to_moving(q, v), a, b)
        return segment_gap(v, to_moving(q, a), to_moving(q, b))

    lo = np.array([pose.x - bounds.position / math.sqrt(2), pose.y - bounds.position / math.sqrt(2),
                   pose.yaw - bounds.orientation])
    hi = np.array([pose.x + bounds.position / math.sqrt(2), pose.y + bounds.position / math.sqrt(2),
                   pose.yaw + bounds.orientation])
    for _ in range(tries):
        start = rng.uniform(lo, hi)
        sol = least_squares(lambda q: [gap(n, q) for n in members] + [0.0] * (3 - len(members)),
                            start, bounds=(lo, hi), xtol=1e-15, ftol=1e-15, gtol=1e-15)
        if max(gap(n, sol.x) for n in members) > 1e-9:
            continue
        if any(gap(n, sol.x) <= 2 * CLEARANCE for n in contacts if n not in members):
            continue
        block = Polygon(moving)
        if all(block.intersection(Polygon(p)).area < 1e-12 for p in place(sol.x).values()):
            return True
    return False


@pytest.mark.heavy(20)
def test_sound_against_an_independent_sampler(task):
    """Whatever exact pose the sampler finds near a measured pose, the test must allow (never exclude it)."""
    data = yaml.safe_load(TASK_FILE.read_text())
    rng = np.random.default_rng(11)
    bounds = PoseBounds(0.001, 0.01)
    checked = 0
    for pose in [PlanarPose(0.0, 0.0, 0.0), PlanarPose(0.0008, 0.0003, 0.004), PlanarPose(0.01, 0.0, 0.0),
                 PlanarPose(0.0, 0.0015, 0.0), PlanarPose(-0.0003, 0.0004, -0.008)]:
        got = compatible_at(task.geometry, situations(task), pose, bounds)
        for j, s in enumerate(task.situations):
            if s.contacts and not got[j]:
                assert not independent_exact_pose(data, list(s.contacts), pose, bounds, rng, tries=60), \
                    (pose, s.name)
                checked += 1
    assert checked > 10


def test_cells_are_cached_bounded_and_conservative(task):
    bounds = PoseBounds(0.001, 0.01)
    test = ConfigurationTest(task.geometry, situations(task), bounds)
    a = test.compatible(PlanarPose(0.01, 0.0, 0.0))
    b = test.compatible(PlanarPose(0.0102, 0.0001, 0.001))   # same cell
    assert a is b and test.solved == 1
    assert test.cached(PlanarPose(0.05, 0.05, 0.0)) is None
    # A cell's result holds for every pose in it: it allows at least what the exact test allows there.
    rng = np.random.default_rng(5)
    for _ in range(15):
        pose = PlanarPose(*rng.uniform(-0.003, 0.003, 2), rng.uniform(-0.02, 0.02))
        exact = compatible_at(task.geometry, situations(task), pose, bounds)
        assert not (exact & ~test.compatible(pose)).any(), pose
