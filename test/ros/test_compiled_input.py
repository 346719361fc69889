"""The compiled input loop over real Fast DDS: the same outputs as the Python loop, and its hand-backs."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.parameter import Parameter
from ros_helpers import EPS, TASK, pose_msg, send, start, wait_cell, wrench_msg
from std_srvs.srv import Trigger

from contact_state_estimator import load_task
from contact_state_estimator.estimation.statistics import LIVE_EMPTY, LIVE_PUBLISHED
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


def _both_ways(ros, msgs, params, wait=None):
    """Two fresh nodes, one each way, the same inputs one at a time: (results, estimates) of each, as fields.

    ``wait``: a predicate (of the probe) to wait for after the inputs, e.g. an on_change run's flush.
    """
    outputs = []
    for compiled in (True, False):
        node, probe = start(ros, **params)
        if not compiled:
            node._input.compiled = None
        results = send(node, probe, msgs)
        if wait is not None:
            assert probe.spin_until(lambda p=probe: wait(p), 10.0)
        if params.get('tracking.enabled', True):
            assert probe.spin_until(lambda p=probe: len(p.estimates) >= len(p.results), 5.0)
        if compiled:   # the loop did serve
            assert node.stats.live[LIVE_PUBLISHED] > 0
        outputs.append(([_fields(r) for r in probe.results], [_fields(e) for e in probe.estimates]))
        assert probe.results[:len(results)] == results
        node._input.stop()   # (the next node takes the same topics)
        probe.node.destroy_node()
    assert outputs[0] == outputs[1]
    return outputs[0]


@pytest.mark.parametrize('params', [{}, {'output.mode': 'on_change', 'output.max_period': 60.0},
                                    {'output.mode': 'on_change', 'output.max_period': 1e-6},
                                    {'output.mode': 'on_change', 'output.max_period': 60.0,
                                     'tracking.enabled': False}],
                         ids=['every_sample', 'on_change', 'on_change_short_period', 'on_change_no_tracking'])
def test_the_same_outputs_as_the_python_loop(ros, params):
    """Equal results and estimates, field for field (the samples field too), in both output modes."""
    msgs = _messages(3)
    results, estimates = _both_ways(ros, msgs, params)
    assert sum(r['samples'] for r in results) == len(msgs)
    assert len(estimates) == (0 if params.get('tracking.enabled') is False else len(results))
    if params.get('output.max_period') == 60.0:
        assert len(results) < len(msgs)   # (runs of more than one input)
    else:
        assert len(results) == len(msgs)


@pytest.mark.parametrize('tracking', [False, True])
def test_an_on_change_run_held_on_either_path_is_closed_on_the_other(ros, tracking):
    """Runs that cross between the loop and the Python path, and a flush.

    The loop hands back a frame_id beyond ASCII (the Python path checks its UTF-8); with no frame
    check, such an input is classified and joins its run. Upper case: in frame 'block'; lower case:
    in 'blöck'. A and a: v2 on the floor; P and p: a pull (no situation); B: v1 on the floor.
    """
    wrenches = {'a': ([0.0, 3.0, 0.0], [0.0, 0.0, 0.12]), 'p': ([0.0, -3.0, 0.0], [0.0, 0.0, 0.0]),
                'b': ([0.0, 3.0, 0.0], [0.0, 0.0, -0.12])}
    pattern = 'AAAaaApPpAABBB'
    msgs = [wrench_msg(*wrenches[c.lower()], 'block' if c.isupper() else 'blöck', sec=k)
            for k, c in enumerate(pattern)]
    results, estimates = _both_ways(ros, msgs, {'output.mode': 'on_change', 'output.max_period': 0.3,
                                                'tracking.enabled': tracking, 'frame_id': ''},
                                    wait=lambda p: sum(r.samples for r in p.results) >= len(pattern))
    stamps = [(r['header'][0], r['header'][2], r['samples']) for r in results]
    assert sum(samples for *_, samples in stamps) == len(pattern) and stamps[-1][0] == 13   # the last: flushed
    if tracking:   # (the estimate and fused set end runs too, as the tracker settles)
        assert [(e['header'][0], e['header'][2], e['samples']) for e in estimates] == stamps
    else:   # held by the loop, closed by the Python path (at 6); held by the Python path, closed by the loop (9)
        assert stamps == [(0, 'block', 1), (5, 'block', 5), (6, 'blöck', 1), (8, 'blöck', 2), (9, 'block', 1),
                          (10, 'block', 1), (11, 'block', 1), (13, 'block', 2)]


def test_unusual_messages_go_to_the_python_path_and_the_loop_goes_on(ros):
    node, probe = start(ros, frame_id='block')
    warned = []
    warn = node._warn
    node._warn = lambda reason, text: warned.append(reason) or warn(reason, text)
    msgs = [wrench_msg([0.0, 3.0, 0.0], [0.0, 0.0, 0.12], 'block', sec=1),
            wrench_msg([0.0, 3.0, 0.0], [0.0, 0.0, 0.12], 'tool', sec=2),     # frame mismatch: skipped
            wrench_msg([float('nan'), 3.0, 0.0], [0.0, 0.0, 0.1], 'block', sec=3),   # not finite: skipped
            wrench_msg([0.0, -3.0, 0.0], [0.0, 0.0, 0.0], 'block', sec=4),    # pulls: empty (the loop's), published
            wrench_msg([0.0, 3.0, 0.0], [0.0, 0.0, -0.12], 'block', sec=5)]
    results = send(node, probe, msgs)
    assert [r.header.stamp.sec for r in results] == [1, 4, 5]
    assert list(results[1].compatible) == [] and 'v1_on_floor' in results[2].minimal
    stats = node.stats
    assert (stats.frame_mismatch, stats.non_finite, stats.empty, stats.received) == (1, 1, 1, 5)
    assert stats.live[LIVE_EMPTY] == 1 and probe.spin_until(lambda: 'empty' in warned, 2.0)   # warned on return
    assert {'frame_mismatch', 'non_finite'} <= set(warned)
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
    # a pose: once its cell is solved (on the worker), the next estimate is fused with it, with no poke
    generation = int(node._input.generation[0])
    probe.pose_pub.publish(pose_msg(0.0, 0.0, 0.0, sec=11, nanosec=500_000_000))
    assert probe.spin_until(lambda: node.stats.poses >= 1, 5.0) and wait_cell(node)
    assert int(node._input.generation[0]) == generation   # the loop was not made to return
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


def test_markers_keep_the_python_path(ros):
    node, probe = start(ros, **{'markers.enabled': True})
    calls = []
    original = node._serve_compiled

    def counted(*args):
        served = original(*args)
        calls.append(served)
        return served
    node._input.compiled = counted
    send(node, probe, _messages(1))
    assert calls and not any(calls)
