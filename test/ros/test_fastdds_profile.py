"""The shipped Fast DDS profile (config/fastdds/profiles.xml): Fast DDS reads it, the console script applies
it unless the user chose, and the node works under it."""

from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys
import threading
import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from ros_helpers import Probe, close_context, interrupt, new_context, wrench_msg

from contact_state_estimator.ros.fastdds_profile import (
    OPT_OUT_ENV,
    PROFILES_ENV,
    apply_profile,
    profile_to_apply,
    shipped_profile,
)

ROOT = Path(__file__).resolve().parents[2]
PROFILE = ROOT / 'config' / 'fastdds' / 'profiles.xml'
SCRIPT = Path(sys.executable).parent / 'contact_state_estimator'
ENV = PROFILES_ENV   #: the variable Fast DDS 2.14 (Jazzy) reads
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


@pytest.mark.parametrize('element', ['nackSupressionDuration', 'leaseAnnouncement'])
def test_fast_dds_really_reads_the_variable_a_broken_copy_is_reported(tmp_path, element):
    """Without this, a misspelt variable or element would pass the test above unnoticed (each of the two
    settings: the writers' and the participant's)."""
    broken = tmp_path / 'broken.xml'
    assert f'<{element}>' in PROFILE.read_text()
    broken.write_text(PROFILE.read_text().replace(f'<{element}>', '<no_such_element>')
                      .replace(f'</{element}>', '</no_such_element>'))
    done = _make_a_writer(broken)
    assert 'XMLPARSER' in done.stdout and 'no_such_element' in done.stdout, done.stdout[-2000:]


def test_the_shipped_profile_is_found_from_the_package():
    assert shipped_profile() == PROFILE


@pytest.mark.parametrize('environ, cwd_file, expect, why', [
    ({}, False, PROFILE, 'the shipped one'),
    ({'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp'}, False, PROFILE, 'the shipped one'),
    ({'RMW_IMPLEMENTATION': 'rmw_fastrtps_dynamic_cpp'}, False, PROFILE, 'the shipped one'),
    ({ENV: '/my/profiles.xml'}, False, None, 'yours (FASTRTPS_DEFAULT_PROFILES_FILE=/my/profiles.xml)'),
    ({ENV: ''}, False, None, 'yours'),   # set, even empty: the user's choice
    ({OPT_OUT_ENV: 'off'}, False, None, 'none applied (CONTACT_STATE_ESTIMATOR_FASTDDS_PROFILE=off)'),
    ({OPT_OUT_ENV: 'FALSE'}, False, None, 'none applied'),
    ({OPT_OUT_ENV: '0', ENV: '/my/profiles.xml'}, False, None, 'none applied'),
    ({OPT_OUT_ENV: 'on'}, False, PROFILE, 'the shipped one'),
    ({'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}, False, None, 'rmw_cyclonedds_cpp is not Fast DDS'),
    ({}, True, None, 'DEFAULT_FASTRTPS_PROFILES.xml'),   # Fast DDS loads that one: it stands
])
def test_the_profile_is_applied_only_when_the_user_chose_none(tmp_path, environ, cwd_file, expect, why):
    if cwd_file:
        (tmp_path / 'DEFAULT_FASTRTPS_PROFILES.xml').write_text('<dds/>')
    profile, line = profile_to_apply(dict(environ), tmp_path)
    assert profile == expect and why in line and line.startswith('Fast DDS profile: ')
    applied = dict(environ)
    assert apply_profile(applied, tmp_path) == line
    assert applied == (environ if expect is None else {**environ, ENV: str(expect)})


@pytest.mark.skipif(not SCRIPT.exists(), reason='console script not installed in this Python')
def test_the_console_script_leaves_fast_dds_alone_when_told_and_says_so(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != ENV}
    proc = subprocess.Popen([str(SCRIPT), '--ros-args', '-p',
                             f'task_file:={ROOT / "config" / "tasks" / "block_in_corner.yaml"}'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**env, OPT_OUT_ENV: 'off'}, cwd=tmp_path)
    lines: list[str] = []

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            if 'Fast DDS profile' in line:
                return
    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    reader.join(timeout=30)
    rest = interrupt(proc)
    assert lines and 'Fast DDS profile: none applied (CONTACT_STATE_ESTIMATOR_FASTDDS_PROFILE=off)' in lines[-1], lines
    assert proc.returncode == 0, ''.join(lines[-3:]) + rest[-3000:]   # (what it said while it stopped, if it failed)


@pytest.mark.skipif(not SCRIPT.exists(), reason='console script not installed in this Python')
def test_the_node_applies_the_shipped_profile_answers_under_it_and_names_its_input_thread(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in (ENV, OPT_OUT_ENV)}
    proc = subprocess.Popen([str(SCRIPT), '--ros-args', '-p',
                             f'task_file:={ROOT / "config" / "tasks" / "block_in_corner.yaml"}'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, cwd=tmp_path)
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
        close_context(context, executor)
        out = interrupt(proc)
    assert proc.returncode == 0, (proc.returncode, out[-3000:])
    assert 'XMLPARSER' not in out, out[-3000:]
    assert f'Fast DDS profile: the shipped one ({PROFILE};' in out, out[-3000:]
    if sys.platform.startswith('linux'):
        assert 'in /wrench' in names, names   # top -H, ps -L and perf show the wrench thread by name
