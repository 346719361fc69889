"""Fusion: the configuration filter (with its pose timeout), the tracker, reset, and the single-sample path."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from contact_state_estimator import load_task
from contact_state_estimator.estimation.fusion import NO_GEOMETRY, NO_POSE, Fusion, FusionSettings, fusion_settings
from contact_state_estimator.estimation.parameters import DEFAULTS
from contact_state_estimator.estimation.poses import planar_pose
from contact_state_estimator.tasks.configuration import PlanarPose

ROOT = Path(__file__).resolve().parents[2]
GEOMETRIC = ROOT / 'config' / 'tasks' / 'block_in_corner.yaml'
EXPLICIT = ROOT / 'config' / 'tasks' / 'block_in_corner_explicit.yaml'


@pytest.fixture(scope='module')
def task():
    return load_task(GEOMETRIC)


def everything(task, n=1):
    return np.ones((n, len(task.situations)), dtype=bool)


def test_without_a_pose_configuration_does_not_filter_and_says_so(task):
    fusion = Fusion(task, FusionSettings())
    out = fusion.update(everything(task, 3), np.array([1.0, 1.001, 1.002]))
    assert out.fused.all() and not out.configuration_used.any() and out.note == [NO_POSE] * 3


def test_a_fresh_pose_filters_and_an_old_one_does_not(task):
    fusion = Fusion(task, FusionSettings(pose_timeout=0.1))
    fusion.set_pose(PlanarPose(0.03, 0.03, 0.3), 10.0)   # far from everything: only free
    out = fusion.update(everything(task, 3), np.array([10.05, 10.1, 10.25]))
    free = task.situation_names.index('free')
    assert out.configuration_used.tolist() == [True, True, False]
    assert out.fused[0].tolist() == [j == free for j in range(len(task.situations))]
    assert out.fused[2].all() and 'pose_timeout (0.1 s)' in out.note[2] and out.note[0] == ''
    assert task.situation_names[out.estimate[1]] == 'free'


def test_an_explicit_task_has_no_configuration():
    fusion = Fusion(load_task(EXPLICIT), FusionSettings())
    fusion.set_pose(PlanarPose(0.0, 0.0, 0.0), 0.0)
    out = fusion.update(np.ones((1, 16), dtype=bool), np.array([0.0]))
    assert out.note == [NO_GEOMETRY] and not out.configuration_used.any()


def test_update_one_equals_update(task):
    a, b = Fusion(task, FusionSettings()), Fusion(task, FusionSettings())
    rng = np.random.default_rng(2)
    flags = rng.uniform(size=(40, len(task.situations))) < 0.6
    stamps = 5.0 + np.arange(40) * 1e-3
    for fusion in (a, b):
        fusion.set_pose(PlanarPose(0.01, 0.0, 0.0), 5.0)
    batch = a.update(flags, stamps)
    for k in range(40):
        fused, used, note, estimate, time_in = b.update_one(flags[k], float(stamps[k]))
        assert fused.tolist() == batch.fused[k].tolist() and used == batch.configuration_used[k]
        assert note == batch.note[k] and estimate == batch.estimate[k]
        assert time_in == pytest.approx(batch.time_in_estimate[k])
    np.testing.assert_allclose(a.tracker.belief, b.tracker.belief)


def test_reset_restarts_from_the_prior_at_the_next_sample(task):
    fusion = Fusion(task, FusionSettings())
    only = np.zeros((1, len(task.situations)), dtype=bool)
    only[0, task.situation_names.index('seated')] = True
    for k in range(30):
        fusion.update(only, np.array([k * 1e-3]))
    fusion.request_reset()
    assert task.situation_names[fusion.tracker.estimate] == 'seated'   # not before a sample
    out = fusion.update(everything(task), np.array([0.031]))
    assert task.situation_names[out.estimate[0]] == 'free'


def test_no_tracker_when_disabled(task):
    settings = fusion_settings({**DEFAULTS, 'tracking.enabled': False})
    fusion = Fusion(task, settings)
    out = fusion.update(everything(task, 2), np.array([0.0, 0.001]))
    assert fusion.tracker is None and out.estimate.tolist() == [-1, -1] and out.posterior.shape == (2, 0)


@pytest.mark.parametrize(('plane', 'position', 'quaternion', 'expected'), [
    ('xy', (1, 2, 3), (0, 0, np.sin(0.2), np.cos(0.2)), (1, 2, 0.4)),
    ('yz', (1, 2, 3), (np.sin(0.2), 0, 0, np.cos(0.2)), (2, 3, 0.4)),
    ('zx', (1, 2, 3), (0, np.sin(0.2), 0, np.cos(0.2)), (3, 1, 0.4)),
    ('xy', (1, 2, 3), (0, 0, 2 * np.sin(0.2), 2 * np.cos(0.2)), (1, 2, 0.4)),   # not normalised
])
def test_planar_pose_on_each_plane(plane, position, quaternion, expected):
    pose = planar_pose(position, quaternion, plane)
    assert (pose.x, pose.y, pose.yaw) == pytest.approx(expected)


@pytest.mark.parametrize(('position', 'quaternion'), [((np.nan, 0, 0), (0, 0, 0, 1)), ((0, 0, 0), (0, 0, 0, 0)),
                                                      ((0, 0, 0), (0, np.inf, 0, 1))])
def test_unusable_poses(position, quaternion):
    assert planar_pose(position, quaternion) is None
