"""Payload compensation (issue 40): the model against a direct computation, the estimator's use of it,
identification from made-up recordings, and the refusals."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from contact_state_estimator.errors import TaskError
from contact_state_estimator.estimation.estimator import OK, Estimator, build_config
from contact_state_estimator.estimation.fusion import PAYLOAD_STALE, Fusion, fusion_settings
from contact_state_estimator.estimation.payload import NOTHING, Payload, payload_of
from contact_state_estimator.estimation.payload_fit import PayloadFitError, fit_payload
from contact_state_estimator.estimation.payload_recording import turning_payload
from contact_state_estimator.tasks.sequences import MINI45_EPS

ROOT = Path(__file__).resolve().parents[2]
TASK = str(ROOT / 'config' / 'tasks' / 'block_in_corner.yaml')
#: The Mini45 preset's resolution on every raw axis: forces, then torques.
NOISE = (MINI45_EPS[0],) * 3 + (MINI45_EPS[2],) * 3
BIAS = (0.4, -1.1, 2.5, 0.03, -0.02, 0.011)
#: The axes of P that each plane takes as (first, second, normal).
AXES = {'xy': (0, 1, 2), 'yz': (1, 2, 0), 'zx': (2, 0, 1)}


def direct(payload: Payload, q) -> np.ndarray:
    """What the sensor reads of the payload, with scipy's rotations: R_WS = R(q) * (yaw about the normal)."""
    normal = np.zeros(3)
    normal[AXES[payload.plane][2]] = 1.0
    r_ws = Rotation.from_quat(q) * Rotation.from_rotvec(payload.sensor_yaw * normal)
    force = payload.mass * r_ws.inv().apply(np.asarray(payload.gravity))
    return np.hstack([force, np.cross(payload.centre_of_mass, force)])


@pytest.mark.parametrize('seed', range(4))
def test_the_reading_is_the_direct_computation(seed):
    rng = np.random.default_rng(seed)
    for _ in range(50):
        payload = Payload(float(rng.uniform(0.1, 5)), tuple(rng.uniform(-0.1, 0.1, 3)), tuple(rng.normal(size=3) * 5),
                          'pose', (0, 0, 0, 1), str(rng.choice(['xy', 'yz', 'zx'])), float(rng.uniform(-3, 3)))
        q = rng.normal(size=4) * rng.uniform(0.01, 100)   # any length: normalised
        expected = direct(payload, q / np.linalg.norm(q))
        assert np.allclose(payload.reading(q.tolist()), expected, atol=1e-12, rtol=1e-12)
        assert np.allclose(payload.readings(q[None]), expected, atol=1e-12, rtol=1e-12)
    assert payload.reading([0, 0, 0, 0]) is None and np.isnan(payload.readings(np.zeros((1, 4)))).all()
    assert Payload().reading([0, 0, 0, 0]) == NOTHING   # (no mass: nothing to subtract, whatever the pose)


def test_a_vertical_plane_and_a_small_turn_shift_the_force_as_the_issue_says():
    """1 kg, the task plane vertical (xz: gravity along the plane's second axis), a turn of 0.02 rad about the
    plane's normal: about 9.81 x 0.02 = 0.2 N across, three times the Mini45's epsilon."""
    payload = Payload(1.0, (0.0, 0.0, 0.0), (0.0, 0.0, -9.81), 'zx', (0, 0, 0, 1), 'zx', 0.0)
    level = np.array(payload.reading([0, 0, 0, 1]))
    turned = np.array(payload.reading(Rotation.from_rotvec([0, 0.02, 0]).as_quat().tolist()))
    assert abs(abs(turned[0] - level[0]) - 9.81 * math.sin(0.02)) < 1e-9
    assert abs(turned[0] - level[0]) > 3 * MINI45_EPS[0]


@pytest.mark.parametrize('sign', [1, -1])
@pytest.mark.parametrize('plane', ['xy', 'yz', 'zx'])
def test_the_estimator_subtracts_it_before_the_bias_the_plane_the_sign_and_the_pose(sign, plane):
    values = {'task_file': TASK, 'reaction_sign': sign, 'plane': plane, 'sensor_pose': [0.01, 0.02, 0.5],
              'bias.force': list(BIAS[:3]), 'bias.torque': list(BIAS[3:]), 'payload.mass': 1.5,
              'payload.centre_of_mass': [0.01, -0.02, 0.05]}
    estimator = Estimator(build_config(values))
    assert estimator.payload == NOTHING and not estimator.orientation_known   # no pose yet: nothing subtracted
    rng = np.random.default_rng(3)
    q = rng.normal(size=4)
    assert estimator.set_orientation(q.tolist()) and estimator.orientation_known
    raw = rng.normal(size=6) * [5, 5, 5, 0.2, 0.2, 0.2]
    a, b, n = AXES[plane]
    clean = raw - direct(estimator.config.payload, q / np.linalg.norm(q)) - np.array(BIAS)
    planar = sign * clean[[a, b, 3 + n]]
    status, x, y, z, wrench, _ = estimator.in_plane(raw.tolist(), '')
    assert status == OK and np.allclose([x, y, z], planar, atol=1e-12)
    assert np.allclose(wrench, estimator.config.sensor.task_wrench(planar), atol=1e-12)
    batch = estimator.classify([raw[:3]], [raw[3:]])   # the batch path: the same numbers, bit for bit
    assert batch.wrench[0].tolist() == list(wrench)
    kept = estimator.payload
    assert not estimator.set_orientation([0.0, 0.0, 0.0, 0.0]) and estimator.payload == kept
    rows = estimator.payload_rows(np.array([q, [0, 0, 0, 0]]))
    assert np.allclose(rows[0], kept) and np.allclose(rows[1], kept)


