"""The colcon path, as on a ROS 2 Jazzy install: both packages build, and the node runs as `ros2 run` runs it.

colcon, ament_cmake and the rosidl CMake generators come from PyPI here
(requirements/colcon.txt), against the same wheels; the wheels' CMake
exports need one fix-up (scripts/colcon_wheels_fixup.cmake).  The
environment is what ``source install/setup.bash`` gives: the install's
Python folders first on PYTHONPATH, its libraries first on
LD_LIBRARY_PATH, its prefixes on AMENT_PREFIX_PATH.  The executable is
found the way ``ros2 run`` finds it: the package's prefix from the ament
index, then ``lib/<package>/<executable>``.
"""

from __future__ import annotations

import os
from pathlib import Path
import shutil
import subprocess
import sys
import sysconfig
import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from ros_helpers import Probe, close_context, interrupt, new_context, wrench_msg

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ('contact_state_msgs', 'contact_state_estimator')
COLCON = Path(sys.executable).parent / 'colcon'
# One worker builds the workspace and runs both tests on it (the build takes 35-45 s).
pytestmark = [pytest.mark.xdist_group('colcon'), pytest.mark.heavy(35), pytest.mark.skipif(
    not COLCON.exists() or shutil.which('cmake') is None or shutil.which('g++') is None,
    reason='colcon (requirements/colcon.txt), cmake or g++ missing')]
PY = f'python{sys.version_info.major}.{sys.version_info.minor}'


@pytest.fixture(scope='module')
def install(tmp_path_factory) -> Path:
    """The documented command, ``scripts/colcon_build.sh WORKSPACE`` (docs/development.md); returns install/."""
    ws = tmp_path_factory.mktemp('colcon_ws')
    env = {**os.environ, 'VENV': sys.prefix}
    result = subprocess.run([str(ROOT / 'scripts' / 'colcon_build.sh'), str(ws)], cwd=ws, env=env,
                            capture_output=True, text=True, timeout=1200)
    assert result.returncode == 0, (result.stdout + result.stderr)[-4000:]
    for package in PACKAGES:
        assert f'Finished <<< {package}' in result.stdout
    return ws / 'install'


def sourced(install: Path) -> dict[str, str]:
    """The environment of ``source install/setup.bash`` on top of the wheels."""
    site = [str(install / p / 'lib' / PY / 'site-packages') for p in PACKAGES]
    libs = [str(install / p / 'lib') for p in PACKAGES]
    wheels = [str(Path(sys.prefix) / 'lib')] + [str(p) for p in (Path(sysconfig.get_paths()['purelib'])).glob(
        'ros_*.libs')]
    env = {**os.environ,
           'PYTHONPATH': os.pathsep.join(site),
           'LD_LIBRARY_PATH': os.pathsep.join(libs + wheels),
           '_ROS_WHEELS_BOOTSTRAP_COMPLETE': '1',   # we set LD_LIBRARY_PATH ourselves, in this order
           'AMENT_PREFIX_PATH': os.pathsep.join([str(install / p) for p in reversed(PACKAGES)] + [sys.prefix])}
    return env


def ros2_run_executable(env: dict[str, str], package: str, executable: str) -> Path:
    """What ``ros2 run package executable`` would start (ament index lookup)."""
    for prefix in env['AMENT_PREFIX_PATH'].split(os.pathsep):
        if (Path(prefix) / 'share' / 'ament_index' / 'resource_index' / 'packages' / package).exists():
            path = Path(prefix) / 'lib' / package / executable
            assert path.exists() and os.access(path, os.X_OK), path
            return path
    raise AssertionError(f'{package} not in the ament index')


def test_install_holds_both_packages(install):
    env = sourced(install)
    share = install / 'contact_state_estimator' / 'share' / 'contact_state_estimator'
    assert (share / 'package.xml').exists()
    assert (install / 'setup.bash').exists() and (install / 'setup.sh').exists()   # colcon-bash
    assert (share / 'launch' / 'contact_state_estimator.launch.py').exists()
    assert (share / 'config' / 'tasks' / 'block_in_corner.yaml').exists()
    msgs = install / 'contact_state_msgs'
    assert (msgs / 'share' / 'contact_state_msgs' / 'msg' / 'ContactSituations.msg').exists()
    assert (msgs / 'lib' / 'libcontact_state_msgs__rosidl_typesupport_fastrtps_c.so').exists()
    script = ros2_run_executable(env, 'contact_state_estimator', 'contact_state_estimator')
    assert script.parent == install / 'contact_state_estimator' / 'lib' / 'contact_state_estimator'
    probe = subprocess.run(
        [sys.executable, '-c', 'import contact_state_msgs.msg, contact_state_estimator.ros.node as n; '
                               'print(contact_state_msgs.msg.__file__); print(n.__file__)'],
        env=env, cwd=install, capture_output=True, text=True, timeout=60)
    assert probe.returncode == 0, probe.stderr
    msgs_file, node_file = probe.stdout.split()
    assert msgs_file.startswith(str(install / 'contact_state_msgs'))
    assert node_file.startswith(str(install / 'contact_state_estimator'))


def test_installed_node_answers_with_the_installed_messages(install):
    env = sourced(install)
    script = ros2_run_executable(env, 'contact_state_estimator', 'contact_state_estimator')
    # A relative task file is found in the installed share/ through AMENT_PREFIX_PATH.
    proc = subprocess.Popen([str(script), '--ros-args', '-p', 'task_file:=block_in_corner.yaml'],
                            cwd=install, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    context = new_context()
    executor = SingleThreadedExecutor(context=context)
    maps = ''
    try:
        probe = Probe(context, executor)
        probe.connect(timeout=180.0)   # (the first start of a fresh install compiles the numba loops: seconds)
        deadline = time.monotonic() + 30
        while not probe.results and time.monotonic() < deadline:
            probe.pub.publish(wrench_msg([0.0, 3.0, 0.0], [0.0, 0.0, 0.12], 'block', sec=7))
            probe.spin_until(lambda: bool(probe.results), 0.5)
        maps = Path(f'/proc/{proc.pid}/maps').read_text()
    finally:
        close_context(context, executor)
        out = interrupt(proc)
    assert probe.results, out
    assert probe.results[0].header.stamp.sec == 7 and 'v2_on_floor' in probe.results[0].compatible
    assert proc.returncode == 0, out
    # The node loaded the colcon-built type support, not the one `make venv` built.
    assert str(install / 'contact_state_msgs' / 'lib' / 'libcontact_state_msgs__rosidl_typesupport_c.so') in maps
