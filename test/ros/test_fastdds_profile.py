"""The shipped Fast DDS profile (config/fastdds/profiles.xml): Fast DDS reads it, and the node works under it."""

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
PROFILE = ROOT / 'config' / 'fastdds' / 'profiles.xml'
SCRIPT = Path(sys.executable).parent / 'contact_state_estimator'
ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'   #: the variable Fast DDS 2.14 (Jazzy) reads
MAKE_A_WRITER = ('import rclpy\nfrom std_msgs.msg import String\nrclpy.init()\n'
                 "node = rclpy.create_node('profile_check')\nnode.create_publisher(String, 'x', 10)\n"
                 "node.destroy_node()\nrclpy.shutdown()\nprint('made a writer')\n")


def _make_a_writer(profile: Path) -> subprocess.CompletedProcess[str]:
    """A process that makes one writer with ``profile`` loaded; its output (Fast DDS logs to stdout)."""
    return subprocess.run([sys.executable, '-c', MAKE_A_WRITER], env={**os.environ, ENV: str(profile)},
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=120)


def test_fast_dds_parses_the_shipped_profile_without_a_complaint():
    done = _make_a_writer(PROFILE)
    assert done.returncode == 0 and 'made a writer' in done.stdout, done.stdout[-2000:]
    assert 'XMLPARSER' not in done.stdout and 'Error' not in done.stdout, done.stdout[-2000:]


def test_fast_dds_really_reads_the_variable_a_broken_copy_is_reported(tmp_path):
    """Without this, a misspelt variable or element would pass the test above unnoticed."""
    broken = tmp_path / 'broken.xml'
    broken.write_text(PROFILE.read_text().replace('<nackSupressionDuration>', '<no_such_element>')
                      .replace('</nackSupressionDuration>', '</no_such_element>'))
    done = _make_a_writer(broken)
    assert 'XMLPARSER' in done.stdout and 'no_such_element' in done.stdout, done.stdout[-2000:]


@pytest.mark.skipif(not SCRIPT.exists(), reason='console script not installed in this Python')
def test_the_node_under_the_profile_answers_and_names_its_input_thread():
    proc = subprocess.Popen([str(SCRIPT), '--ros-args', '-p',
                             f'task_file:={ROOT / "config" / "tasks" / "block_in_corner.yaml"}'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, ENV: str(PROFILE)})
    context = new_context()
    executor = SingleThreadedExecutor(context=context)
    names: set[str] = set()
    try:
        probe = Probe(context, executor)
        probe.connect()
        deadline = time.monotonic() + 20
        while len(probe.results) < 3 and time.monotonic() < deadline:   # reliable results, in order
            had = len(probe.results)
            probe.pub.publish(wrench_msg([0.0, 3.0, 0.0], [0.0, 0.0, 0.12], 'block', sec=had + 1))
            probe.spin_until(lambda had=had: len(probe.results) > had, 0.5)
        assert len(probe.results) >= 3, 'no results from the node under the profile'
        assert 'v2_on_floor' in probe.results[0].compatible
        names = {(task / 'comm').read_text().strip() for task in Path(f'/proc/{proc.pid}/task').iterdir()}
    finally:
        executor.shutdown()
        rclpy.try_shutdown(context=context)
        proc.send_signal(signal.SIGINT)
        try:
            out, _ = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
    assert proc.returncode == 0, (proc.returncode, out[-3000:])
    assert 'XMLPARSER' not in out, out[-3000:]
    if sys.platform.startswith('linux'):
        assert 'in /wrench' in names, names   # top -H, ps -L and perf show the wrench thread by name
