"""Encoding on demand, over Fast DDS: a topic nobody subscribes to is not encoded, on_change encodes a run once.

The tracker and the on_change runs advance either way, so what a subscriber gets (also one that
comes late) equals the library's tracker run over every input.
"""

from __future__ import annotations

from itertools import compress

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_helpers import Probe, close_context, new_context, send, start, wait_until, wrench_msg

from contact_state_estimator.estimation.estimator import Estimator
from contact_state_estimator.estimation.fusion import Fusion, fusion_settings
from contact_state_estimator.ros import node as node_module
from contact_state_estimator.tasks.sequences import MINI45_EPS
from contact_state_msgs.msg import ContactEstimate, ContactSituations

EPS = {'epsilon.fx': MINI45_EPS[0], 'epsilon.fy': MINI45_EPS[1], 'epsilon.tau': MINI45_EPS[2]}
A = (0.0, 3.0, 0.12)     # v2 on the floor
B = (0.0, 3.0, -0.12)    # v1 on the floor
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def inputs(pattern: str, t0: int = 50) -> list[tuple[tuple[float, float, float], int, int]]:
    """(wrench, sec, nanosec) per letter, 1 ms apart."""
    return [((A if c == 'A' else B), t0, k * 1_000_000) for k, c in enumerate(pattern)]


def msgs(rows):
    return [wrench_msg([w[0], w[1], 0.0], [0.0, 0.0, w[2]], 'block', sec, nanosec) for w, sec, nanosec in rows]


def reference(node, rows):
    """Per input, as the library computes it: (compatible names, estimate name, posterior)."""
    estimator = Estimator(node.config)
    fusion = Fusion(node.config.task, fusion_settings(node.config.values))
    names = estimator.names
    out = []
    for (fx, fy, tau), sec, nanosec in rows:
        s = estimator.sample([fx, fy, 0.0, 0.0, 0.0, tau], 'block')
        _, _, _, estimate, _ = fusion.update_one(s.compatible, sec + nanosec * 1e-9)
        out.append((list(compress(names, s.compatible)), names[estimate], fusion.tracker.belief.copy()))
    return out


def drop_subscription(probe, node, topic: str, publisher) -> None:
    sub = next(s for s in probe.node.subscriptions if s.topic_name == f'/{topic}')
    probe.node.destroy_subscription(sub)
    which = 0 if topic == 'contact_situations' else 1   # and the node has asked DDS since
    assert probe.spin_until(lambda: publisher.get_subscription_count() == 0 and not node.listening[which],
                            30.0), f'{topic} still subscribed'


def test_a_closed_context_leaves_no_probe_behind_in_the_domain(ros):
    """The tests' teardown destroys the probes too, so a later test's publisher counts only its own subscribers.

    (A probe only shut down with its context stayed a subscriber to contact_estimate until the garbage
    collector found it, and drop_subscription above waited in vain.)
    """
    old = new_context()
    executor = SingleThreadedExecutor(context=old)
    ghost = Probe(old, executor)   # still referenced below, as a test's frame or a traceback may hold one
    context, _, nodes = ros
    node = Node('listener_count', context=context)
    nodes.append(node)
    publisher = node.create_publisher(ContactEstimate, 'contact_estimate', RELIABLE)
    wait_until(lambda: publisher.get_subscription_count() >= 1)
    assert publisher.get_subscription_count() == 1   # the other context's probe, over DDS
    close_context(old, executor)
    assert wait_until(lambda: publisher.get_subscription_count() == 0) and ghost.node is not None


def index_of(rows, msg) -> int:
    return next(k for k, (_, sec, nanosec) in enumerate(rows)
                if (sec, nanosec) == (msg.header.stamp.sec, msg.header.stamp.nanosec))


