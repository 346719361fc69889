"""The compiled sample step: the same results as Estimator.sample and then Fusion.update_one, bit for bit."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from random_tasks import random_task, random_wrenches

from contact_state_estimator import compiled, load_task
from contact_state_estimator.estimation.estimator import FRAME_MISMATCH, NON_FINITE, OK, Estimator, build_config
from contact_state_estimator.estimation.fusion import Fusion, FusionSettings
from contact_state_estimator.estimation.sample_step import SampleStep
from contact_state_estimator.estimation.tracking import TrackingSettings
from contact_state_estimator.tasks.configuration import PlanarPose

ROOT = Path(__file__).resolve().parents[2]
GEOMETRIC = ROOT / 'config' / 'tasks' / 'block_in_corner.yaml'

pytestmark = pytest.mark.skipif(compiled.loops() is None, reason=f'the loops are not compiled: {compiled.status()}')


def _pair(task, values, settings):
    """Two estimators and fusions of one configuration: one for each path."""
    config = build_config({'task_file': 'x', **values}, loader=lambda _: task)
    return (Estimator(config), Fusion(task, settings)), (Estimator(config), Fusion(task, settings))


def _same(task, values, settings, readings, stamps, poses=(), resets=()):
    """Feed both paths the same readings; every output and the trackers' state must be identical."""
    (est_a, fusion_a), (est_b, fusion_b) = _pair(task, values, settings)
    step = SampleStep.of(est_b, fusion_b)
    assert step is not None
    poses = dict(poses)
    seen = set()   # (configuration used, estimate): what the run went through
    for k, ((six, frame), stamp) in enumerate(zip(readings, stamps)):
        if k in poses:
            for fusion in (fusion_a, fusion_b):
                fusion.set_pose(*poses[k])
        if k in resets:
            fusion_a.request_reset()
            fusion_b.request_reset()
        a = est_a.sample(six, frame)
        b, tracked = step.run(six, frame, fusion_b, stamp)
        assert a.status == b.status
        if a.status != OK:
            assert tracked is None
            continue
        assert a.wrench == b.wrench and a.uninformative == b.uninformative and a.key == b.key
        assert np.array_equal(a.compatible, b.compatible) and np.array_equal(a.minimal, b.minimal)
        fused, used, note, estimate, time_in = fusion_a.update_one(a.compatible, stamp)
        assert np.array_equal(fused, tracked[0]) and tracked[0].dtype == np.bool_
        assert (used, note, estimate, time_in) == tracked[1:], k
        seen.add((used, estimate))
        assert np.array_equal(fusion_a.tracker.belief, fusion_b.tracker.belief), k   # bit for bit
        assert (fusion_a.tracker.estimate, fusion_a.tracker.changed_at, fusion_a.tracker.last_stamp) == \
               (fusion_b.tracker.estimate, fusion_b.tracker.changed_at, fusion_b.tracker.last_stamp)
    return fusion_b, seen


def _readings(rng, task, eps, count):
    rows = random_wrenches(rng, task, eps, count)
    out = []
    for row in rows:
        six = [0.0] * 6
        six[0], six[1], six[5] = (float(v) for v in row)
        out.append((six, 'block'))
    return out


def test_random_tasks_with_the_awkward_samples():
    rng = np.random.default_rng(11)
    eps = np.array([0.1, 0.1, 0.05])
    values = {'epsilon.fx': 0.1, 'epsilon.fy': 0.1, 'epsilon.tau': 0.05, 'frame_id': 'block'}
    for trial in range(8):
        task = random_task(rng, n_contacts=3 + trial % 2, opposed=trial % 2 == 0)
        readings = _readings(rng, task, eps, 120)
        readings += [([0.0] * 6, 'block'),                                  # the zero wrench: everything
                     ([0.1, -0.1, 0.0, 0.0, 0.0, 0.05], 'block'),           # the box's corner on zero
                     ([0.0, 3.0, 0.0, 0.0, 0.0, 0.0], 'block'),             # zero torque, straddled
                     ([math.nan, 0.0, 0.0, 0.0, 0.0, 0.0], 'block'),         # not finite: not tracked
                     ([0.0, 0.0, math.inf, 0.0, 0.0, 0.0], 'block'),         # off the plane, still refused
                     ([1e308, 1e308, 0.0, 0.0, 0.0, 0.0], 'block'),          # finite, overflows in the sum
                     ([0.0, 3.0, 0.0, 0.0, 0.0, 0.1], 'tool'),               # another frame: not tracked
                     ([0.0, 3.0, 0.0, 0.0, 0.0, 0.1], 'block')]
        # stamps with jitter, a repeat, a step back, and a gap beyond the tracker's longest step
        stamps = (10.0 + np.cumsum(rng.uniform(0.0, 2e-3, len(readings)))).tolist()
        stamps[5] = stamps[4]
        stamps[9] = stamps[8] - 0.01
        stamps[40:] = [s + 5.0 for s in stamps[40:]]
        _, seen = _same(task, values, FusionSettings(), readings, stamps, resets={30, 31, 77})
        assert len({estimate for _, estimate in seen}) > 1   # the estimate moved


def test_the_statuses_match():
    task = load_task(GEOMETRIC)
    (est, fusion), _ = _pair(task, {'frame_id': 'block'}, FusionSettings())
    step = SampleStep.of(est, fusion)
    assert step.run([0.0, 3.0, 0.0, 0.0, 0.0, 0.1], 'tool', fusion, 0.0)[0].status == FRAME_MISMATCH
    assert step.run([0.0, math.nan, 0.0, 0.0, 0.0, 0.1], 'block', fusion, 0.0)[0].status == NON_FINITE
    assert fusion.tracker.last_stamp is None   # neither was tracked


def test_poses_fresh_and_old_with_a_sensor_and_a_bias():
    task = load_task(GEOMETRIC)
    rng = np.random.default_rng(5)
    values = {'epsilon.fx': 0.2, 'epsilon.fy': 0.2, 'epsilon.tau': 0.004, 'sensor_pose': [0.01, -0.02, 0.3],
              'reaction_sign': -1, 'bias.force': [0.1, -0.2, 0.3], 'bias.torque': [0.0, 0.0, 0.01]}
    readings = [(rng.normal(0.0, 3.0, 6).tolist(), '') for _ in range(150)] + [([0.1, -0.2, 0.0, 0.0, 0.0, 0.01], '')]
    stamps = (1.0 + np.arange(len(readings)) * 1e-3).tolist()
    poses = {20: (PlanarPose(0.0, 0.0, 0.0), 1.02),      # seated: it filters
             60: (PlanarPose(0.03, 0.03, 0.3), 1.06),    # far from everything: only free
             100: (PlanarPose(0.0, 0.0, 0.0), 0.5)}      # too old: not used, and the note says so
    fusion, seen = _same(task, values, FusionSettings(pose_timeout=0.1), readings, stamps, poses, resets={70})
    assert fusion.poses == 3 and {used for used, _ in seen} == {True, False}


def test_none_without_a_tracker_or_compiled_loops(monkeypatch):
    task = load_task(GEOMETRIC)
    (est, _), _ = _pair(task, {}, FusionSettings())
    assert SampleStep.of(est, Fusion(task, FusionSettings(tracking=None))) is None
    monkeypatch.setenv(compiled.ENV, 'off')
    compiled.reset()
    try:
        assert SampleStep.of(Estimator(est.config), Fusion(task, FusionSettings(tracking=TrackingSettings()))) is None
    finally:
        monkeypatch.delenv(compiled.ENV)
        compiled.reset()
