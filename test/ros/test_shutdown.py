"""shut_down: a context that rclpy's signal handler shut down first is no error; any other failure is."""

from __future__ import annotations

import pytest
import rclpy
from ros_helpers import new_context

from contact_state_estimator.ros import shutdown


def lost_the_race(*args, **kwargs):
    raise RuntimeError('failed to shutdown: rcl_shutdown already called on the given context')


def test_a_shutdown_that_a_signal_won_is_no_error(monkeypatch):
    """rclpy's signal handler can shut the context down between try_shutdown's check and its call."""
    monkeypatch.setattr(shutdown.rclpy, 'try_shutdown', lost_the_race)
    monkeypatch.setattr(shutdown.rclpy, 'ok', lambda *args, **kwargs: False)
    shutdown.shut_down()   # the context is down: nothing to report
    monkeypatch.setattr(shutdown.rclpy, 'ok', lambda *args, **kwargs: True)
    with pytest.raises(RuntimeError, match='already called'):
        shutdown.shut_down()   # still up: a real failure


def test_a_context_is_shut_down_once_and_then_again_without_error():
    context = new_context()
    assert context.ok()
    shutdown.shut_down(context)
    assert not context.ok() and not rclpy.ok(context=context)
    shutdown.shut_down(context)   # already down: nothing to do
    context.destroy()


def test_a_context_that_a_real_shutdown_won_is_no_error(monkeypatch):
    """The race itself: the context goes down (as the signal handler does it) inside try_shutdown."""
    context = new_context()
    real = rclpy.try_shutdown

    def signal_first(context=None):
        rclpy.shutdown(context=context)   # the handler's shutdown lands first ...
        real(context=context)             # (a no-op now)
        lost_the_race()                   # ... and ours finds it done
    monkeypatch.setattr(shutdown.rclpy, 'try_shutdown', signal_first)
    shutdown.shut_down(context)
    assert not context.ok()
    context.destroy()


def test_a_publisher_of_a_context_a_signal_shut_down_raises_keyboard_interrupt():
    """What the replay's publish mode met on a loaded machine: the Ctrl-C's shutdown before its KeyboardInterrupt."""
    from geometry_msgs.msg import WrenchStamped
    from rclpy.node import Node

    context = new_context()
    node = Node('shutdown_test', context=context)
    pub = node.create_publisher(WrenchStamped, 'wrench', 10)
    with pytest.raises(KeyboardInterrupt):
        with shutdown.interrupted_when_shut_down(context):
            rclpy.shutdown(context=context)   # as rclpy's signal handler does, from its own thread
            pub.get_subscription_count()      # "publisher's context is invalid"
    node.destroy_node()
    context.destroy()


def test_an_error_while_the_context_is_up_is_raised_as_it_is():
    context = new_context()
    with pytest.raises(RuntimeError, match='not a shutdown'):
        with shutdown.interrupted_when_shut_down(context):
            raise RuntimeError('not a shutdown')
    shutdown.shut_down(context)
    context.destroy()
