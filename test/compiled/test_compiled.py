"""The compiled inner loops: loaded when numba is, the numpy path otherwise, and the same results either way."""

from __future__ import annotations

from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest
from random_tasks import random_task, random_wrenches

from contact_state_estimator import compiled, load_task
from contact_state_estimator.compiled import inner_loops as source
from contact_state_estimator.estimation.tracking import Tracker, TrackingSettings

CORNER = 'config/tasks/block_in_corner.yaml'
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def fresh():
    """compiled's choice made again in the test, and made again afterwards (the environment restored)."""
    compiled.reset()
    yield
    compiled.reset()


def test_numba_is_used_where_installed():
    pytest.importorskip('numba')
    assert compiled.loops() is not None
    assert compiled.status().startswith('compiled (numba ')
    task = load_task(CORNER)
    task.flags_one(np.array([0.0, 3.0, 0.1]), np.array([0.0625, 0.0625, 0.001]))
    assert task._kernel(None).loops is compiled.loops()


#: In a process of its own (numba not yet imported): the loops load without numba's BLAS probe importing scipy.linalg;
#: scipy's BLAS module, numba's np.dot and the loops themselves work afterwards.
WITHOUT_PROBE = """
import sys
import numpy as np
from contact_state_estimator import compiled
assert compiled.loops() is not None and compiled.status().startswith('compiled')
print(sorted(name for name in sys.modules if name.startswith('scipy.linalg')))   # (numba checks scipy's version)
assert compiled.BLAS_PROBE not in sys.modules   # (the probe's stand-in is gone)
import numba
import scipy.linalg.cython_blas
dot = numba.njit(lambda a, b: np.dot(a, b))
print(dot(np.arange(3.0), np.arange(3.0)))
"""


