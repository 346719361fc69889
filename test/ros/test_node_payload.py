"""Payload compensation live (issue 40): a 1 kg tool turning in a vertical task plane reads free, a set of the
payload takes effect (or is refused and changes nothing), and ~/tare measures the bias without the weight."""

from __future__ import annotations

import time

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.parameter import Parameter
from ros_helpers import ROOT, send, start, until, wrench_msg
from std_srvs.srv import Trigger

from contact_state_estimator.estimation.payload import Payload
from contact_state_estimator.estimation.payload_recording import turned
from contact_state_estimator.tasks.sequences import MINI45_EPS

EXPLICIT = str(ROOT / 'config' / 'tasks' / 'block_in_corner_explicit.yaml')
#: The task plane vertical: plane zx takes (force.z, force.x, torque.y), and gravity is along -z of the pose frame.
PAYLOAD = {'payload.mass': 1.0, 'payload.centre_of_mass': [0.01, -0.004, 0.03], 'plane': 'zx'}
PARAMS = {'task_file': EXPLICIT, 'epsilon.fx': MINI45_EPS[0], 'epsilon.fy': MINI45_EPS[1],
          'epsilon.tau': MINI45_EPS[2], **PAYLOAD}
MODEL = Payload(1.0, (0.01, -0.004, 0.03), (0.0, 0.0, -9.81), 'pose', (0, 0, 0, 1), 'zx', 0.0)
BIAS = [0.3, -0.2, 0.5, 0.01, -0.004, 0.002]


def pose_at(q, k: int) -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = 'world'
    msg.header.stamp.sec, msg.header.stamp.nanosec = 100, k * 1_000_000
    msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z, msg.pose.orientation.w = map(float, q)
    return msg


def turning(node, probe, count: int, seed: int = 0, bias=(0.0,) * 6, amplitude: float = 0.05):
    """``count`` poses turning about every axis by ``amplitude`` rad, each followed by the wrench the payload
    gives there (noise inside half the resolution box): the results."""
    rng = np.random.default_rng(seed)
    angles = amplitude * np.sin(np.outer(np.arange(count) / 9.0, [1.0, 1.3, 0.7]) + rng.uniform(0, 6, 3))
    orientations = turned((0, 0, 0, 1), angles)
    noise = np.array([MINI45_EPS[0]] * 3 + [MINI45_EPS[2]] * 3) / 2
    results = []
    for k, q in enumerate(orientations):
        poses = node.stats.poses
        probe.pose_pub.publish(pose_at(q, k))
        assert until(lambda poses=poses: node.stats.poses > poses), 'pose not taken'
        six = np.array(MODEL.reading(q.tolist())) + np.array(bias) + rng.uniform(-1, 1, 6) * noise
        results += send(node, probe, [wrench_msg(six[:3], six[3:], 'sensor', 100, k * 1_000_000)])
    return results


def free_share(results) -> float:
    return float(np.mean([r.uninformative or list(r.minimal) == ['free'] for r in results]))


def test_a_turning_payload_reads_free_and_a_set_takes_effect_or_is_refused(ros):
    node, probe = start(ros, **PARAMS)
    assert probe.spin_until(lambda: probe.pose_pub.get_subscription_count() > 0)
    results = turning(node, probe, 120)
    assert len(results) == 120 and free_share(results) == 1.0
    assert node._snapshot.estimator.orientation_known
    # off: the weight (9.81 N in the plane) now reads as a contact
    (result,) = node.set_parameters([Parameter('payload.mass', value=0.0)])
    assert result.successful and node.config.payload.mass == 0.0
    assert free_share(turning(node, probe, 20, seed=1)) == 0.0
    # a bad value is refused with a reason, and the effective payload stays
    (result,) = node.set_parameters([Parameter('payload.mass', value=-1.0)])
    assert not result.successful and 'payload.mass must be >= 0' in result.reason
    (result,) = node.set_parameters([Parameter('payload.mass', value=1.0)])
    assert result.successful and node.config.payload.mass == 1.0
    assert free_share(turning(node, probe, 20, seed=2)) == 1.0   # the orientation was kept across the sets


def test_tare_measures_the_bias_with_the_payload_removed(ros):
    node, probe = start(ros, **PARAMS, **{'tare.samples': 20})
    assert probe.spin_until(lambda: probe.pose_pub.get_subscription_count() > 0)
    turning(node, probe, 5, bias=BIAS)   # an orientation is known (the last of these poses)
    q = turned((0, 0, 0, 1), np.array([[0.05, -0.03, 0.02]]))[0]
    probe.pose_pub.publish(pose_at(q, 10))
    assert until(lambda: np.allclose(node._snapshot.estimator.payload, MODEL.reading(q.tolist())))
    rest = np.array(MODEL.reading(q.tolist())) + np.array(BIAS)
    import threading
    stop = threading.Event()

    def stream() -> None:
        k = 20
        while not stop.is_set():
            probe.pub.publish(wrench_msg(rest[:3], rest[3:], 'sensor', 100, k * 1_000_000))
            k += 1
            time.sleep(0.002)
    thread = threading.Thread(target=stream, daemon=True)
    thread.start()
    try:
        client = probe.node.create_client(Trigger, '/contact_state_estimator/tare')
        answer = probe.call(client, Trigger.Request(), timeout=15)
    finally:
        stop.set()
        thread.join()
    assert answer.success, answer.message
    assert node.config.bias_force == pytest.approx(BIAS[:3], abs=1e-9)
    assert node.config.bias_torque == pytest.approx(BIAS[3:], abs=1e-9)
