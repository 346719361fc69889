"""The compiled input loop over real Fast DDS: the same outputs as the Python loop, and its hand-backs."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.parameter import Parameter
from ros_helpers import EPS, TASK, pose_msg, send, start, wrench_msg
from std_srvs.srv import Trigger

from contact_state_estimator import load_task
from contact_state_estimator.ros import compiled_input
from contact_state_estimator.tasks.synthetic import labelled_samples

pytestmark = pytest.mark.skipif(compiled_input.loaded().serve is None, reason=compiled_input.loaded().status)


def _fields(msg):
    """Every field of a ContactSituations or ContactEstimate, comparable."""
    out = {}
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        out[name] = (value.stamp.sec, value.stamp.nanosec, value.frame_id) if name == 'header' else \
            [float(v) for v in value] if name in ('posterior', 'wrench') else \
            list(value) if isinstance(value, (list, tuple)) or hasattr(value, 'tolist') else value
    return out


def _messages(count, seed=1):
    task = load_task(TASK)
    samples = labelled_samples(np.random.default_rng(seed), task, np.array(EPS), count)
    return [wrench_msg([w[0], w[1], 0.0], [0.0, 0.0, w[2]], 'block', sec=100 + i, nanosec=1_000_000 * i)
            for i, (_, w) in enumerate(samples)]


def test_the_compiled_loop_serves_by_default_and_says_so(ros):
    node, probe = start(ros)
    assert node._input.compiled is not None
    msgs = _messages(2)
    results = send(node, probe, msgs)
    assert len(results) == len(msgs) and node.stats.errors == 0
    assert probe.spin_until(lambda: any(v.key == 'input loop' and v.value.startswith('compiled')
                                        for d in probe.diagnostics for s in d.status for v in s.values), 5.0)


def test_the_same_outputs_as_the_python_loop(ros):
    """Two fresh nodes, one each way, the same inputs: equal results and estimates, field for field."""
    msgs = _messages(3)
    outputs = []
    for compiled in (True, False):
        node, probe = start(ros)
        if not compiled:
            node._input.compiled = None
        first_estimates = len(probe.estimates)
        results = send(node, probe, msgs)
        assert probe.spin_until(lambda p=probe, f=first_estimates: len(p.estimates) - f >= len(msgs), 5.0)
        outputs.append(([_fields(r) for r in results], [_fields(e) for e in probe.estimates[first_estimates:]]))
        node._input.stop()   # (the next node takes the same topics)
        probe.node.destroy_node()
    assert outputs[0] == outputs[1]
    assert len(outputs[0][0]) == len(msgs) and len(outputs[0][1]) == len(msgs)


def test_unusual_messages_go_to_the_python_path_and_the_loop_goes_on(ros):
    node, probe = start(ros, frame_id='block')
    msgs = [wrench_msg([0.0, 3.0, 0.0], [0.0, 0.0, 0.12], 'block', sec=1),
            wrench_msg([0.0, 3.0, 0.0], [0.0, 0.0, 0.12], 'tool', sec=2),     # frame mismatch: skipped
            wrench_msg([float('nan'), 3.0, 0.0], [0.0, 0.0, 0.1], 'block', sec=3),   # not finite: skipped
            wrench_msg([0.0, -3.0, 0.0], [0.0, 0.0, 0.0], 'block', sec=4),    # pulls: empty, still published
            wrench_msg([0.0, 3.0, 0.0], [0.0, 0.0, -0.12], 'block', sec=5)]
    results = send(node, probe, msgs)
    assert [r.header.stamp.sec for r in results] == [1, 4, 5]
    assert list(results[1].compatible) == [] and 'v1_on_floor' in results[2].minimal
    stats = node.stats
    assert (stats.frame_mismatch, stats.non_finite, stats.empty, stats.received) == (1, 1, 1, 5)
    assert probe.spin_until(lambda: node._input.wakeups >= 5, 2.0)   # (merged when the loop returns)
    # longer than the loop's input buffer: the Python path answers it, then the loop the next one
    long_frame = 'f' * 5000
    node.set_parameters([Parameter('frame_id', value='')])
    results = send(node, probe, [wrench_msg([0.0, 3.0, 0.0], [0.0, 0.0, 0.12], long_frame, sec=6),
                                 wrench_msg([0.0, 3.0, 0.0], [0.0, 0.0, 0.12], 'any', sec=7)])
    assert [(r.header.frame_id, r.header.stamp.sec) for r in results] == [(long_frame, 6), ('any', 7)]
    assert node.stats.errors == 0


def test_a_parameter_set_a_pose_and_a_reset_reach_the_loop_at_once(ros):
    node, probe = start(ros)
    push = wrench_msg([0.0, 3.0, 0.0], [0.0, 0.0, 0.12], 'block', sec=10)
    before = send(node, probe, [push])[0]
    assert node.set_parameters([Parameter('epsilon.tau', value=0.5)])[0].successful
    after = send(node, probe, [wrench_msg([0.0, 3.0, 0.0], [0.0, 0.0, 0.12], 'block', sec=11)])[0]
    assert len(after.compatible) > len(before.compatible)   # the wider box, on the very next sample
    # a pose: the next estimate is fused with it
    probe.pose_pub.publish(pose_msg(0.0, 0.0, 0.0, sec=11, nanosec=500_000_000))
    assert probe.spin_until(lambda: node.stats.poses >= 1, 5.0)
    count = len(probe.estimates)
    send(node, probe, [wrench_msg([0.0, 3.0, 0.0], [0.0, 0.0, 0.12], 'block', sec=11, nanosec=600_000_000)])
    assert probe.spin_until(lambda: len(probe.estimates) > count, 5.0)
    assert probe.estimates[-1].configuration_used is True and probe.estimates[-1].note == ''
    # a reset: the next estimate starts from the prior (no time in the estimate)
    client = probe.node.create_client(Trigger, '/contact_state_estimator/reset_tracking')
    assert probe.call(client, Trigger.Request()).success
    count = len(probe.estimates)
    send(node, probe, [wrench_msg([0.0, 3.0, 0.0], [0.0, 0.0, 0.12], 'block', sec=12)])
    assert probe.spin_until(lambda: len(probe.estimates) > count, 5.0)
    assert probe.estimates[-1].time_in_estimate == 0.0


def test_on_change_and_markers_keep_the_python_path(ros):
    for params in ({'output.mode': 'on_change'}, {'markers.enabled': True}):
        node, probe = start(ros, **params)
        calls = []
        original = node._serve_compiled

        def counted(*args, original=original, calls=calls):
            served = original(*args)
            calls.append(served)
            return served
        node._input.compiled = counted
        send(node, probe, _messages(1))
        assert calls and not any(calls), params
        node._input.stop()
        probe.node.destroy_node()