def test_the_loops_load_without_numbas_blas_probe():
    pytest.importorskip('numba')
    pytest.importorskip('scipy')
    done = subprocess.run([sys.executable, '-c', WITHOUT_PROBE], capture_output=True, text=True, timeout=300,
                          cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split('\n')[:2] == ['[]', '5.0']   # no scipy.linalg module; then BLAS's dot


def test_environment_can_turn_it_off(fresh, monkeypatch):
    monkeypatch.setenv(compiled.ENV, 'off')
    assert compiled.loops() is None
    assert compiled.status() == f'numpy ({compiled.ENV}=off)'
    task = load_task(CORNER)
    assert task.classify([0.0, 3.0, 0.1], [0.0625, 0.0625, 0.001])   # the numpy path answers
    assert task._kernel(None).loops is None


def test_without_numba_the_numpy_path_runs(fresh, monkeypatch):
    monkeypatch.delenv(compiled.ENV, raising=False)
    monkeypatch.setitem(sys.modules, 'numba', None)   # import numba raises ImportError
    assert compiled.loops() is None
    assert compiled.status().startswith('numpy (numba not available: ')
    assert Tracker(load_task(CORNER), TrackingSettings()).loops is None


def test_a_compiler_failure_leaves_the_numpy_path(fresh, monkeypatch):
    pytest.importorskip('numba')
    monkeypatch.delenv(compiled.ENV, raising=False)

    def broken(numba):
        raise TypeError('no such type')
    monkeypatch.setattr(compiled, '_signatures', broken)
    assert compiled.loops() is None
    assert 'failed to compile: no such type' in compiled.status()


def _numpy_path(kernel):
    """Flags of one sample on the kernel's numpy path (whatever it uses by default)."""
    def flags(x, y, z, eps):
        kept = kernel.loops, kernel._loops_checked
        kernel.loops, kernel._loops_checked = None, True
        try:
            return kernel.evaluate_xyz(x, y, z, eps)
        finally:
            kernel.loops, kernel._loops_checked = kept
    return flags


def _awkward(rng, task, eps):
    """Random wrenches (origin-grazing boxes, zero torque straddled), and boxes that touch an axis exactly."""
    rows = list(random_wrenches(rng, task, eps, 60))
    rows += [np.array([eps[0], 0.0, 0.0]), np.array([0.0, -eps[1], eps[2]]), np.array([0.0, 0.0, eps[2] * 1.5]),
             np.array([eps[0] * 1.0000001, 0.0, 0.0]), np.array([0.0, 2.0, -eps[2]])]
    return rows


@pytest.mark.parametrize('opposed', [False, True])
def test_the_loop_gives_the_numpy_flags(opposed):
    """The loop's source, run as Python (no compiler needed), and the kernel's default path (compiled where
    numba is): equal to the numpy path."""
    rng = np.random.default_rng(5 + opposed)
    for _ in range(25):
        task = random_task(rng, n_contacts=int(rng.integers(2, 5)), opposed=opposed)
        eps = rng.uniform(0.02, 0.3, 3)
        kernel = task._kernel(None)
        numpy_flags = _numpy_path(kernel)
        index = kernel.index_arrays()
        for w in _awkward(rng, task, eps):
            x, y, z = (float(v) for v in w)
            expected = numpy_flags(x, y, z, eps)
            if not (abs(x) <= eps[0] and abs(y) <= eps[1] and abs(z) <= eps[2]):   # (the loop never sees these)
                got = source.separating_axis_flags(kernel._augmented, *index, x, y, z)
                assert got.tolist() == expected.tolist()
            assert kernel.evaluate_xyz(x, y, z, eps).tolist() == expected.tolist()


def _pair(task, settings):
    numpy_tracker, compiled_tracker = Tracker(task, settings), Tracker(task, settings)
    numpy_tracker.loops = None
    if compiled_tracker.loops is None:   # no numba: the loop's source, run as Python
        compiled_tracker.loops = compiled.Loops(source.separating_axis_flags, source.tracker_step, source.sample_step,
                                                'python')
    return numpy_tracker, compiled_tracker


@pytest.mark.parametrize('outlier_rate', [0.01, 1e-120, 5e-324])
def test_the_step_gives_the_numpy_filter(outlier_rate):
    """Same estimates, beliefs within rounding: random flags, repeated and jittered stamps, lists, read-only
    arrays, and (with a tiny outlier rate) likelihoods that would underflow if they were not scaled."""
    rng = np.random.default_rng(11)
    task = load_task(CORNER)
    a, b = _pair(task, TrackingSettings(mean_dwell=0.05, outlier_rate=outlier_rate))
    n = len(a.prior)
    stamp = 0.0
    for k in range(3000):
        fused = rng.random(n) < 0.3
        if k % 50 < 10:
            fused[:] = False          # every situation ruled out: the belief decays (and underflows)
        if k % 7 == 0:
            fused = fused.tolist()    # a plain list
        elif k % 11 == 0:
            fused.flags.writeable = False
        stamp += (0.0, 1e-3, 2.5e-3, 0.7)[k % 4] * (1 + 0.01 * rng.random())
        assert a.step(fused, stamp) == b.step(fused, stamp)
        np.testing.assert_allclose(b.belief, a.belief, rtol=1e-12, atol=1e-300)
        assert a.changed_at == b.changed_at and a.last_stamp == b.last_stamp and a.outside == b.outside
    assert a.time_in_estimate(stamp) == b.time_in_estimate(stamp)


def test_the_sample_step_is_the_flags_the_pose_and_the_step():
    """sample_step, as Python and compiled where numba is: the flags (all True when the box holds zero),
    and-ed with the pose's where it is used, then the tracker step; exactly as the two loops one after the other."""
    rng = np.random.default_rng(17)
    task = load_task(CORNER)
    kernel = task._kernel(None)
    tracker = Tracker(task, TrackingSettings(mean_dwell=0.05))
    move, explain, proper, rate, prior = tracker.model
    eps = np.array([0.0625, 0.0625, 0.002])
    arrays = (kernel._augmented_for(eps), *kernel.index_arrays())
    loops = compiled.loops()
    ways = [source.sample_step] + ([loops.sample_step] if loops is not None else [])
    belief = prior.copy()
    n = len(prior)
    for k in range(300):
        x, y, z = rng.normal(0.0, (3.0, 3.0, 0.1)).tolist() if k % 10 else (0.01, -0.02, 0.001)
        everything = abs(x) <= eps[0] and abs(y) <= eps[1] and abs(z) <= eps[2]
        pose = rng.random(n) < 0.7
        use_pose = bool(k % 3)
        dt = (0.0, 1e-3, 0.3)[k % 3]
        outside = k % 5
        flags = np.ones(n, dtype=bool) if everything else source.separating_axis_flags(*arrays, x, y, z)
        fused = flags & pose if use_pose else flags.copy()
        weight = (1.0, 0.5, 0.05)[k % 3]
        current = (k % 7) - 1
        estimate, posterior, run = source.tracker_step(belief, move, explain, proper, rate, prior, fused, dt, weight,
                                                       0.01, 1e-300, 1e-9, outside, 3, current, 10.0)
        for way in ways:
            got = way(*arrays, x, y, z, everything, pose, use_pose, belief, move, explain, proper, rate, prior, dt,
                      weight, 0.01, 1e-300, 1e-9, outside, 3, current, 10.0)
            assert got[0].tolist() == flags.tolist() and got[1].tolist() == fused.tolist()
            assert int(got[2]) == estimate and int(got[4]) == run
            np.testing.assert_allclose(got[3], posterior, rtol=1e-13, atol=0.0)
        belief = posterior


def _convex_polygon(rng, centre, radius, n):
    angles = np.sort(rng.uniform(0, 2 * np.pi, n))
    return centre + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)


@pytest.mark.parametrize('compiled_too', [False, True])
def test_convex_overlap_is_shapelys_intersection(compiled_too):
    """Area and perimeter of the clipped convex polygons, against shapely: overlapping, nested, disjoint,
    touching along an edge and at a vertex, either orientation of the subject."""
    from shapely.geometry import Polygon
    rng = np.random.default_rng(21)
    loops = compiled.loops()
    if compiled_too and (loops is None or loops.convex_overlap is None):
        pytest.skip('numba is not installed')
    overlap = loops.convex_overlap if compiled_too else source.convex_overlap
    for k in range(300):
        clip = _convex_polygon(rng, rng.uniform(-1, 1, 2), rng.uniform(0.2, 1.0), int(rng.integers(3, 8)))
        m = int(rng.integers(3, 8))
        subject = _convex_polygon(rng, rng.uniform(-1.5, 1.5, 2), rng.uniform(0.05, 1.5), m)
        if k % 5 == 0:   # an edge of the clip shared exactly
            subject = np.vstack([clip[1], clip[0], clip[0] + (clip[0] - clip[1])[::-1] * [1, -1]])
        if k % 2:
            subject = subject[::-1]
        area, length = overlap(np.ascontiguousarray(clip), np.ascontiguousarray(subject[None]))
        common = Polygon(clip).intersection(Polygon(subject))
        assert area[0] == pytest.approx(common.area, abs=1e-12)
        if common.area > 1e-9:
            assert length[0] == pytest.approx(common.length, rel=1e-9)
