"""The node's callback groups: the sets and the tare in one, everything else in the default one."""

from __future__ import annotations

import pytest
from ros_helpers import start

from contact_state_estimator.ros import callback_threads


def test_the_sets_and_the_tare_are_in_the_setting_group_and_nothing_else_is(ros):
    node, _ = start(ros)
    groups = {str(service.srv_name).rsplit('/', 1)[-1]: service.callback_group for service in node.services}
    setting = {name for name, group in groups.items() if group is node._setting}
    assert setting == {'set_parameters', 'set_parameters_atomically', 'tare'}
    for name, group in groups.items():   # (each group holds what it runs: the executor asserts it)
        assert group.has_entity(next(s for s in node.services if str(s.srv_name).endswith('/' + name)))
        if name not in setting:
            assert group is node.default_callback_group, name
    for timer in node.timers:
        assert timer.callback_group is node.default_callback_group
    executor = callback_threads.executor(context=node.context)
    try:
        assert executor._executor._max_workers == callback_threads.THREADS == 2
    finally:
        executor.shutdown()


def test_a_node_without_parameter_services_is_refused_clearly():
    import rclpy
    from rclpy.context import Context
    context = Context()
    rclpy.init(context=context)
    try:
        bare = rclpy.create_node('bare', context=context, start_parameter_services=False)
        with pytest.raises(RuntimeError, match=r'bare/set_parameters.*found 0'):
            callback_threads.setting_group(bare)
        bare.destroy_node()
    finally:
        rclpy.shutdown(context=context)
