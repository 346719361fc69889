"""The console script as a separate process: params file, DDS, SIGINT, exit codes."""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from ros_helpers import Probe, close_context, interrupt, new_context, wrench_msg

from contact_state_estimator.ros.blas_threads import ENV_VARIABLES as BLAS_ENV

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = Path(sys.executable).parent / 'contact_state_estimator'
pytestmark = pytest.mark.skipif(not SCRIPT.exists(), reason='console script not installed in this Python')


def test_console_script_with_params_file_answers_then_exits_0_on_sigint(tmp_path):
    params = tmp_path / 'params.yaml'
    params.write_text(
        'contact_state_estimator:\n  ros__parameters:\n'
        f'    task_file: {ROOT / "config" / "tasks" / "block_in_corner.yaml"}\n'
        '    epsilon:\n      fx: 0.0625\n      fy: 0.0625\n      tau: 0.0007\n'
        "    frame_id: ''\n")
    env = {k: v for k, v in os.environ.items() if k not in BLAS_ENV}   # (a user's own BLAS setting is kept)
    proc = subprocess.Popen([str(SCRIPT), '--ros-args', '--params-file', str(params)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    context = new_context()
    executor = SingleThreadedExecutor(context=context)
    try:
        probe = Probe(context, executor)
        probe.connect()
        results: list = []
        deadline = time.monotonic() + 20
        while not results and time.monotonic() < deadline:   # until discovery completes both ways
            probe.pub.publish(wrench_msg([0.0, 3.0, 0.0], [0.0, 0.0, 0.12], 'block', sec=5))
            probe.spin_until(lambda: bool(probe.results), 0.5)
            results = probe.results
        assert results, 'no result from the node process'
        assert results[0].task == 'block_in_corner' and results[0].header.stamp.sec == 5
        assert 'v2_on_floor' in results[0].compatible
        # the console script runs numpy's BLAS on one thread (ros/blas_threads.py), and says so
        assert probe.spin_until(lambda: bool(probe.diagnostics), 5.0), 'no diagnostics from the node process'
        values = {kv.key: kv.value for kv in probe.diagnostics[-1].status[0].values}
        assert values['blas threads'].startswith('one thread (openblas'), values['blas threads']
    finally:
        close_context(context, executor)
        out = interrupt(proc)
    assert proc.returncode == 0, (proc.returncode, out[-3000:])
    assert "started with task 'block_in_corner'" in out


def test_bad_task_file_at_start_exits_non_zero_with_the_message(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('task: t\nbasic_contacts: {a: {region: [[0, 0]], normal: 9, friction: -1}}\n'
                   'situations: {free: []}\n')
    proc = subprocess.run([str(SCRIPT), '--ros-args', '-p', f'task_file:={bad}'],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1
    assert f'{bad}: basic_contacts.a.friction: must be >= 0' in proc.stdout + proc.stderr


TASK = ROOT / 'config' / 'tasks' / 'block_in_corner.yaml'


def _start(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(SCRIPT), *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize('args', [['--help'], ['-h'], ['--ros-args', '--help']])
def test_help_prints_the_usage_and_the_parameter_table(args):
    proc = _start(*args)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith('usage: contact_state_estimator')
    for name in ('task_file', 'epsilon.fx', 'sensor_pose', 'output.mode', 'tare.samples'):
        assert f'\n  {name} (default ' in proc.stdout
    assert '..' not in proc.stdout.replace('...', '')
    assert 'Traceback' not in proc.stdout + proc.stderr


@pytest.mark.parametrize(('args', 'message'), [
    (['-p', f'task_file:={TASK}', '-p', 'sensor_pose:=[0, 0.03, 0]'],
     "Couldn't parse parameter override rule: '-p sensor_pose:=[0, 0.03, 0]'"),
    (['--params-file', 'UNPARSABLE'], "Couldn't parse params file"),
    (['--params-file', str(TASK)], 'a params file has the form NODE_NAME: {ros__parameters'),
    (['--bogus'], "unknown ROS arguments ['--bogus']"),
    ([], 'no task file given'),
])
def test_start_up_errors_are_one_line_and_exit_1(tmp_path, args, message):
    if 'UNPARSABLE' in args:
        bad = tmp_path / 'bad_params.yaml'
        bad.write_text('a: [\n')
        args = [str(bad) if a == 'UNPARSABLE' else a for a in args]
    proc = _start('--ros-args', *args)
    assert proc.returncode == 1
    lines = (proc.stdout + proc.stderr).strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith('[ERROR] [contact_state_estimator]: cannot start: ') and message in lines[0], lines


def test_a_fifo_as_task_file_fails_at_once_instead_of_hanging(tmp_path):
    fifo = tmp_path / 'task.yaml'
    os.mkfifo(fifo)
    proc = _start('--ros-args', '-p', f'task_file:={fifo}', timeout=30)
    assert proc.returncode == 1
    assert 'it is a FIFO, not a regular file' in proc.stderr


ORPHAN = '''
import sys
import rclpy
from rclpy.parameter import Parameter
from contact_state_estimator.ros.node import ContactStateEstimatorNode
rclpy.init()
node = ContactStateEstimatorNode(parameter_overrides=[Parameter('task_file', value=sys.argv[1])])
rclpy.try_shutdown()   # exits holding the node: its input thread is still waiting in rcl
'''


def test_a_node_never_destroyed_does_not_abort_the_process_at_exit():
    """A SIGINT while the node starts leaves main nothing to destroy; the exit must still be clean.

    Before the input thread was stopped at exit, its daemon thread was ended inside rcl's wait by
    the interpreter's finalisation: SIGABRT, every time.
    """
    proc = subprocess.run([sys.executable, '-c', ORPHAN, str(TASK)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert 'terminate called' not in proc.stderr


SIGINT_WHILE_LOGGING = '''
import sys
from rclpy.impl.rcutils_logger import RcutilsLogger
from contact_state_estimator.ros import node as node_module

node_module.apply_profile = lambda: 'Fast DDS profile: (this test)'
info = RcutilsLogger.info

def interrupted(self, message, **kwargs):
    if str(message).startswith('Fast DDS profile'):
        raise KeyboardInterrupt   # as a SIGINT landing while main logs, after the node has started
    return info(self, message, **kwargs)

RcutilsLogger.info = interrupted
sys.exit(node_module.main(['contact_state_estimator', '--ros-args', '-p', 'task_file:=' + sys.argv[1]]))
'''


SIGINT_BEFORE_SPIN = SIGINT_WHILE_LOGGING.replace(
    "raise KeyboardInterrupt   # as a SIGINT landing while main logs, after the node has started",
    "info(self, message, **kwargs)\n        import rclpy\n"
    "        rclpy.get_default_context().handle.shutdown()   # rcl_shutdown, as rclpy's SIGINT handler calls it,\n"
    "        return None   # landing before spin has made its executor")


def test_a_sigint_between_the_last_log_line_and_spin_is_a_clean_exit():
    """rclpy's SIGINT handler shuts the context down; spin then cannot make its executor (RCLError).

    Two fresh-clone CI runs caught it (exit 1), when a test interrupted the node as soon as it read that line.
    """
    assert 'handle.shutdown()' in SIGINT_BEFORE_SPIN
    proc = subprocess.run([sys.executable, '-c', SIGINT_BEFORE_SPIN, str(TASK)], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0 and 'Traceback' not in proc.stderr, (proc.returncode, proc.stderr[-3000:])
    assert 'Fast DDS profile: (this test)' in proc.stderr


def test_a_sigint_while_main_logs_after_start_up_is_a_clean_exit():
    """Everything main does once the node runs is inside its try: the input thread already answers then.

    A log line outside it once turned a SIGINT into a KeyboardInterrupt traceback (exit -2): a shared
    CI run caught it, when a test interrupted the node right after its first answer.
    """
    proc = subprocess.run([sys.executable, '-c', SIGINT_WHILE_LOGGING, str(TASK)], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0 and 'Traceback' not in proc.stderr, (proc.returncode, proc.stderr[-3000:])


def test_a_process_the_tests_start_prints_its_stacks_if_it_crashes():
    """conftest turns Python's fault handler on for every process the tests start: a node that dies on a
    fatal signal in CI (one SIGSEGV in 915 start-and-SIGINT runs, unexplained) then says where it was."""
    assert os.environ.get('PYTHONFAULTHANDLER') == '1'
    proc = subprocess.run([sys.executable, '-c', 'import ctypes\nctypes.string_at(0)'], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == -signal.SIGSEGV, proc.returncode
    assert 'Fatal Python error: Segmentation fault' in proc.stderr, proc.stderr[-2000:]
    assert 'most recent call first' in proc.stderr and 'line 2' in proc.stderr, proc.stderr[-2000:]


def _popen(extra: tuple[str, ...] = (), env: dict[str, str] | None = None) -> subprocess.Popen[str]:
    return subprocess.Popen([str(SCRIPT), '--ros-args', '-p', f'task_file:={ROOT / "config/tasks/block_in_corner.yaml"}',
                             *extra], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=None if env is None else {**os.environ, **env})


def _ends(proc: subprocess.Popen[str], which: int, timeout: float = 10.0) -> tuple[int, str, float]:
    begun = time.monotonic()
    proc.send_signal(which)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return proc.returncode, out or '', time.monotonic() - begun


@pytest.mark.parametrize('which', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
@pytest.mark.parametrize('delay', [0.3, 1.0, 2.0, 4.0])
def test_a_signal_at_any_moment_of_the_start_ends_the_node_with_exit_0(which, delay):
    """While Python imports, rclpy starts, the task loads or the node serves: exit 0, no traceback, no
    'cannot start' (a SIGTERM used to exit 1 with 'rclpy.init() has not been called')."""
    proc = _popen()
    time.sleep(delay)
    code, out, _ = _ends(proc, which)
    assert code == 0, (code, out[-2000:])
    assert 'Traceback' not in out and 'cannot start' not in out, out[-2000:]


@pytest.mark.parametrize('delay', [1.5, 3.0, 5.0, 8.0])
def test_a_signal_while_numba_compiles_ends_the_node_with_exit_0(tmp_path, delay):
    """With numba's cache empty (a fresh clone) the start compiles for seconds; a SIGINT then lands inside
    compiled or foreign calls, where its exception was swallowed (the node ran on: killed after 10 s) or
    turned into 'returned a result with an exception set' (exit 1, 'cannot start'). Both seen in CI."""
    proc = _popen(env={'NUMBA_CACHE_DIR': str(tmp_path / 'numba')})
    time.sleep(delay)
    code, out, took = _ends(proc, signal.SIGINT, timeout=30.0)
    assert code == 0, (code, out[-2000:])
    assert 'Traceback' not in out and 'cannot start' not in out, out[-2000:]
    assert took < 5.0, took   # (the hard exit after 1 s; a hang guard, not a timing)


def test_a_sigterm_during_a_task_reload_ends_the_node_at_once(tmp_path):
    """The reload of a slow task (the peg: seconds) runs on the setting group's executor thread; the signal ends
    the main thread at once, and the process within entry.HARD_EXIT s."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    proc = _popen()
    context = new_context()
    executor = SingleThreadedExecutor(context=context)
    try:
        probe = Probe(context, executor)
        client = probe.node.create_client(SetParameters, '/contact_state_estimator/set_parameters')
        assert client.wait_for_service(timeout_sec=20.0)
        peg = Parameter('task_file', value=str(ROOT / 'config/tasks/peg_in_hole.yaml')).to_parameter_msg()
        client.call_async(SetParameters.Request(parameters=[peg]))
        probe.spin_until(lambda: False, 1.0)   # the request is out; the node is loading the peg
        code, out, took = _ends(proc, signal.SIGTERM)
    finally:
        close_context(context, executor)
    assert code == 0 and 'Traceback' not in out, (code, out[-2000:])
    assert took < 3.0, took   # (not the load's seconds: a hang guard, not a timing; see the closing notes)


def test_while_a_set_loads_a_task_the_other_services_answer():
    """A task_file set builds the new task before it answers (so that a bad one is refused with its reason);
    meanwhile get_parameters, ~/classify and ~/reset_tracking still answer, with the task in force (their
    callbacks run beside the setting group's: ros/callback_threads.py).  Order, not timing, is asserted: each
    answer comes while the set is pending.  A tare waits behind the set (it sets the bias: the same group)."""
    from rcl_interfaces.srv import GetParameters, SetParameters
    from rclpy.parameter import Parameter
    from std_srvs.srv import Trigger

    from contact_state_msgs.srv import Classify
    proc = _popen(('-p', 'tare.timeout:=0.5'))   # (the tare below is refused: no wrench comes)
    context = new_context()
    executor = SingleThreadedExecutor(context=context)
    try:
        probe = Probe(context, executor)
        name = '/contact_state_estimator'
        setter = probe.node.create_client(SetParameters, f'{name}/set_parameters')
        getter = probe.node.create_client(GetParameters, f'{name}/get_parameters')
        classify = probe.node.create_client(Classify, f'{name}/classify')
        reset = probe.node.create_client(Trigger, f'{name}/reset_tracking')
        tare = probe.node.create_client(Trigger, f'{name}/tare')
        for client in (setter, getter, classify, reset, tare):
            assert client.wait_for_service(timeout_sec=20.0), client.srv_name
        peg = Parameter('task_file', value=str(ROOT / 'config/tasks/peg_in_hole.yaml')).to_parameter_msg()
        setting = setter.call_async(SetParameters.Request(parameters=[peg]))
        probe.spin_until(lambda: False, 0.3)   # the request is out: the node builds the peg's domains
        assert not setting.done(), 'the peg loaded within 0.3 s: this test needs a slower task'
        tare_answer = tare.call_async(Trigger.Request())
        order: list[str] = []   # which answered first, the set or the tare
        setting.add_done_callback(lambda _: order.append('set'))
        tare_answer.add_done_callback(lambda _: order.append('tare'))
        answers = []
        for _ in range(3):
            got = getter.call_async(GetParameters.Request(names=['task_file']))
            request = Classify.Request()
            request.wrench.header.frame_id = 'block'
            request.wrench.wrench.force.y, request.wrench.wrench.torque.z = 3.0, 0.12
            classified = classify.call_async(request)
            restarted = reset.call_async(Trigger.Request())
            futures = (got, classified, restarted)
            assert probe.spin_until(lambda futures=futures: all(f.done() for f in futures), 20.0)
            answers.append((setting.done(), got.result().values[0].string_value, classified.result().result.task))
        assert answers[0] == (False, str(ROOT / 'config/tasks/block_in_corner.yaml'), 'block_in_corner'), answers
        assert restarted.result().success
        assert probe.spin_until(setting.done, 60.0), 'the set did not answer'
        assert setting.result().results[0].successful, setting.result().results[0].reason
        assert probe.spin_until(tare_answer.done, 30.0)
        assert not tare_answer.result().success and 'tare.timeout' in tare_answer.result().message
        probe.spin_until(lambda: len(order) == 2, 5.0)   # (rclpy runs done callbacks on the executor)
        assert order == ['set', 'tare']   # the tare (0.5 s) ran after the set (seconds), never beside it
        got = getter.call_async(GetParameters.Request(names=['task_file']))
        assert probe.spin_until(got.done, 10.0)
        assert got.result().values[0].string_value.endswith('peg_in_hole.yaml')
    finally:
        close_context(context, executor)
        out = interrupt(proc)
    assert proc.returncode == 0 and 'Traceback' not in out, out[-3000:]
