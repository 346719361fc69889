"""realtime.cpu_wakeup_latency_us: the node's PM QoS request on the CPUs' wake-up latency.

The request itself is checked against the kernel's own device where this
process may write it (root, as on this project's CI machines); the node's
bookkeeping (start, set, refusal, release) also against a stand-in file and
a device that cannot be opened, so that it is covered everywhere.
"""

from __future__ import annotations

import os
import struct

import pytest
from rclpy.parameter import Parameter
from ros_helpers import send, start, wrench_msg

from contact_state_estimator.estimation.parameters import SPECS
from contact_state_estimator.ros import cpu_latency
from contact_state_estimator.ros.cpu_latency import DEVICE, PARAMETER, CpuLatencyRequest, failure_text, in_force

NAME = 'realtime.cpu_wakeup_latency_us'
WRITABLE = os.access(DEVICE, os.W_OK)
needs_device = pytest.mark.skipif(not WRITABLE, reason=f'{DEVICE} is not writable here (needs root)')


@pytest.fixture
def stand_in(tmp_path, monkeypatch):
    """A regular file in the device's place: what was written can be read back."""
    path = tmp_path / 'cpu_dma_latency'
    path.write_bytes(b'')
    monkeypatch.setattr(cpu_latency, 'DEVICE', str(path))
    return path


@pytest.fixture
def no_device(tmp_path, monkeypatch):
    path = tmp_path / 'missing' / 'cpu_dma_latency'
    monkeypatch.setattr(cpu_latency, 'DEVICE', str(path))
    return path


def test_a_request_writes_32_bit_microseconds_and_holds_the_file_until_released(stand_in):
    request = CpuLatencyRequest()
    assert not request.held and request.describe() == 'no request'
    request.hold(7)
    assert request.held and request.value == 7 and request.describe() == f'7 us requested ({stand_in})'
    assert stand_in.read_bytes() == struct.pack('=i', 7)
    request.hold(3)   # a new value replaces the old on the same open file, as the device wants
    assert stand_in.read_bytes() == struct.pack('=i', 7) + struct.pack('=i', 3)
    request.release()
    request.release()   # twice is harmless
    assert not request.held and request.value == -1


def test_a_request_that_cannot_be_made_raises_and_holds_nothing(no_device):
    request = CpuLatencyRequest()
    with pytest.raises(FileNotFoundError):
        request.hold(0)
    assert not request.held and request.value == -1
    assert request.failure == failure_text(0, FileNotFoundError(2, 'No such file or directory'), str(no_device))
    assert request.describe() == f'no request ({request.failure})'
    with pytest.raises(ValueError, match='>= 0'):
        request.hold(-1)


def test_the_module_names_the_node_parameter():
    assert PARAMETER == NAME and SPECS[PARAMETER].default == cpu_latency.NO_REQUEST


def test_the_failure_text_names_the_parameter_value_device_and_cure():
    text = failure_text(0, PermissionError(13, 'Permission denied'), DEVICE)
    assert text.startswith(f'{NAME}: cannot request 0 us on {DEVICE}: Permission denied')
    assert 'root' in text and 'udev' in text
    assert 'udev' not in failure_text(0, FileNotFoundError(2, 'No such file or directory'), '/x')


@needs_device
def test_the_kernel_enforces_the_request_while_it_is_held():
    before = in_force()
    request = CpuLatencyRequest()
    request.hold(5)
    try:
        assert in_force() <= 5
    finally:
        request.release()
    assert in_force() == before


@needs_device
def test_the_node_holds_the_start_value_changes_it_when_set_and_ends_it_when_destroyed(ros):
    before = in_force()
    node, probe = start(ros, **{NAME: 0})
    assert node.cpu_latency.value == 0 and in_force() == 0
    assert send(node, probe, [wrench_msg([0, 3, 0], [0, 0, 0.12])])   # and it classifies as before
    assert node.set_parameters([Parameter(NAME, value=4)])[0].successful
    assert node.cpu_latency.value == 4 and in_force() == min(4, before)
    assert node.set_parameters([Parameter(NAME, value=-1)])[0].successful
    assert not node.cpu_latency.held and in_force() == before
    assert node.set_parameters([Parameter(NAME, value=0)])[0].successful
    assert in_force() == 0
    node.destroy_node()
    ros[2].remove(node)
    assert in_force() == before


def test_the_default_makes_no_request(ros, stand_in):
    node, _ = start(ros)
    assert not node.cpu_latency.held and stand_in.read_bytes() == b''


def test_start_and_set_through_the_node(ros, stand_in):
    node, _ = start(ros, **{NAME: 20})
    assert node.cpu_latency.value == 20 and stand_in.read_bytes() == struct.pack('=i', 20)
    first = node.cpu_latency
    assert node.set_parameters([Parameter(NAME, value=0)])[0].successful
    assert node.cpu_latency.value == 0 and not first.held   # the new request made, the old one ended
    assert node.set_parameters([Parameter('epsilon.fx', value=0.1)])[0].successful
    assert node.cpu_latency.value == 0   # other parameters leave the request alone
    node.destroy_node()
    ros[2].remove(node)
    assert not node.cpu_latency.held


def test_a_start_value_the_kernel_refuses_is_reported_and_the_node_runs_without_it(ros, no_device):
    node, probe = start(ros, **{NAME: 0})
    assert not node.cpu_latency.held
    assert send(node, probe, [wrench_msg([0, 3, 0], [0, 0, 0.12])])
    node.publish_diagnostics()
    assert probe.spin_until(lambda: any(kv.key == 'cpu wake-up latency' for d in probe.diagnostics
                                        for s in d.status for kv in s.values))
    (text,) = {kv.value for d in probe.diagnostics for s in d.status for kv in s.values
               if kv.key == 'cpu wake-up latency'}
    assert text.startswith(f'no request ({NAME}: cannot request 0 us on {no_device}: No such file')


def test_a_set_the_kernel_refuses_is_rejected_and_the_old_request_stays(ros, stand_in, monkeypatch, tmp_path):
    node, _ = start(ros, **{NAME: 10})
    held = node.cpu_latency
    monkeypatch.setattr(cpu_latency, 'DEVICE', str(tmp_path / 'missing' / 'cpu_dma_latency'))
    node.cpu_latency.device = cpu_latency.DEVICE   # as if the device had gone (or lost its permission)
    (result,) = node.set_parameters([Parameter(NAME, value=0)])
    assert not result.successful
    assert result.reason.startswith(f'{NAME}: cannot request 0 us on {cpu_latency.DEVICE}: No such file')
    assert node.get_parameter(NAME).value == 10
    assert node.cpu_latency is held and held.held and held.value == 10
    assert node.set_parameters([Parameter('epsilon.fx', value=0.1)])[0].successful   # the rest still works


@pytest.mark.parametrize('value', [-2, 1_000_001, 0.5, True])
def test_values_out_of_range_or_type_are_rejected(ros, stand_in, value):
    node, _ = start(ros)
    (result,) = node.set_parameters([Parameter(NAME, value=value)])
    assert not result.successful and NAME in result.reason
    assert not node.cpu_latency.held
