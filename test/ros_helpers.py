"""Helpers for tests that talk to real rclpy nodes over Fast DDS."""

from __future__ import annotations

from pathlib import Path
import signal
import subprocess
import time
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, WrenchStamped
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from contact_state_estimator.ros.messages import wrench_msg  # noqa: F401 - re-exported for the tests
from contact_state_estimator.ros.node import ContactStateEstimatorNode
from contact_state_estimator.ros.shutdown import shut_down
from contact_state_msgs.msg import ContactEstimate, ContactSituations, TaskDescription

ROOT = Path(__file__).resolve().parents[1]
TASK = str(ROOT / 'config' / 'tasks' / 'block_in_corner.yaml')
EPS = (0.0625, 0.0625, 0.0007)


def with_unset_padding(data: bytes, fill: int = 0xa5) -> bytes:
    """``data`` (a serialized WrenchStamped) with the padding between frame_id and wrench set to ``fill``.

    CDR leaves padding bytes unspecified, and rmw's serialiser does not set
    them: on the CI machine, rclpy's ``serialize_message`` gave non-zero ones.
    """
    end = 16 + int.from_bytes(data[12:16], 'little')
    start = 4 + ((end - 4 + 7) & ~7)
    return data[:end] + bytes([fill]) * (start - end) + data[start:]