@pytest.mark.parametrize('how', ['single', 'single_python', 'burst', 'batch', 'mixed'])
def test_on_change_with_tracking_pairs_each_result_with_its_estimate(ros, how, monkeypatch):
    """single: one input per wake-up (the compiled loop where it is available; single_python: the
    Python loop); burst: the compiled loop (where available) drains a burst; batch: the Python loop
    drains the burst as batches; mixed: a run held by the Python single-sample path is closed in a batch."""
    monkeypatch.setattr(node_module, 'SMALL_BATCH', 1)   # a wake-up with 2 or more messages: the batch path
    # batch, mixed: the wrench thread waits 0.1 s after a wake-up, so that the burst queues up even where the
    # node keeps pace with the publisher (which turns the compiled loop off too)
    coalesce = {'input.coalesce': 0.1} if how in ('batch', 'mixed') else {}
    node, probe = start(ros, **EPS, **{'output.mode': 'on_change', 'output.max_period': 60.0}, **coalesce)
    if how not in ('single', 'burst'):
        node._input.compiled = None
    rows = inputs('AAABBAAAB' if how.startswith('single') else 'AAAABBBAAB' * 8)
    one_by_one = {'single': len(rows), 'single_python': len(rows), 'burst': 0, 'batch': 0, 'mixed': 3}[how]
    results = send(node, probe, msgs(rows[:one_by_one]))
    if one_by_one < len(rows):   # no waiting: the node drains several per wake-up (the batch path)
        for msg in msgs(rows[one_by_one:]):
            probe.pub.publish(msg)
        assert probe.spin_until(lambda: node.stats.received >= len(rows))
        # Until the results account for every input: the node counts an input as received before it
        # publishes its result, so "as many results as published" can hold with none yet (a CI run saw 0 of 80).
        probe.spin_until(lambda: sum(r.samples for r in probe.results) >= len(rows) and
                         len(probe.estimates) >= len(probe.results), 30.0)   # (a loaded machine is slow)
        results = probe.results
        if coalesce:   # the burst came in batches
            assert node._input.wakeups <= one_by_one + (len(rows) - one_by_one) // 2, node._input.wakeups
    assert probe.spin_until(lambda: len(probe.estimates) >= len(results))
    expected = reference(node, rows)
    assert sum(r.samples for r in results) == len(rows)
    assert [(e.header.stamp.nanosec, e.samples) for e in probe.estimates] == \
        [(r.header.stamp.nanosec, r.samples) for r in results]
    for result, estimate in zip(results, probe.estimates):
        compatible, name, posterior = expected[index_of(rows, result)]
        assert list(result.compatible) == compatible
        assert estimate.estimate == name
        assert list(estimate.posterior) == pytest.approx(posterior, abs=1e-12)
    if how.startswith('single'):   # one result per run; a run's result is its latest input, published when the next run starts
        assert [(r.header.stamp.nanosec // 1_000_000, r.samples) for r in results] == \
            [(0, 1), (2, 2), (3, 1), (4, 1), (5, 1), (7, 2), (8, 1)]


@pytest.mark.parametrize('loop', ['python', 'compiled'])
def test_an_unsubscribed_estimate_is_not_encoded_and_a_late_subscriber_gets_the_tracked_state(ros, loop):
    node, probe = start(ros, **EPS)
    if loop == 'python':
        node._input.compiled = None   # (the compiled loop does not use the Python encoder counted here)
    drop_subscription(probe, node, 'contact_estimate', node._estimate_pub)
    encoded = []
    estimates = node._snapshot.estimates
    original = estimates.encode_prefix
    estimates.encode_prefix = lambda *a: encoded.append(a) or original(*a)   # count the encodings
    rows = inputs('AABBBAAABB')
    first, later = rows[:6], rows[6:]
    assert len(send(node, probe, msgs(first))) == len(first)
    assert encoded == [] and probe.estimates == []
    assert node.stats.unsent == 0 and node.stats.published == len(first)
    probe.node.create_subscription(ContactEstimate, 'contact_estimate', probe.estimates.append, RELIABLE)
    assert probe.spin_until(lambda: node.listening[1])
    send(node, probe, msgs(later))
    assert probe.spin_until(lambda: len(probe.estimates) >= len(later))
    if loop == 'python':
        assert len(encoded) == len(later), [a[:2] for a in encoded]
    expected = reference(node, rows)[len(first):]   # the tracker ran on the unsent inputs too
    for estimate, (_, name, posterior) in zip(probe.estimates, expected):
        assert estimate.estimate == name
        assert list(estimate.posterior) == pytest.approx(posterior, abs=1e-12)


def test_results_nobody_subscribes_to_are_counted_not_sent(ros):
    node, probe = start(ros, **EPS)
    drop_subscription(probe, node, 'contact_situations', node._output)
    drop_subscription(probe, node, 'contact_estimate', node._estimate_pub)
    for msg in msgs(inputs('ABAB')):
        seen = node.stats.received
        probe.pub.publish(msg)
        assert probe.spin_until(lambda seen=seen: node.stats.received > seen)
    assert (node.stats.published, node.stats.unsent) == (0, 4)
    values = dict(node.stats.report(node.config, 0.0)[2])
    assert values['results published'] == '0' and values['results not sent (no subscriber)'] == '4'
    probe.node.create_subscription(ContactSituations, 'contact_situations', probe.results.append, RELIABLE)
    assert probe.spin_until(lambda: node.listening[0])
    results = send(node, probe, msgs(inputs('BA', t0=51)))
    assert [r.header.stamp.sec for r in results] == [51, 51] and node.stats.published == 2
    assert np.isclose(results[0].wrench[2], B[2])
