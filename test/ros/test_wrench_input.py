"""The raw input thread: what runs before it serves, and what happens when that fails."""

from __future__ import annotations

import threading
import time

from geometry_msgs.msg import WrenchStamped
import pytest
import rclpy
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_helpers import new_context, wait_until, wrench_msg

from contact_state_estimator.ros.wrench_input import CONTEXT_CHECK, WAIT_NS, WrenchInput

InvalidHandle = rclpy_implementation.InvalidHandle
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def _input(ros, batches: list[list[bytes]]) -> tuple[Node, WrenchInput, object]:
    context, _, nodes = ros
    node = Node('input_test', context=context)
    nodes.append(node)
    pub = node.create_publisher(WrenchStamped, 'wrench', RELIABLE)
    errors: list[BaseException] = []
    return node, WrenchInput(node, WrenchStamped, 'wrench', RELIABLE, batches.append, errors.append), pub


def _wait_matched(pub, timeout: float = 10.0) -> None:
    assert wait_until(lambda: pub.get_subscription_count() >= 1, timeout)


def test_before_serving_runs_in_the_callers_thread_once_the_thread_is_up_and_before_any_take(ros):
    batches: list[list[bytes]] = []
    _, wrench_input, pub = _input(ros, batches)
    _wait_matched(pub)
    seen: dict[str, object] = {}

    def before_serving() -> None:
        seen['thread'] = threading.current_thread()
        seen['up'] = wrench_input._thread.is_alive()
        for k in range(5):   # delivered while it runs: not taken until it returns
            pub.publish(wrench_msg([0.0, float(k), 0.0], [0.0, 0.0, 0.0], 'block', sec=k))
        time.sleep(0.3)
        seen['taken'] = sum(len(b) for b in batches)

    wrench_input.start(before_serving=before_serving)
    try:
        assert seen == {'thread': threading.current_thread(), 'up': True, 'taken': 0}
        wait_until(lambda: sum(len(b) for b in batches) >= 5)
        assert sum(len(b) for b in batches) == 5   # then served, none lost
    finally:
        wrench_input.stop()


def test_a_failing_before_serving_stops_the_input_and_propagates(ros):
    batches: list[list[bytes]] = []
    _, wrench_input, _ = _input(ros, batches)

    def before_serving() -> None:
        raise RuntimeError('rehearsal failed')

    with pytest.raises(RuntimeError, match='rehearsal failed'):
        wrench_input.start(before_serving=before_serving)
    assert not wrench_input._thread.is_alive()
    wrench_input.stop()   # a second stop does nothing


def test_an_input_stopped_at_once_ends_its_thread(ros):
    _, wrench_input, _ = _input(ros, [])
    wrench_input.start()
    wrench_input.stop()
    assert not wrench_input._thread.is_alive()


@pytest.mark.parametrize('streaming', [False, True])
def test_an_input_ends_its_thread_when_its_context_shuts_down(ros, streaming):
    # The thread checks its context at most every CONTEXT_CHECK s (the check is costly when cold), and at
    # once when an rcl call fails: it still ends soon after a shutdown, with or without messages arriving.
    context, _, nodes = ros
    own = new_context()
    node = Node('input_shutdown_test', context=own)
    batches: list[list[bytes]] = []
    errors: list[BaseException] = []
    wrench_input = WrenchInput(node, WrenchStamped, 'wrench', RELIABLE, batches.append, errors.append)
    sender = Node('input_shutdown_sender', context=context)
    nodes.append(sender)
    pub = sender.create_publisher(WrenchStamped, 'wrench', RELIABLE)
    wrench_input.start()
    _wait_matched(pub)
    done = threading.Event()

    def stream() -> None:
        while not done.is_set():
            pub.publish(wrench_msg([0.0, 4.0, 0.0], [0.0, 0.0, 0.16]))
            time.sleep(0.0005)
    streamer = threading.Thread(target=stream, daemon=True)
    if streaming:
        streamer.start()
        assert wait_until(lambda: bool(batches))
    try:
        rclpy.try_shutdown(context=own)
        wrench_input._thread.join(timeout=WAIT_NS / 1e9 + CONTEXT_CHECK + 1.0)
        assert not wrench_input._thread.is_alive()
    finally:
        done.set()
        if streaming:
            streamer.join(timeout=5)
        wrench_input.stop()
        node.destroy_node()


def test_the_thread_holds_its_subscription_and_the_hold_handles_in_use_until_it_ends(ros):
    """A destruction asked while the thread runs waits for it to end (the node's result publishers)."""
    from rclpy.serialization import deserialize_message

    context, _, nodes = ros
    node = Node('hold_test', context=context)
    nodes.append(node)
    out = node.create_publisher(WrenchStamped, 'held_out', RELIABLE)
    pub = node.create_publisher(WrenchStamped, 'wrench', RELIABLE)
    batches: list[list[bytes]] = []
    errors: list[BaseException] = []
    wrench_input = WrenchInput(node, WrenchStamped, 'wrench', RELIABLE,
                               lambda batch: batches.append(batch) or out.handle.publish_raw(batch[0]),
                               errors.append, hold=(out.handle,))
    wrench_input.start()
    _wait_matched(pub)
    out.handle.destroy_when_not_in_use()   # asked while the thread holds it: deferred
    with pytest.raises(InvalidHandle, match='destruction was requested'):
        with out.handle:   # (a new use is refused, as rclpy refuses it)
            pass
    deadline = time.monotonic() + 30   # (discovery on a loaded machine can take many seconds)
    while not batches and time.monotonic() < deadline:   # until the reader has matched the writer too
        pub.publish(wrench_msg([0.0, 1.0, 0.0], [0.0, 0.0, 0.0], 'block', sec=3))
        time.sleep(0.1)
    assert batches and not errors   # the callback still published on the held handle
    # (compared as messages: the serialiser leaves CDR's padding bytes unset, so the bytes may differ there)
    assert deserialize_message(batches[0][0], WrenchStamped) == wrench_msg([0.0, 1.0, 0.0], [0.0, 0.0, 0.0], 'block', sec=3)
    wrench_input.stop()   # the thread ends: the handles it held are released, and the deferred one destroyed
    with pytest.raises(rclpy_implementation.RCLError, match='invalid'):   # rcl's publisher is gone
        out.handle.publish_raw(batches[0][0])
    with pytest.raises(InvalidHandle):   # the subscription is destroyed with the input
        _ = wrench_input.publisher_count