def test_a_fixed_mount_needs_no_pose_and_a_new_set_keeps_the_orientation():
    q = Rotation.from_rotvec([0.3, -0.2, 0.1]).as_quat().tolist()
    fixed = Estimator(build_config({'task_file': TASK, 'payload.mass': 2.0, 'payload.orientation_source': 'fixed',
                                    'payload.fixed_orientation': q}))
    assert fixed.orientation_known and np.allclose(fixed.payload, direct(fixed.config.payload, q))
    assert fixed.set_orientation([1.0, 0.0, 0.0, 0.0]) and np.allclose(fixed.payload, direct(fixed.config.payload, q))
    moving = Estimator(build_config({'task_file': TASK, 'payload.mass': 2.0}))
    moving.set_orientation(q)
    changed = Estimator(build_config({'task_file': TASK, 'payload.mass': 3.0}))
    changed.warm_from(moving)   # what the node does with each new parameter set
    assert changed.orientation_known and np.allclose(changed.payload, direct(changed.config.payload, q))


@pytest.mark.parametrize(('values', 'message'), [
    ({'payload.mass': -1.0}, 'payload.mass must be >= 0'),
    ({'payload.mass': math.nan}, 'payload.mass must be finite'),
    ({'payload.mass': 1e4}, 'payload.mass must be <= 1000'),
    ({'payload.centre_of_mass': [0.0, 0.0]}, 'payload.centre_of_mass must be a list of 3 numbers'),
    ({'payload.centre_of_mass': [0.0, math.inf, 0.0]}, 'payload.centre_of_mass[1] must be finite'),
    ({'gravity': [0.0, 0.0, -981.0]}, 'gravity[2] must be >= -100'),
    ({'payload.orientation_source': 'tf'}, 'payload.orientation_source must be one of pose, fixed'),
    ({'payload.fixed_orientation': [0, 0, 1]}, 'payload.fixed_orientation must be a list of 4 numbers'),
    ({'payload.mass': 1.0, 'payload.orientation_source': 'fixed', 'payload.fixed_orientation': [0, 0, 0, 0]},
     'payload.fixed_orientation must be a quaternion of nonzero length'),
])
def test_bad_payload_parameters_are_refused_with_a_reason(values, message):
    with pytest.raises(TaskError, match=message.replace('[', r'\[').replace(']', r'\]')):
        build_config({'task_file': TASK, **values})


def test_the_stale_note_says_the_payload_was_compensated():
    values = {'payload.mass': 1.0}
    config = build_config({'task_file': TASK, **values})
    assert PAYLOAD_STALE in Fusion(config.task, fusion_settings(config.values)).stale
    plain = build_config({'task_file': TASK})
    assert PAYLOAD_STALE not in Fusion(plain.task, fusion_settings(plain.values)).stale
    assert payload_of(config.values).describe(False).endswith('no orientation received yet, nothing subtracted')


@pytest.mark.parametrize(('plane', 'yaw', 'pushes'), [('xy', 0.0, 0), ('zx', 0.7, 0), ('yz', -1.2, 6)])
def test_identification_recovers_a_known_payload_at_the_presets_noise(plane, yaw, pushes):
    """Within 1 % of the mass and 1 mm of the centre of mass, with the Mini45's resolution as noise on every
    axis, a constant bias, and (last case) contact pushes that the fit trims as outliers."""
    truth = Payload(0.8, (0.012, -0.025, 0.071), (0.0, 0.0, -9.81), 'pose', (0, 0, 0, 1), plane, yaw)
    rec = turning_payload(truth, BIAS, NOISE, seconds=8.0, pushes=pushes, seed=7)
    fit = fit_payload(rec.force, rec.torque, truth.gravity_in_sensor(rec.orientation))
    assert abs(fit.mass - truth.mass) <= 0.01 * truth.mass, fit.mass
    assert np.linalg.norm(np.subtract(fit.centre_of_mass, truth.centre_of_mass)) <= 1e-3, fit.centre_of_mass
    assert np.allclose(fit.bias_force, BIAS[:3], atol=0.02) and np.allclose(fit.bias_torque, BIAS[3:], atol=1e-3)
    assert max(fit.residual[:3]) < NOISE[0] and max(fit.residual[3:]) < NOISE[3]
    assert fit.dropped >= (1 if pushes else 0) and fit.dropped <= rec.pushed.sum() + 50
    assert all(1 <= c < 100 for c in fit.condition)


def test_orientations_that_span_too_little_are_refused():
    truth = Payload(1.0, (0.0, 0.0, 0.05), (0.0, 0.0, -9.81))
    still = turning_payload(truth, BIAS, NOISE, seconds=2.0, amplitude=0.0)
    with pytest.raises(PayloadFitError, match='span too little to identify the mass'):
        fit_payload(still.force, still.torque, truth.gravity_in_sensor(still.orientation))
    # turned about one axis only (x): gravity moves in one plane, along one direction to first order
    n = 1000
    angles = 0.3 * np.sin(np.linspace(0, 6, n))
    q = Rotation.from_rotvec(np.outer(angles, [1.0, 0.0, 0.0])).as_quat()
    reading = truth.readings(q) + np.array(BIAS)
    with pytest.raises(PayloadFitError, match='span too little to identify the centre of mass'):
        fit_payload(reading[:, :3], reading[:, 3:], truth.gravity_in_sensor(q))
    with pytest.raises(PayloadFitError, match='only 5 usable samples'):
        fit_payload(reading[:5, :3], reading[:5, 3:], truth.gravity_in_sensor(q[:5]))
    flipped = turning_payload(truth, BIAS, NOISE, seconds=4.0)
    with pytest.raises(PayloadFitError, match='fitted mass is -'):
        fit_payload(-flipped.force, -flipped.torque, truth.gravity_in_sensor(flipped.orientation))
