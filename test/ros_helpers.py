"""Helpers for tests that talk to real rclpy nodes over Fast DDS."""

from __future__ import annotations

import json
import time
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from contact_state_estimator.ros.ros_io import wrench_msg  # noqa: F401 - re-exported for the tests


class Probe:
    """A second node in the same context: publishes wrenches, collects results."""

    def __init__(self, context: Context, executor: SingleThreadedExecutor) -> None:
        self.node = Node('probe', context=context)
        self.executor = executor
        executor.add_node(self.node)
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.node.create_publisher(WrenchStamped, 'wrench', reliable)
        self.results: list[dict[str, Any]] = []
        self.diagnostics: list[DiagnosticArray] = []
        self.node.create_subscription(String, 'contact_situations',
                                      lambda m: self.results.append(json.loads(m.data)), reliable)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self.diagnostics.append, 10)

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


def new_context() -> Context:
    context = Context()
    rclpy.init(context=context)
    return context
