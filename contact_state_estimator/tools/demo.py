"""``contact_state_demo``: run the node on the corner task and feed it a synthetic stream.

It starts the ``contact_state_estimator`` console script as a separate
process, publishes noisy model wrenches of every situation on ``wrench``,
prints each result as it arrives, stops the node with SIGINT when the
stream ends, and returns 0 if every sample came back with its true situation
among the compatible ones.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time
from typing import Any, Sequence, TextIO

import numpy as np

from ..tasks.paths import resolve_task_file
from ..tasks.synthetic import labelled_samples
from ..tasks.taskfile import load_task
from . import describe

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_PARAMS = ROOT / 'config' / 'params' / 'block_in_corner_mini45.yaml'
WARM_UP = 2**31 - 1   #: header.stamp.sec of the hand-shake sample


@dataclass
class Score:
    """How the results compare with the true situations."""

    results: int = 0
    compatible: int = 0     #: truth among the compatible situations (always, for model wrenches)
    minimal: int = 0        #: truth among the minimal ones: the informative figure
    single: int = 0         #: minimal is exactly the truth
    compatible_size: int = 0
    minimal_size: int = 0

    def add(self, truth: str, compatible: list[str], minimal: list[str]) -> bool:
        """Count one result; True if the truth is compatible."""
        self.results += 1
        self.compatible += truth in compatible
        self.minimal += truth in minimal
        self.single += minimal == [truth]
        self.compatible_size += len(compatible)
        self.minimal_size += len(minimal)
        return truth in compatible

    def describe(self) -> str:
        """One line of figures."""
        n = max(self.results, 1)
        return (f'true situation compatible in {self.compatible}/{self.results}, minimal in '
                f'{self.minimal}/{self.results}, the only minimal one in {self.single}/{self.results}; '
                f'mean sizes: compatible {self.compatible_size / n:.2f}, minimal {self.minimal_size / n:.2f}')


def _node_command() -> list[str]:
    local = Path(sys.executable).parent / 'contact_state_estimator'
    found = str(local) if local.exists() else shutil.which('contact_state_estimator')
    if not found:
        raise FileNotFoundError('contact_state_estimator console script not found')
    return [found]


def run_demo(params: Path, task_file: str, eps: Sequence[float], per_situation: int, rate: float,
             out: TextIO, timeout: float = 30.0) -> int:
    """The whole demo; returns the exit code."""
    os.environ.setdefault('ROS_DOMAIN_ID', str(90 + os.getpid() % 10))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    from geometry_msgs.msg import WrenchStamped  # noqa: PLC0415
    import rclpy  # noqa: PLC0415 - only this tool needs ROS
    from rclpy.executors import SingleThreadedExecutor  # noqa: PLC0415
    from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: PLC0415

    from contact_state_msgs.msg import ContactSituations  # noqa: PLC0415

    from ..ros.messages import wrench_msg  # noqa: PLC0415
    from ..ros.shutdown import interrupted_when_shut_down, shut_down  # noqa: PLC0415

    task = load_task(resolve_task_file(task_file))
    samples = labelled_samples(np.random.default_rng(2026), task, np.asarray(eps), per_situation)
    node = subprocess.Popen([*_node_command(), '--ros-args', '--params-file', str(params),
                             '-p', f'task_file:={task_file}'], env=os.environ.copy())
    rclpy.init()
    results: list[Any] = []
    labels: dict[int, str] = {}
    score = Score()
    warmed_up = False

    def show(msg: Any) -> None:
        nonlocal warmed_up
        index = int(msg.header.stamp.sec)
        if index == WARM_UP:
            warmed_up = True
            return
        results.append(msg)
        label = labels.get(index, '?')
        ok = score.add(label, list(msg.compatible), list(msg.minimal))
        print(f'#{index:3d} true {label:<22} {"ok  " if ok else "MISS"} minimal: '
              f'{", ".join(msg.minimal) or "(none)"}  ({len(msg.compatible)} compatible)',
              file=out, flush=True)

    try:
        with interrupted_when_shut_down():
            feeder = rclpy.create_node('contact_state_demo')
            executor = SingleThreadedExecutor()
            executor.add_node(feeder)
            reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
            pub = feeder.create_publisher(WrenchStamped, 'wrench', reliable)
            sub = feeder.create_subscription(ContactSituations, 'contact_situations', show, reliable)
            deadline = time.monotonic() + timeout
            while (pub.get_subscription_count() == 0 or sub.get_publisher_count() == 0) \
                    and time.monotonic() < deadline and node.poll() is None:
                executor.spin_once(timeout_sec=0.1)
            if pub.get_subscription_count() == 0 or sub.get_publisher_count() == 0:
                print('error: the node did not come up', file=out)
                return 1
            # Discovery completes on each side at its own time: send a warm-up sample until
            # its result comes back, so that no sample of the stream is lost.
            while not warmed_up and time.monotonic() < deadline:
                pub.publish(wrench_msg([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], task.frame_id, sec=WARM_UP))
                end_wait = time.monotonic() + 0.2
                while not warmed_up and time.monotonic() < end_wait:
                    executor.spin_once(timeout_sec=0.05)
            if not warmed_up:
                print('error: no answer from the node', file=out)
                return 1
            print(f'feeding {len(samples)} wrenches of task {task.name!r} at {rate:g} Hz', file=out)
            period = 1.0 / rate
            next_time = time.monotonic()
            for i, (label, w) in enumerate(samples):
                labels[i] = label
                pub.publish(wrench_msg([w[0], w[1], 0.0], [0.0, 0.0, w[2]], task.frame_id, sec=i))
                next_time += period
                while time.monotonic() < next_time:
                    executor.spin_once(timeout_sec=max(0.0, next_time - time.monotonic()))
            end = time.monotonic() + 5.0
            while len(results) < len(samples) and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.05)
            print(f'summary: {len(samples)} sent, {len(results)} received; {score.describe()}', file=out)
            return 0 if score.compatible == len(results) == len(samples) else 1
    finally:
        shut_down()
        node.send_signal(signal.SIGINT)
        try:
            code = node.wait(timeout=10)
        except subprocess.TimeoutExpired:
            node.kill()
            code = node.wait()
        print(f'node exited with code {code}', file=out)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point."""
    parser = argparse.ArgumentParser(prog='contact_state_demo', description=describe(__doc__))
    parser.add_argument('--params-file', type=Path, default=DEFAULT_PARAMS, help='node parameters')
    parser.add_argument('--task', default='block_in_corner.yaml',
                        help='task file for the node and the stream')
    parser.add_argument('--noise', nargs=3, type=float, default=[0.0625, 0.0625, 0.000665],
                        metavar=('EX', 'EY', 'ET'),
                        help='half-widths of the uniform noise added to the stream (N, N, N*m); keep it '
                             "within the node's epsilon, which comes from --params-file")
    parser.add_argument('--per-situation', type=int, default=3, help='samples per situation')
    parser.add_argument('--rate', type=float, default=50.0, help='publish rate, Hz')
    args = parser.parse_args(argv)
    return run_demo(args.params_file, args.task, args.noise, args.per_situation, args.rate, sys.stdout)


if __name__ == '__main__':
    sys.exit(main())
