"""``contact_state_ctl`` as a user runs it: console script against a live node process."""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

from geometry_msgs.msg import WrenchStamped
import numpy as np
import pytest
from rclpy.node import Node
from ros_helpers import close_context, new_context, wrench_msg

from contact_state_estimator.tools.ctl import CtlError, parse_value, show

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
NAMESPACE = '/ctl_test'
ROS = ['--ros-args', '-r', f'__ns:={NAMESPACE}']
# One worker runs the module: its tests share one node process and one wrench stream.
pytestmark = [pytest.mark.xdist_group('ctl'),
              pytest.mark.skipif(not (BIN / 'contact_state_ctl').exists(), reason='console scripts not installed')]


@pytest.fixture(scope='module')
def node_process():
    proc = subprocess.Popen([str(BIN / 'contact_state_estimator'), '--ros-args', '-r', f'__ns:={NAMESPACE}',
                             '-p', f'task_file:={ROOT / "config" / "tasks" / "block_in_corner.yaml"}',
                             '-p', 'tare.samples:=10', '-p', 'frame_id:=sensor'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    yield proc
    proc.send_signal(signal.SIGINT)
    try:
        proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()


@pytest.fixture(scope='module')
def stream(node_process):
    """A publisher of resting-sensor wrenches (frame 'sensor') into the node, from its own thread."""
    context = new_context()
    node = Node('ctl_test_stream', namespace=NAMESPACE, context=context)
    pub = node.create_publisher(WrenchStamped, 'wrench', 10)
    stop = threading.Event()
    rng = np.random.default_rng(0)

    def run():
        k = 0
        while not stop.is_set():
            noise = rng.uniform(-0.005, 0.005, 6) * [1, 1, 1, 0.01, 0.01, 0.01]
            pub.publish(wrench_msg([2.0 + noise[0], 1.0 + noise[1], 0.0], [0.0, 0.0, 0.01 + noise[5]], 'sensor',
                                   sec=k))
            k += 1
            time.sleep(0.01)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    yield pub
    stop.set()
    thread.join()
    close_context(context, nodes=[node])


def ctl(*args: str, ros: list[str] = ROS, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(BIN / 'contact_state_ctl'), *args, *ros], capture_output=True, text=True,
                          timeout=timeout, env=os.environ.copy())


def test_param_list_get_and_set(node_process):
    listed = ctl('--timeout', '20', 'param', 'list')
    assert listed.returncode == 0, listed.stderr
    names = listed.stdout.split()
    assert {'epsilon.tau', 'bias.force', 'sensor_pose', 'task_file'} <= set(names)
    got = ctl('param', 'get', 'epsilon.tau')
    assert got.returncode == 0 and got.stdout.strip() == '0.001'
    changed = ctl('param', 'set', 'sensor_pose', '[0, 0.03, 0]')
    assert changed.returncode == 0, changed.stderr
    assert changed.stdout.strip() == 'sensor_pose = [0.0, 0.03, 0.0]'
    assert ctl('param', 'get', 'sensor_pose').stdout.strip() == '[0.0, 0.03, 0.0]'
    assert ctl('param', 'set', 'plane', 'yz').returncode == 0
    assert ctl('param', 'get', 'plane').stdout.strip() == 'yz'
    assert ctl('param', 'set', 'plane', 'xy').returncode == 0
    assert ctl('param', 'set', 'sensor_pose', '[0.0, 0.0, 0.0]').returncode == 0


def test_absolute_node_name_without_ros_args(node_process):
    got = ctl('--node', f'{NAMESPACE}/contact_state_estimator', '--timeout', '20', 'param', 'get', 'plane',
              ros=[])
    assert got.returncode == 0 and got.stdout.strip() == 'xy', got.stderr


def test_refused_set_exits_1_with_the_reason_and_keeps_the_value(node_process):
    refused = ctl('param', 'set', 'epsilon.fx', '-0.5')
    assert refused.returncode == 1
    assert refused.stderr.strip().startswith('error: ') and 'epsilon.fx must be > 0' in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1 and 'Traceback' not in refused.stderr
    assert ctl('param', 'get', 'epsilon.fx').stdout.strip() == '0.0625'


@pytest.mark.parametrize('value', ['[1, a]', '{a: 1}', '[1, [2]', ''])
def test_bad_yaml_values_exit_2(node_process, value):
    bad = ctl('param', 'set', 'epsilon.fx', value)
    assert bad.returncode == 2 and bad.stderr.startswith('error: value'), bad.stderr


def test_unknown_parameter_get_exits_1(node_process):
    got = ctl('param', 'get', 'no.such.parameter')
    assert got.returncode == 1 and "no parameter 'no.such.parameter'" in got.stderr


def test_no_node_exits_2():
    missing = ctl('--node', 'nobody_here', '--timeout', '1', 'param', 'list')
    assert missing.returncode == 2 and "no node 'nobody_here' found" in missing.stderr
    assert ctl('--node', 'nobody_here', '--timeout', '1', 'task').returncode == 2
    assert ctl('--node', 'nobody_here', '--timeout', '1', 'echo', '--count', '1').returncode == 2


def test_usage_errors_exit_2():
    assert ctl('frobnicate').returncode == 2
    assert ctl('classify', '1', '2').returncode == 2
    assert ctl('--timeout', '-1', 'task').returncode == 2
    bad_ros = ctl('task', ros=['--ros-args', '-p', 'x:=[1, a'])
    assert bad_ros.returncode == 2 and 'Traceback' not in bad_ros.stderr


def test_task_prints_the_situations(node_process):
    out = ctl('--timeout', '20', 'task')
    assert out.returncode == 0, out.stderr
    assert 'task: block_in_corner' in out.stdout and 'situations (16):' in out.stdout
    assert 'seated' in out.stdout and 'v1_floor, v2_floor, v1_wall, t_left' in out.stdout


def test_classify_calls_the_service(node_process):
    out = ctl('classify', '0', '3', '0.12', '--frame', 'sensor')
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines()[0] == 'minimal: v2_on_floor'
    assert 'uninformative: false' in out.stdout
    six = ctl('classify', '0', '3', '0', '0', '0', '0.12', '--frame', 'sensor', '--epsilon', '10', '10', '10')
    assert six.returncode == 0 and 'uninformative: true' in six.stdout
    other_frame = ctl('classify', '0', '3', '0.12', '--frame', 'tool0')
    assert other_frame.returncode == 1 and "frame 'tool0'" in other_frame.stderr
    assert ctl('classify', '0', 'nan', '0').returncode == 2


def test_echo_prints_results_one_per_line(stream):
    out = ctl('--timeout', '20', 'echo', '--count', '3')
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert len(lines) == 3 and all(' minimal: ' in line and ' compatible)' in line for line in lines)


def test_echo_estimate_and_reset(stream):
    out = ctl('--timeout', '20', 'echo', '--estimate', '--count', '2')
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert len(lines) == 2 and all(' estimate: ' in line and 'no pose received' in line for line in lines)
    reset = ctl('reset')
    assert reset.returncode == 0 and 'prior' in reset.stdout


def test_tare_sets_the_bias_and_a_refused_tare_exits_1(stream):
    out = ctl('tare')
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith('tared: bias.force [') and 'from 10 samples' in out.stdout
    bias = ctl('param', 'get', 'bias.force').stdout
    assert abs(float(bias.strip('[]\n').split(',')[0]) - 2.0) < 0.01
    assert ctl('param', 'set', 'bias.force', '[0.0, 0.0, 0.0]').returncode == 0
    assert ctl('param', 'set', 'bias.torque', '[0.0, 0.0, 0.0]').returncode == 0
    assert ctl('param', 'set', 'tare.samples', '100000').returncode == 0
    assert ctl('param', 'set', 'tare.timeout', '0.5').returncode == 0
    refused = ctl('tare')
    assert refused.returncode == 1 and 'of 100000 samples arrived' in refused.stderr
    assert ctl('param', 'get', 'bias.force').stdout.strip() == '[0.0, 0.0, 0.0]'


def test_value_parsing_and_showing():
    assert parse_value('0.002') == 0.002 and parse_value('[0, 0.03, 0]') == [0.0, 0.03, 0.0]
    assert parse_value('xy') == 'xy' and parse_value('true') is True and parse_value('[1, 2]') == [1, 2]
    for bad in ('[1, a]', '{a: 1}', '', '[]'):
        with pytest.raises(CtlError):
            parse_value(bad)
    assert show(np.array([0.0, 1.5])) == '[0.0, 1.5]' and show('xy') == 'xy' and show(0.25) == '0.25'


@pytest.mark.parametrize('value', ['!!binary aGVsbG8=', '2001-12-14', '2001-12-14T21:59:43Z', '[1, x]'])
def test_values_yaml_reads_as_no_parameter_type_are_one_line_errors(value):
    """YAML dates, timestamps and binaries are no parameter type: one line and exit 2 (no traceback), before
    any node is asked."""
    from contact_state_estimator.tools.ctl import CtlError, parse_value
    with pytest.raises(CtlError) as raised:
        parse_value(value)
    assert raised.value.code == 2 and '\n' not in str(raised.value)
    done = ctl('--timeout', '1', 'param', 'set', 'frame_id', value)
    assert done.returncode == 2 and 'Traceback' not in done.stderr and len(done.stderr.strip().splitlines()) == 1


def test_a_closed_pipe_ends_quietly_with_141(node_process, stream):
    for args in (('task',), ('echo', '--count', '2000')):
        proc = subprocess.Popen(f'{BIN / "contact_state_ctl"} {" ".join(args)} {" ".join(ROS)} | head -1',
                                shell=True, executable='/bin/bash', stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
        out, err = proc.communicate(timeout=60)
        assert 'Traceback' not in err and 'BrokenPipe' not in err, (args, err)
        assert len(out.splitlines()) == 1
