"""The ``ros`` fixture: a fresh rclpy Context and executor per test, torn down after it."""

from __future__ import annotations

import pytest
from rclpy.executors import SingleThreadedExecutor
from ros_helpers import close_context, new_context


@pytest.fixture
def ros():
    context = new_context()
    executor = SingleThreadedExecutor(context=context)
    nodes: list = []
    yield context, executor, nodes
    close_context(context, executor, nodes)   # the probes too: see close_context
