"""Helpers for tests that talk to real rclpy nodes over Fast DDS."""

from __future__ import annotations

import time
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from contact_state_estimator.ros.messages import wrench_msg  # noqa: F401 - re-exported for the tests
from contact_state_msgs.msg import ContactSituations, TaskDescription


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

    def connect(self, target: Node | None = None) -> None:
        """Wait until the wrench publisher and the result subscription are matched."""
        assert self.spin_until(lambda: self.pub.get_subscription_count() > 0), 'no subscriber to wrench'
        assert self.spin_until(lambda: self.node.count_publishers('contact_situations') > 0)
        if target is not None:
            assert self.spin_until(lambda: target.count_subscribers('contact_situations') > 0)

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