class Probe:
    """A second node in the same context: publishes wrenches, collects results."""

    def __init__(self, context: Context, executor: SingleThreadedExecutor) -> None:
        self.node = Node('probe', context=context)
        self.executor = executor
        executor.add_node(self.node)
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.node.create_publisher(WrenchStamped, 'wrench', reliable)
        self.results: list[Any] = []
        self.diagnostics: list[DiagnosticArray] = []
        self.tasks: list[Any] = []
        self.node.create_subscription(ContactSituations, 'contact_situations', self.results.append, reliable)
        self.estimates: list[Any] = []
        self.node.create_subscription(ContactEstimate, 'contact_estimate', self.estimates.append, reliable)
        self.pose_pub = self.node.create_publisher(PoseStamped, 'pose', reliable)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self.diagnostics.append, 10)

    def subscribe_task(self, topic: str = '/contact_state_estimator/task') -> None:
        """Subscribe to the latched task description (as a late subscriber would)."""
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.node.create_subscription(TaskDescription, topic, self.tasks.append, latched)

    def spin_until(self, done: Callable[[], bool], timeout: float = 10.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if done():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return done()

    def connect(self, target: Node | None = None, timeout: float = 10.0) -> None:
        """Wait until the wrench publisher and the result subscription are matched."""
        assert self.spin_until(lambda: self.pub.get_subscription_count() > 0, timeout), 'no subscriber to wrench'
        assert self.spin_until(lambda: self.node.count_publishers('contact_situations') > 0, timeout)
        if target is not None:
            assert self.spin_until(lambda: target.count_subscribers('contact_situations') > 0)
            if getattr(target, 'listening', None) is not None:   # the node under test has asked DDS
                assert self.spin_until(lambda: target.listening == (True, True)), 'results not subscribed'

    def call(self, client: Any, request: Any, timeout: float = 10.0) -> Any:
        """Call a service and spin until it answers."""
        assert client.wait_for_service(timeout_sec=timeout), f'no service {client.srv_name}'
        future = client.call_async(request)
        assert self.spin_until(future.done, timeout), f'no answer from {client.srv_name}'
        return future.result()


def stamp_of(msg: Any) -> dict[str, int]:
    """A result's stamp as a dict."""
    return {'sec': msg.header.stamp.sec, 'nanosec': msg.header.stamp.nanosec}


def new_context() -> Context:
    context = Context()
    rclpy.init(context=context)
    return context


def wait_until(done: Callable[[], bool], timeout: float = 10.0, period: float = 0.01) -> bool:
    """Poll ``done`` every ``period`` s until it holds or ``timeout`` s pass, without spinning (for what DDS or
    the node's own threads do by themselves: ``spin_until`` would look only every 20 ms, its spin's timeout)."""
    deadline = time.monotonic() + timeout
    while not done() and time.monotonic() < deadline:
        time.sleep(period)
    return done()


def until(done: Callable[[], bool], timeout: float = 10.0) -> bool:
    """:func:`wait_until` every 0.2 ms: for a step of the node's pose thread, one per pose."""
    return wait_until(done, timeout, 0.0002)


def close_context(context: Context, executor: SingleThreadedExecutor | None = None, nodes: Any = ()) -> None:
    """Destroy ``nodes`` and every node ``executor`` spins, then the executor and the context.

    A shutdown alone is not enough: the context's DDS participant lives until its last node is
    destroyed, so a node merely dropped stays in the domain, and a later test's publisher counts its
    subscriptions (a probe's ``contact_estimate`` reader, say) until the garbage collector finds it.
    """
    everyone = {id(node): node for node in [*nodes, *(executor.get_nodes() if executor is not None else ())]}
    for node in everyone.values():
        node.destroy_node()
    if executor is not None:
        executor.shutdown()
    shut_down(context)
    context.destroy()


def start(ros, **params) -> tuple[ContactStateEstimatorNode, Probe]:
    context, executor, nodes = ros
    values = {'task_file': TASK, 'epsilon.fx': EPS[0], 'epsilon.fy': EPS[1], 'epsilon.tau': EPS[2], **params}
    node = ContactStateEstimatorNode(
        context=context, parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
    nodes.append(node)
    executor.add_node(node)
    probe = Probe(context, executor)
    probe.connect(node)
    return node, probe


#: The header stamps of the pose tests' sequences start here (s): a plausible clock, not zero.
STAMP_T0 = 1000


def stamp(t: float) -> tuple[int, int]:
    """(sec, nanosec) of the header stamp ``STAMP_T0 + t``."""
    ns = round((STAMP_T0 + t) * 1e9)
    return ns // 10**9, ns % 10**9


def wait_cell(node, timeout: float = 60.0) -> bool:
    """Until the latest pose's own configuration cell is solved and the samples use it.

    The worker solves a cell in the background, caches it, and only then hands its flags to the samples:
    until then they use the coarse cell's. Both must have happened (beside two busy loops a wrench once came
    in between, and its note named the coarse cell).
    """
    test, pose, _ = node._poses._latest
    deadline = time.monotonic() + timeout
    if not node._poses.cells.wait_for(test, pose, timeout):
        return False

    def in_use() -> bool:
        latest = node._snapshot.fusion.latest_pose
        return latest is not None and latest[0] is not None and not latest[2]
    return until(in_use, max(deadline - time.monotonic(), 0.0))


def send(node, probe, msgs):
    """Publish one at a time, waiting until the node has taken each; return the new results."""
    first, published = len(probe.results), node.stats.published
    for msg in msgs:
        seen = node.stats.received
        probe.pub.publish(msg)
        assert probe.spin_until(lambda seen=seen: node.stats.received > seen), 'sample not received'
    probe.spin_until(lambda: len(probe.results) - first >= node.stats.published - published, 5.0)
    return probe.results[first:]


def pose_msg(x: float, y: float, yaw: float, sec: int = 0, nanosec: int = 0, frame_id: str = 'corner') -> PoseStamped:
    """A PoseStamped in the plane (rotation about z)."""
    import math
    msg = PoseStamped()
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(sec), int(nanosec)
    msg.pose.position.x, msg.pose.position.y = float(x), float(y)
    msg.pose.orientation.z, msg.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return msg


def interrupt(proc: subprocess.Popen[str], timeout: float = 20.0) -> str:
    """SIGINT a node process, as Ctrl-C would; its remaining output (it is killed after ``timeout`` s)."""
    proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out or ''
