"""Node benchmark: the console script in its own process, fed at a fixed rate.

This process publishes ``WrenchStamped`` at the rate (header stamp = send
time), receives the results, and reports sent, received, drops,
publish-to-result latency and the node's CPU and RSS.  Run alone with
``.venv/bin/python benchmarks/node_bench.py --rates 1000 7000 --duration 30``.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PARAMS = ROOT / 'config' / 'params' / 'block_in_corner_mini45.yaml'
WARM_UP = 2**31 - 1


def _proc_stats(pid: int) -> tuple[float, float]:
    """(CPU seconds used, RSS MiB) of a process, from /proc."""
    stat = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    ticks = os.sysconf('SC_CLK_TCK')
    cpu = (int(stat[11]) + int(stat[12])) / ticks
    rss = 0.0
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            rss = int(line.split()[1]) / 1024
    return cpu, rss


def receive(out: Path, idle: float) -> int:
    """Receiver process: collect results until ``idle`` s without one; save (stamp, arrival) ns."""
    import struct

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from contact_state_msgs.msg import ContactSituations

    rows: list[tuple[int, int]] = []
    last = [time.monotonic()]

    def on_result(data: bytes) -> None:   # raw: the stamp is the first field after the CDR header
        now = time.time_ns()
        sec, nanosec = struct.unpack_from('<iI', data, 4)
        rows.append((sec * 10**9 + nanosec, now))
        last[0] = time.monotonic()

    rclpy.init()
    node = rclpy.create_node('node_bench_receiver')
    node.create_subscription(ContactSituations, 'contact_situations', on_result,
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE), raw=True)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    start = time.monotonic()
    while time.monotonic() - last[0] < idle or (not rows and time.monotonic() - start < 60):
        executor.spin_once(timeout_sec=0.05)
    np.save(out, np.array(rows, dtype=np.int64).reshape(-1, 2))
    rclpy.try_shutdown()
    return 0


def run_rate(rate: float, duration: float) -> dict[str, float]:
    """One run at ``rate`` Hz for ``duration`` s, with node and receiver in their own processes."""
    import tempfile

    from geometry_msgs.msg import WrenchStamped
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from contact_state_estimator.ros.messages import wrench_msg

    env = os.environ.copy()
    env.setdefault('ROS_DOMAIN_ID', str(60 + os.getpid() % 30))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    script = Path(sys.executable).parent / 'contact_state_estimator'
    node_proc = subprocess.Popen([str(script), '--ros-args', '--params-file', str(PARAMS),
                                  '--log-level', 'warn'], env=env, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
    out = Path(tempfile.mkdtemp()) / 'arrivals.npy'
    receiver = subprocess.Popen([sys.executable, __file__, '--receive', str(out)], env=env)
    rclpy.init()
    try:
        node = rclpy.create_node('node_bench')
        pub = node.create_publisher(WrenchStamped, 'wrench',
                                    QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        # Warm up until the node has a subscriber and the receiver has seen a result.
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and (pub.get_subscription_count() == 0
                                               or node.count_subscribers('contact_situations') == 0):
            time.sleep(0.1)
        for _ in range(20):
            pub.publish(wrench_msg([0, 0, 0], [0, 0, 0], 'block', sec=WARM_UP))
            time.sleep(0.1)
        cpu0, rss0 = _proc_stats(node_proc.pid)
        wall0 = time.monotonic()
        rng = np.random.default_rng(0)
        forces = rng.normal(0, 2, (1000, 3)) + [0, 4, 0]
        sent = 0
        start = time.perf_counter()
        total = int(rate * duration)
        while sent < total:
            # Catch-up pacing: publish whatever is due, then sleep 0.5 ms (no busy wait).
            due = min(total, int((time.perf_counter() - start) * rate) + 1)
            while sent < due:
                f = forces[sent % 1000]
                now = time.time_ns()
                pub.publish(wrench_msg([f[0], f[1], 0.0], [0.0, 0.0, 0.04 * f[1]], 'block',
                                       now // 10**9, now % 10**9))
                sent += 1
            time.sleep(0.0005)
        achieved = sent / (time.perf_counter() - start)
        time.sleep(1.0)
        cpu1, rss1 = _proc_stats(node_proc.pid)
        wall1 = time.monotonic()
    finally:
        rclpy.try_shutdown()
        receiver.wait(timeout=120)
        node_proc.send_signal(signal.SIGINT)
        try:
            node_proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            node_proc.kill()
    rows = np.load(out)
    rows = rows[rows[:, 0] < WARM_UP * 10**9]
    lat = (rows[:, 1] - rows[:, 0]) / 1e6
    received = len(rows)
    return {'rate': rate, 'achieved': achieved, 'sent': sent, 'received': received,
            'drops': sent - received, 'p50_ms': float(np.median(lat)) if len(lat) else float('nan'),
            'p99_ms': float(np.percentile(lat, 99)) if len(lat) else float('nan'),
            'cpu_pct': 100 * (cpu1 - cpu0) / (wall1 - wall0), 'rss0': rss0, 'rss1': rss1,
            'exit': float(node_proc.returncode if node_proc.returncode is not None else -1)}


def section_node(duration: float, rates: tuple[float, ...] = (1000.0, 7000.0)) -> list[str]:
    """Markdown rows for the node at each rate."""
    lines = ['## 4. The node, as separate processes (corner task, Mini45 epsilon)', '',
             f'Three processes: the publisher (this one), the node, and a receiver of its results; '
             f'{duration:g} s per rate; latency is result arrival minus the header stamp set at publish '
             '(one clock). The node spins the default SingleThreadedExecutor; 2 cores for all three.', '',
             '| rate (achieved) | sent | received | drops | latency p50 | latency p99 | node CPU | '
             'node RSS start → end | exit |',
             '|---|---|---|---|---|---|---|---|---|']
    for rate in rates:
        r = run_rate(rate, duration)
        lines.append(f'| {rate:,.0f} Hz ({r["achieved"]:,.0f}) | {r["sent"]:,} | {r["received"]:,} | '
                     f'{r["drops"]:,} | {r["p50_ms"]:.2f} ms | {r["p99_ms"]:.2f} ms | {r["cpu_pct"]:.0f} % | '
                     f'{r["rss0"]:.0f} → {r["rss1"]:.0f} MiB | {r["exit"]:.0f} |')
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rates', type=float, nargs='+', default=[1000.0, 7000.0])
    parser.add_argument('--duration', type=float, default=30.0)
    parser.add_argument('--receive', type=Path, help=argparse.SUPPRESS)   # internal: receiver process
    args = parser.parse_args(argv)
    if args.receive:
        return receive(args.receive, idle=3.0)
    print('\n'.join(section_node(args.duration, tuple(args.rates))))
    return 0


if __name__ == '__main__':
    sys.exit(main())
