"""The ``ros`` fixture: a fresh rclpy Context and executor per test, torn down after it."""

from __future__ import annotations

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from ros_helpers import new_context


@pytest.fixture
def ros():
    context = new_context()
    executor = SingleThreadedExecutor(context=context)
    nodes: list = []
    yield context, executor, nodes
    for node in nodes:
        node.destroy_node()
    executor.shutdown()
    rclpy.try_shutdown(context=context)
