"""Hostile parameter sets and inputs (issue 11): refused with a reason, old values kept, node alive."""

from __future__ import annotations

import os
from pathlib import Path
import threading
import time

from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from ros_helpers import TASK, send, start, wrench_msg
from task_files import GOOD

from contact_state_estimator.ros import node as node_module

PUSH = ([0.0, 3.0, 0.0], [0.0, 0.0, 0.12])


def _refused_and_alive(node, probe, name: str, value, reason: str) -> str:
    old = node.get_parameter(name).value
    start_time = time.monotonic()
    (result,) = node.set_parameters([Parameter(name, value=value)])
    assert time.monotonic() - start_time < 5.0, 'the set took too long'
    assert result.successful is False
    assert reason in result.reason, result.reason
    assert '\n' not in result.reason
    assert node.get_parameter(name).value == old
    assert node.config.task.name == 'block_in_corner'
    assert send(node, probe, [wrench_msg(*PUSH)])[0].task == 'block_in_corner'   # still classifying
    return str(result.reason)


def test_a_tilde_path_of_an_unknown_user(ros):
    node, probe = start(ros)
    _refused_and_alive(node, probe, 'task_file', '~nosuchuser_cse/x.yaml', '~nosuchuser_cse/x.yaml')


def test_a_400_digit_normal(ros, tmp_path):
    node, probe = start(ros)
    path = tmp_path / 'big.yaml'
    path.write_text(GOOD.replace('normal: 1.5', 'normal: ' + '9' * 400))
    _refused_and_alive(node, probe, 'task_file', str(path), 'basic_contacts.a.normal')


def test_yaml_nested_400_deep(ros, tmp_path):
    node, probe = start(ros)
    path = tmp_path / 'deep.yaml'
    path.write_text('task: ' + '[' * 400 + ']' * 400 + '\n')
    _refused_and_alive(node, probe, 'task_file', str(path), 'nested deeper')


def test_a_fifo_at_runtime_is_refused_at_once(ros, tmp_path):
    node, probe = start(ros)
    fifo = tmp_path / 'fifo.yaml'
    os.mkfifo(fifo)
    _refused_and_alive(node, probe, 'task_file', str(fifo), 'it is a FIFO, not a regular file')


def test_a_situation_of_100_contacts_is_refused_quickly(ros, tmp_path):
    node, probe = start(ros)
    contacts = ''.join(f'  c{i}:\n    region: [[{i * 0.001}, 0]]\n    normal: 1.5\n' for i in range(100))
    path = tmp_path / 'many.yaml'
    path.write_text(f'task: t\nbasic_contacts:\n{contacts}situations:\n  all: [{", ".join(f"c{i}" for i in range(100))}]\n')
    _refused_and_alive(node, probe, 'task_file', str(path), 'at most 16 basic contacts')


def test_no_exception_escapes_the_parameter_callback(ros, monkeypatch):
    node, probe = start(ros)

    def broken(*args, **kwargs):
        raise RuntimeError('something unforeseen')

    monkeypatch.setattr(node_module, 'build_config', broken)
    _refused_and_alive(node, probe, 'epsilon.fx', 0.1, 'RuntimeError: something unforeseen')


def test_sensor_pose_can_be_set_through_the_parameter_service(ros):
    """The service hands rclpy a DOUBLE_ARRAY, which rclpy turns into array('d')."""
    node, probe = start(ros)
    client = probe.node.create_client(SetParameters, '/contact_state_estimator/set_parameters')
    for pose in ([0.0, 0.0, 0.0], [0.0, 0.03, 0.1]):
        msg = ParameterMsg(name='sensor_pose', value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                                                                   double_array_value=pose))
        (result,) = probe.call(client, SetParameters.Request(parameters=[msg])).results
        assert result.successful, result.reason
        assert node.config.sensor.pose == tuple(pose)
    assert len(send(node, probe, [wrench_msg(*PUSH)])) == 1


def test_many_long_frame_ids_do_not_grow_memory(ros):
    """Every distinct frame_id is answered, and nothing keeps them: the caches are bounded in bytes."""
    node, probe = start(ros, frame_id='')
    encoder = node._snapshot.encoder
    long_frames = [f'{i:06d}' + 'x' * 60_000 for i in range(60)]
    results = send(node, probe, [wrench_msg(*PUSH, frame) for frame in long_frames])
    assert [r.header.frame_id for r in results] == long_frames
    assert sum(len(chunk) for chunk, _ in encoder._frames.values()) <= 16 * 260   # (padded to 4)
    assert encoder._cached_bytes <= encoder.CACHE_BYTES
    assert sum(len(k[1]) + len(v) for k, v in encoder._middles.items()) <= encoder.CACHE_BYTES
    # Beyond MAX_STRING (64 KiB) a frame_id is not decoded: the message is skipped and counted.
    send(node, probe, [wrench_msg(*PUSH, 'y' * 100_000)])
    assert node.stats.malformed == 1


def test_a_slow_task_load_does_not_stall_the_input(ros, tmp_path):
    """While a geometric task derives (about a second), samples keep being classified with the old task."""
    node, probe = start(ros)
    geometric = tmp_path / 'geometric.yaml'
    geometric.write_text(Path(TASK).read_text().replace('task: block_in_corner', 'task: reloaded'))
    outcome: list = []
    setter = threading.Thread(target=lambda: outcome.append(
        node.set_parameters([Parameter('task_file', value=str(geometric))])[0]))
    before = node.stats.classified
    setter.start()
    during = 0
    while setter.is_alive():
        probe.pub.publish(wrench_msg(*PUSH))
        probe.spin_until(lambda: False, 0.01)
        if setter.is_alive():
            during = node.stats.classified - before
    setter.join()
    assert outcome[0].successful, outcome[0].reason
    assert during >= 10, f'only {during} samples classified during the load'
    assert send(node, probe, [wrench_msg(*PUSH)])[0].task == 'reloaded'
