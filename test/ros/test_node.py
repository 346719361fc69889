"""The node over real Fast DDS, in one process: each test its own Context and executor."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from ros_helpers import Probe, new_context, wrench_msg

from contact_state_estimator import TaskError, load_task
from contact_state_estimator.estimation.estimator import FRAME_MISMATCH, NON_FINITE
from contact_state_estimator.estimation.sensor import SensorModel
from contact_state_estimator.ros.node import ContactStateEstimatorNode
from contact_state_estimator.tasks.synthetic import labelled_samples

ROOT = Path(__file__).resolve().parents[2]
TASK = str(ROOT / 'config' / 'tasks' / 'block_in_corner.yaml')
EPS = (0.0625, 0.0625, 0.0007)


@pytest.fixture
def ros():
    context = new_context()
    executor = SingleThreadedExecutor(context=context)
    yield context, executor
    executor.shutdown()
    rclpy.try_shutdown(context=context)


def start(ros, **params) -> tuple[ContactStateEstimatorNode, Probe]:
    context, executor = ros
    values = {'task_file': TASK, 'epsilon.fx': EPS[0], 'epsilon.fy': EPS[1], 'epsilon.tau': EPS[2], **params}
    node = ContactStateEstimatorNode(
        context=context, parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
    executor.add_node(node)
    probe = Probe(context, executor)
    probe.connect(node)
    return node, probe


def send(node, probe, msgs):
    """Publish one at a time, waiting until the node has taken each; return the new results."""
    first, classified = len(probe.results), node.stats.classified
    for msg in msgs:
        seen = node.stats.received
        probe.pub.publish(msg)
        assert probe.spin_until(lambda seen=seen: node.stats.received > seen), 'sample not received'
    probe.spin_until(lambda: len(probe.results) - first >= node.stats.classified - classified, 5.0)
    return probe.results[first:]


def test_results_equal_the_library_in_order_with_stamp_and_frame(ros):
    node, probe = start(ros)
    task = load_task(TASK)
    samples = labelled_samples(np.random.default_rng(1), task, np.array(EPS), 2)
    msgs = [wrench_msg([w[0], w[1], 0.0], [0.0, 0.0, w[2]], 'block', sec=100 + i, nanosec=7 * i)
            for i, (_, w) in enumerate(samples)]
    results = send(node, probe, msgs)
    assert len(results) == len(samples)
    for i, ((label, w), result) in enumerate(zip(samples, results)):
        assert result['stamp'] == {'sec': 100 + i, 'nanosec': 7 * i}
        assert result['frame_id'] == 'block' and result['task'] == 'block_in_corner'
        assert result['compatible'] == task.classify(w, EPS)
        assert label in result['compatible']


def test_negative_epsilon_is_rejected_through_the_parameter_service(ros):
    node, probe = start(ros)
    client = probe.node.create_client(SetParameters, '/contact_state_estimator/set_parameters')
    assert client.wait_for_service(timeout_sec=10.0)
    request = SetParameters.Request(parameters=[Parameter('epsilon.fx', value=-0.1).to_parameter_msg()])
    future = client.call_async(request)
    assert probe.spin_until(future.done)
    (result,) = future.result().results
    assert result.successful is False
    assert 'epsilon.fx' in result.reason
    assert node.get_parameter('epsilon.fx').value == EPS[0]
    assert node.config.eps == EPS
    assert len(send(node, probe, [wrench_msg([0, 3, 0], [0, 0, 0.12])])) == 1   # still working


@pytest.mark.parametrize(('name', 'value', 'reason'), [
    ('epsilon.tau', 0.0, 'epsilon.tau must be finite and > 0'),
    ('epsilon.fy', math.inf, 'epsilon.fy'),
    ('sensor_pose', [0.0, 1.0], 'sensor_pose must be [x, y, yaw]'),
    ('plane', 'xz', 'plane must be one of'),
    ('reaction_sign', 0, 'reaction_sign'),
])
def test_invalid_sets_are_rejected_and_old_values_stay(ros, name, value, reason):
    node, _ = start(ros)
    old = node.get_parameter(name).value
    (result,) = node.set_parameters([Parameter(name, value=value)])
    assert result.successful is False and reason in result.reason
    assert node.get_parameter(name).value == old


def test_bad_task_file_is_rejected_and_the_old_task_kept(ros, tmp_path):
    node, probe = start(ros)
    bad = tmp_path / 'bad.yaml'
    bad.write_text('task: broken\nbasic_contacts: {}\nsituations: {free: []}\n')
    (result,) = node.set_parameters([Parameter('task_file', value=str(bad))])
    assert result.successful is False
    assert f'{bad}: basic_contacts: expected at least one basic contact' in result.reason
    assert node.get_parameter('task_file').value == TASK
    assert node.config.task.name == 'block_in_corner'
    assert send(node, probe, [wrench_msg([0, 3, 0], [0, 0, 0.12])])[0]['task'] == 'block_in_corner'
    # A good file replaces the task completely.
    good = tmp_path / 'other.yaml'
    good.write_text(Path(TASK).read_text().replace('task: block_in_corner', 'task: renamed'))
    (result,) = node.set_parameters([Parameter('task_file', value=str(good))])
    assert result.successful is True
    assert send(node, probe, [wrench_msg([0, 3, 0], [0, 0, 0.12])])[0]['task'] == 'renamed'


def test_relative_task_file_resolves_against_installed_config(ros, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    node, _ = start(ros, task_file='block_in_corner.yaml')
    assert node.config.task.name == 'block_in_corner'


def test_nan_samples_are_skipped_and_counted(ros):
    node, probe = start(ros)
    results = send(node, probe, [wrench_msg([math.nan, 1, 0], [0, 0, 0]),
                                 wrench_msg([0, 1, 0], [0, 0, math.inf]),
                                 wrench_msg([0, 3, 0], [0, 0, 0.12])])
    assert len(results) == 1
    assert node.stats.skipped[NON_FINITE] == 2 and node.stats.classified == 1


def test_frame_mismatch_is_skipped(ros):
    node, probe = start(ros, frame_id='block')
    results = send(node, probe, [wrench_msg([0, 3, 0], [0, 0, 0.12], 'tool0'),
                                 wrench_msg([0, 3, 0], [0, 0, 0.12], 'block')])
    assert [r['frame_id'] for r in results] == ['block']
    assert node.stats.skipped[FRAME_MISMATCH] == 1


def test_empty_result_is_published_and_counted(ros):
    node, probe = start(ros)
    results = send(node, probe, [wrench_msg([0, -30, 0], [0, 0, 0])])   # pulling the block up
    assert results[0]['compatible'] == [] and node.stats.empty == 1


def test_node_survives_absurd_values(ros):
    node, probe = start(ros)
    results = send(node, probe, [wrench_msg([1e308, -1e308, 1e308], [1e308, 1e308, -1e308]),
                                 wrench_msg([0, 3, 0], [0, 0, 0.12])])
    assert len(results) == 2


def test_sensor_pose_reaction_sign_and_plane(ros):
    pose = [0.05, -0.02, math.pi / 2]
    node, probe = start(ros, sensor_pose=pose, reaction_sign=-1, plane='yz')
    task = load_task(TASK)
    # A wrench of 'v2_on_floor' in the task frame: 4 N straight up through v2 = (0.04, -0.03).
    task_wrench = np.array([0.0, 4.0, 0.04 * 4.0])
    # By hand: sensor at (0.05, -0.02) rotated +90 deg, so the task's +y is the sensor's +x.
    # Sensor force (4, 0); torque about the sensor origin: (0.04 - 0.05) * 4 = -0.04.
    sensor_planar = np.array([4.0, 0.0, -0.04])
    model = SensorModel(tuple(pose), -1, 'yz')
    assert model.task_wrench(sensor_planar) == pytest.approx(task_wrench)
    # plane yz reads (force.y, force.z, torque.x); the sensor reports the opposite force.
    raw_force, raw_torque = [0.0, -4.0, 0.0], [0.04, 0.0, 0.0]
    (result,) = send(node, probe, [wrench_msg(raw_force, raw_torque)])
    expected = task.seen_from(model.to_task).classify(sensor_planar, EPS)
    assert result['compatible'] == expected
    assert 'v2_on_floor' in expected


def test_diagnostics_content(ros):
    node, probe = start(ros)
    send(node, probe, [wrench_msg([0, 3, 0], [0, 0, 0.12]), wrench_msg([math.nan, 0, 0], [0, 0, 0])])
    node.publish_diagnostics()
    assert probe.spin_until(lambda: any(
        s.values and dict((kv.key, kv.value) for kv in s.values).get('samples classified') == '1'
        for d in probe.diagnostics for s in d.status))
    status = next(s for d in probe.diagnostics for s in d.status
                  if dict((kv.key, kv.value) for kv in s.values).get('samples classified') == '1')
    values = {kv.key: kv.value for kv in status.values}
    assert status.name == 'contact_state_estimator: classification'
    assert values['samples skipped (non-finite)'] == '1'
    assert values['samples skipped (frame mismatch)'] == '0'
    assert values['empty results'] == '0'
    assert float(values['classification time mean (us)']) > 0
    assert float(values['classification time max (us)']) >= float(values['classification time mean (us)'])
    assert 'input rate (Hz)' in values
    assert values['task'] == 'block_in_corner'
    assert values['epsilon (fx N, fy N, tau N*m)'] == '0.0625, 0.0625, 0.0007'
    assert values['rotated box bound'].startswith('none: exact')
    assert status.level == bytes([1])   # a skipped sample is worth a warning


def test_bad_task_file_at_start_raises(ros, tmp_path):
    context, _ = ros
    with pytest.raises(TaskError, match='cannot read task file'):
        ContactStateEstimatorNode(context=context, parameter_overrides=[
            Parameter('task_file', value=str(tmp_path / 'missing.yaml'))])


def test_result_json_is_valid_json_with_awkward_names():
    import json

    from contact_state_estimator.estimation.estimator import result_json
    text = result_json(3, 4, 'fr"ame', 'ta\\sk', ['a "b"', 'ü'])
    assert json.loads(text) == {'stamp': {'sec': 3, 'nanosec': 4}, 'frame_id': 'fr"ame', 'task': 'ta\\sk',
                                'compatible': ['a "b"', 'ü']}
