"""The console script as a separate process: params file, DDS, SIGINT, exit codes."""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from ros_helpers import Probe, new_context, wrench_msg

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
    proc = subprocess.Popen([str(SCRIPT), '--ros-args', '--params-file', str(params)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=os.environ.copy())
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
    finally:
        executor.shutdown()
        rclpy.try_shutdown(context=context)
        proc.send_signal(signal.SIGINT)
        try:
            out, _ = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
    assert proc.returncode == 0, out
    assert "started with task 'block_in_corner'" in out


def test_bad_task_file_at_start_exits_non_zero_with_the_message(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('task: t\nbasic_contacts: {a: {region: [[0, 0]], normal: 9, friction: -1}}\n'
                   'situations: {free: []}\n')
    proc = subprocess.run([str(SCRIPT), '--ros-args', '-p', f'task_file:={bad}'],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1
    assert f'{bad}: basic_contacts.a.friction: must be >= 0' in proc.stdout + proc.stderr
