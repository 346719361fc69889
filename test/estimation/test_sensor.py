"""Sensor-frame conversions and the exact rotated resolution box."""

import math

import numpy as np
import pytest
from random_tasks import random_task, random_wrenches
from reference import reference_compatible

from contact_state_estimator import BasicContact
from contact_state_estimator.estimation.sensor import SensorModel


@pytest.mark.parametrize(('plane', 'expected'), [
    ('xy', [1.0, 2.0, 6.0]), ('yz', [2.0, 3.0, 4.0]), ('zx', [3.0, 1.0, 5.0])])
def test_plane_selects_components(plane, expected):
    model = SensorModel(plane=plane)
    assert model.planar([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]).tolist() == expected


def test_reaction_sign_flips_everything():
    assert SensorModel(reaction_sign=-1).planar([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]).tolist() == [-1, -2, -6]


def test_pose_hand_computed():
    # Sensor at (1, 2), rotated +90 deg: sensor x is task y.  A sensor force (1, 0) with no torque
    # is the task force (0, 1) through (1, 2): tau = x fy - y fx = 1.
    model = SensorModel(pose=(1.0, 2.0, math.pi / 2))
    assert model.task_wrench(np.array([1.0, 0.0, 0.0])) == pytest.approx([0.0, 1.0, 1.0])
    # A pure sensor torque stays a pure torque.
    assert model.task_wrench(np.array([0.0, 0.0, 0.5])) == pytest.approx([0.0, 0.0, 0.5])
    # Sensor force (0, 1) is task (-1, 0) through (1, 2): tau = -(2)(-1) = 2.
    assert model.task_wrench(np.array([0.0, 1.0, 0.0])) == pytest.approx([-1.0, 0.0, 2.0])


def _rotated_box_reference(contacts, sensor_wrench, eps, pose):
    """LP reference in the sensor frame: each contact's model expressed in sensor axes.

    A point r of the task frame is R^T (r - p) in the sensor frame, a direction theta is
    theta - yaw.  The box is axis-aligned there, as the reference requires.
    """
    x, y, yaw = pose
    rot = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    moved = [BasicContact(k.name, (k.region - [x, y]) @ rot, k.normal - yaw, k.friction,
                          k.normal_uncertainty) for k in contacts]
    return reference_compatible(moved, sensor_wrench, eps)


@pytest.mark.parametrize('seed', range(3))
def test_rotated_box_is_classified_exactly(seed):
    rng = np.random.default_rng(500 + seed)
    task = random_task(rng, n_contacts=3)
    model = SensorModel(pose=(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-math.pi, math.pi)))
    view = task.seen_from(model.to_task)
    eps = rng.uniform(0.05, 0.3, 3)
    # Wrenches generated in the task frame, then expressed in the sensor frame.
    sensor = random_wrenches(rng, task, eps, 25) @ np.linalg.inv(model.to_task).T
    got = view.classify_batch(sensor, eps)
    by_name = {c.name: c for c in task.contacts}
    checked = 0
    for i, w in enumerate(sensor):
        for j, situation in enumerate(task.situations):
            ref = _rotated_box_reference([by_name[n] for n in situation.contacts], w, eps, model.pose)
            if ref is not None:
                checked += 1
                assert ref == bool(got[i, j]), (situation.name, w)
    assert checked > 150


def test_identity_view_equals_task():
    rng = np.random.default_rng(9)
    task = random_task(rng, n_contacts=3)
    eps = np.array([0.1, 0.1, 0.1])
    w = random_wrenches(rng, task, eps, 50)
    assert np.array_equal(task.seen_from(np.eye(3)).classify_batch(w, eps), task.classify_batch(w, eps))
