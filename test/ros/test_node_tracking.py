"""The node's current-situation output over Fast DDS: a labelled sequence, pose timeout, reset, bad poses."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import pytest
from ros_helpers import TASK, pose_msg, send, stamp, start, wait_cell, wrench_msg
from ros_helpers import until as poll_until
from std_srvs.srv import Trigger

from contact_state_estimator import load_task
from contact_state_estimator.estimation.fusion import HELD
from contact_state_estimator.tasks.sequences import CORNER_CHAINS, MINI45_EPS, SequenceGenerator, SequenceSettings

EPS = {'epsilon.fx': MINI45_EPS[0], 'epsilon.fy': MINI45_EPS[1], 'epsilon.tau': MINI45_EPS[2]}


def feed(node, probe, seq, until: int | None = None):
    """Poses and wrenches in stamp order, each taken by the node before the next (the results are collected)."""
    stop = len(seq.stamps) if until is None else until
    pose_k = 0
    for k in range(stop):
        while pose_k < len(seq.pose_stamps) and seq.pose_stamps[pose_k] <= seq.stamps[k]:
            x, y, yaw = seq.poses[pose_k]
            seen = node.stats.poses
            probe.pose_pub.publish(pose_msg(x, y, yaw, *stamp(float(seq.pose_stamps[pose_k]))))
            assert poll_until(lambda seen=seen: node.stats.poses > seen), 'pose not taken'
            assert wait_cell(node), 'cell not solved'   # (as the pose's samples would wait)
            pose_k += 1
        fx, fy, tau = seq.wrenches[k]
        send(node, probe, [wrench_msg([fx, fy, 0.0], [0.0, 0.0, tau], 'block', *stamp(float(seq.stamps[k])))])
    assert probe.spin_until(lambda: len(probe.estimates) >= stop, 10.0)


@pytest.fixture(scope='module')
def sequence():
    task = load_task(TASK)
    return SequenceGenerator(task).generate(CORNER_CHAINS['via_v1'], 21)


def test_a_labelled_sequence_over_dds_is_tracked(ros, sequence):
    node, probe = start(ros, **EPS)
    probe.connect(node)
    assert probe.spin_until(lambda: node.count_subscribers('pose') > 0 and probe.pose_pub.get_subscription_count() > 0)
    step = 3   # every third sample (800 of 2400): enough to follow the chain, quick enough for a test
    seq = sequence
    keep = np.arange(0, len(seq.stamps), step)
    sub = type(seq)(seq.names, seq.stamps[keep], seq.wrenches[keep], seq.truth[keep], seq.pose_stamps, seq.poses,
                    seq.segments, seq.outliers[keep])
    feed(node, probe, sub)
    estimates = probe.estimates
    assert len(estimates) == len(sub.stamps) == len(probe.results)
    names = sub.names
    got = [e.estimate for e in estimates]
    accuracy = np.mean([g == names[t] for g, t in zip(got, sub.truth)])
    assert accuracy >= 0.97, accuracy
    last = estimates[-1]
    assert last.task == 'block_in_corner' and last.estimate == 'seated' and last.configuration_used
    assert len(last.posterior) == len(names) and math.isclose(sum(last.posterior), 1.0, rel_tol=1e-9)
    assert last.probability == pytest.approx(max(last.posterior))
    assert set(last.fused) <= set(probe.results[-1].compatible) and last.note == ''
    assert [e.header.stamp.sec for e in estimates] == [r.header.stamp.sec for r in probe.results]
    assert last.time_in_estimate > 0.3


def test_a_contact_that_breaks_is_followed_within_10_ms(ros):
    """Issue 36, over DDS, force alone: the block flat on the floor lifts one vertex (v2 breaks).

    After the break the fused set still holds bottom_on_floor (a contact may carry no force), and only
    v1_on_floor is minimal: the estimate must drop the broken contact within 10 ms, and keep it dropped.
    No near-zero-force pauses (a pause at the break would hide it by design); the generator's outliers stay.
    """
    task = load_task(TASK)
    chain = [('free', 0.2), ('v1_on_floor', 0.3), ('bottom_on_floor', 0.3), ('v1_on_floor', 0.3)]
    seq = SequenceGenerator(task, SequenceSettings(pause=0.0)).generate(chain, 5)
    force_only = dataclasses.replace(seq, pose_stamps=seq.pose_stamps[:0], poses=seq.poses[:0])
    node, probe = start(ros, **EPS)
    feed(node, probe, force_only)
    got = [e.estimate for e in probe.estimates]
    assert len(got) == len(seq.stamps)
    truth = [seq.names[t] for t in seq.truth]
    broke = next(k for k in range(1, len(truth)) if truth[k - 1] == 'bottom_on_floor' and truth[k] == 'v1_on_floor')
    assert got[broke - 1] == 'bottom_on_floor'
    followed = next(k for k in range(broke, len(got)) if got[k] == 'v1_on_floor')
    assert seq.stamps[followed] - seq.stamps[broke] <= 0.010, seq.stamps[followed] - seq.stamps[broke]
    after = got[followed:]
    assert after.count('v1_on_floor') >= 0.99 * len(after), sorted(set(after))


def test_an_old_pose_is_not_used_and_the_note_says_why(ros):
    node, probe = start(ros, **EPS, pose_timeout=0.05)
    probe.connect(node)
    assert probe.spin_until(lambda: probe.pose_pub.get_subscription_count() > 0)
    seen = node.stats.poses
    probe.pose_pub.publish(pose_msg(0.03, 0.03, 0.3, *stamp(0.0)))   # far from everything: only free
    assert poll_until(lambda: node.stats.poses > seen) and wait_cell(node)
    push = ([0.0, 3.0, 0.0], [0.0, 0.0, 0.12])
    send(node, probe, [wrench_msg(*push, 'block', *stamp(0.01)), wrench_msg(*push, 'block', *stamp(0.2))])
    assert probe.spin_until(lambda: len(probe.estimates) >= 2)
    fresh, old = probe.estimates[-2:]
    # a push in free space: nothing fits, and the estimate (free) is held through what may be an outlier
    assert fresh.configuration_used and fresh.fused == [] and fresh.note == HELD and fresh.estimate == 'free'
    assert not old.configuration_used and 'pose_timeout (0.05 s)' in old.note
    assert 'v2_on_floor' in old.fused


def test_no_pose_at_all(ros):
    node, probe = start(ros, **EPS)
    probe.connect(node)
    send(node, probe, [wrench_msg([0.0, 3.0, 0.0], [0.0, 0.0, 0.12], 'block', *stamp(0.0))])
    assert probe.spin_until(lambda: bool(probe.estimates))
    assert probe.estimates[-1].note == 'no pose received: configuration not used'


def test_reset_tracking_service(ros, sequence):
    node, probe = start(ros, **EPS)
    probe.connect(node)
    client = probe.node.create_client(Trigger, '/contact_state_estimator/reset_tracking')
    pushes = [w for w, t in zip(sequence.wrenches, sequence.truth) if sequence.names[t] == 'bottom_on_floor'][:5]
    send(node, probe, [wrench_msg([fx, fy, 0.0], [0.0, 0.0, tau], 'block', *stamp(k * 1e-3))
                       for k, (fx, fy, tau) in enumerate(pushes)])
    before = probe.estimates[-1].estimate
    response = probe.call(client, Trigger.Request())
    assert response.success and 'prior' in response.message
    send(node, probe, [wrench_msg([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 'block', *stamp(0.006))])   # fits everything
    assert probe.spin_until(lambda: len(probe.estimates) >= 6)
    assert probe.estimates[-1].estimate == 'free' and before != 'free'
    assert probe.estimates[-1].time_in_estimate == 0.0
    node.set_parameters([__import__('rclpy').parameter.Parameter('tracking.enabled', value=False)])
    response = probe.call(client, Trigger.Request())
    assert not response.success and 'disabled' in response.message


def test_bad_poses_are_counted_and_skipped(ros):
    node, probe = start(ros, **EPS)
    probe.connect(node)
    assert probe.spin_until(lambda: probe.pose_pub.get_subscription_count() > 0)
    bad = pose_msg(0.0, 0.0, 0.0)
    bad.pose.orientation.w = 0.0   # a zero quaternion
    probe.pose_pub.publish(bad)
    assert probe.spin_until(lambda: node.stats.bad_poses == 1)
    assert node.stats.poses == 0


def test_markers_when_enabled(ros):
    from rclpy.qos import QoSProfile
    from visualization_msgs.msg import Marker, MarkerArray
    node, probe = start(ros, **EPS, **{'markers.enabled': True})
    probe.connect(node)
    arrays = []
    probe.node.create_subscription(MarkerArray, '/contact_state_estimator/markers', arrays.append, QoSProfile(depth=10))
    assert probe.spin_until(lambda: node.count_publishers('/contact_state_estimator/markers') > 0)
    send(node, probe, [wrench_msg([0.5, 4.0, 0.0], [0.0, 0.0, 0.16], 'block', *stamp(0.0))])
    assert probe.spin_until(lambda: bool(arrays), 5.0)
    markers = arrays[-1].markers
    assert markers[0].action == Marker.DELETEALL
    drawn = markers[1:]
    assert {m.header.frame_id for m in markers} == {'block'}
    ids = [(m.ns, m.id) for m in drawn]
    assert len(ids) == len(set(ids))
    by_ns = {}
    for m in drawn:
        by_ns.setdefault(m.ns, []).append(m)
    assert len(by_ns['parts']) == 3 and len(by_ns['contacts']) == 4 and len(by_ns['cones']) == 4
    (force,) = by_ns['force']
    assert force.type == Marker.ARROW and len(force.points) == 2
    result = probe.results[-1]
    active = {c for s in load_task(TASK).situations if s.name in result.minimal for c in s.contacts}
    for m, contact in zip(by_ns['contacts'], [c.name for c in load_task(TASK).contacts]):
        assert (m.color.g > 0.7) == (contact in active), contact
    count = len(arrays)
    probe.spin_until(lambda: False, 0.35)   # no new result: no new array
    assert len(arrays) == count
    # Another state (nothing touching: no contact in minimal), sent as a burst: few arrays, same ids.
    burst = [wrench_msg([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 'block', *stamp(0.1 + 1e-3 * k)) for k in range(200)]
    start_time = time.monotonic()
    send(node, probe, burst)
    assert probe.spin_until(lambda: len(arrays) > count and list(probe.results[-1].minimal) == ['free'], 5.0)
    probe.spin_until(lambda: False, 0.3)
    elapsed = time.monotonic() - start_time
    assert len(arrays) - count <= elapsed / 0.1 + 1   # at most 10 Hz
    latest = arrays[-1].markers[1:]
    assert [(m.ns, m.id) for m in latest] == [i for i in ids if i[0] != 'force']   # stable ids; no force: no arrow
    assert all(m.color.g < 0.7 for m in latest if m.ns in ('contacts', 'cones'))


def test_no_markers_by_default_and_no_marker_timer_either(ros):
    node, probe = start(ros, **EPS)
    assert node._snapshot.view is None
    assert not node.markers_armed   # an idle 10 Hz timer would wake the executor, which holds the GIL


def test_markers_switched_on_and_off_at_run_time_arm_and_disarm_their_timer(ros):
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile
    from visualization_msgs.msg import MarkerArray
    node, probe = start(ros, **EPS)
    arrays = []
    probe.node.create_subscription(MarkerArray, '/contact_state_estimator/markers', arrays.append, QoSProfile(depth=10))
    (result,) = node.set_parameters([Parameter('markers.enabled', value=True)])
    assert result.successful and node.markers_armed
    send(node, probe, [wrench_msg([0.5, 4.0, 0.0], [0.0, 0.0, 0.16], 'block', *stamp(0.0))])
    assert probe.spin_until(lambda: bool(arrays), 5.0)
    (result,) = node.set_parameters([Parameter('markers.enabled', value=False)])
    assert result.successful and not node.markers_armed
    count = len(arrays)
    send(node, probe, [wrench_msg([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 'block', *stamp(0.1))])
    probe.spin_until(lambda: False, 0.3)
    assert len(arrays) == count


@pytest.mark.parametrize('mode', ['every_sample', 'on_change'])
def test_the_rehearsals_run_the_node_path_on_a_stand_in_and_leave_no_trace(ros, monkeypatch, mode):
    from rclpy.parameter import Parameter

    from contact_state_estimator.ros import node as node_module
    calls = []
    one = node_module.ContactStateEstimatorNode._one

    def recorded(self, data, together=False):   # who runs _one, on what
        calls.append((self, self._snapshot, self.stats, self._wake_up_sends))
        ways.append(together)
        one(self, data, together)
    ways: list[bool] = []
    monkeypatch.setattr(node_module.ContactStateEstimatorNode, '_one', recorded)
    node, probe = start(ros, **EPS, **{'markers.enabled': True, 'output.mode': mode})
    # at start: made-up messages through _one, on a stand-in with a copy of the snapshot, throwaway
    # statistics and the sends collected in lists
    assert len(calls) >= 2 * node_module.REHEARSAL_ROUNDS

    def on_stand_ins(calls):
        return all(who is not node and snapshot is not node._snapshot and snapshot.estimator is node._snapshot.estimator
                   and stats is not node.stats and sends is not None for who, snapshot, stats, sends in calls)
    assert on_stand_ins(calls)
    assert set(ways) == {True, False} and not ways[-1]   # both ways (see _one), the last as one message alone
    assert all(len(sends[0]) == len(sends[1]) > 0 for *_, sends in calls[-1:])   # both were "published"
    tracker = node._snapshot.fusion.tracker
    assert tracker.last_stamp is None and np.array_equal(tracker.belief, tracker.prior)
    assert calls[0][1].fusion.tracker is not tracker
    assert node.stats.received == 0 and node.stats.published == 0 and node.stats.unsent == 0
    assert node._wake_up_sends is None and node._latest is None and node._snapshot.held is None
    probe.spin_until(lambda: False, 0.3)
    assert probe.results == [] and probe.estimates == []   # nothing was published
    calls.clear()
    (result,) = send(node, probe, [wrench_msg([0.5, 4.0, 0.0], [0.0, 0.0, 0.16], 'block', *stamp(0.0))])
    assert [who for who, *_ in calls] == [node] and calls[0][1] is node._snapshot and calls[0][3] is None
    assert result.samples == 1 and node.stats.received == 1 and node.stats.published == 1
    # the result goes out before the tracker steps (as on the compiled path): its estimate comes after the step
    assert probe.spin_until(lambda: len(probe.estimates) == 1)
    belief = tracker.belief.copy()
    calls.clear()
    # the hidden rehearsal topics carry the last few made-up messages of each type (and only those)
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from contact_state_msgs.msg import ContactEstimate, ContactSituations
    rehearsed: dict[str, list] = {'situations': [], 'estimates': []}
    for kept, topic, kind_type in zip(rehearsed.values(), node_module.REHEARSAL_TOPICS,
                                      (ContactSituations, ContactEstimate)):
        probe.node.create_subscription(kind_type, f'{node.get_fully_qualified_name()}/{topic[2:]}', kept.append,
                                       QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    assert probe.spin_until(lambda: all(p.get_subscription_count() == 1 for p in node._rehearsal_pubs))
    assert node.set_parameters([Parameter('epsilon.tau', value=EPS['epsilon.tau'] * 2)])[0].successful
    assert len(calls) >= 2 * node_module.REHEARSAL_ROUNDS and on_stand_ins(calls)   # a set rehearses too
    assert np.array_equal(node._snapshot.fusion.tracker.belief, belief) and node.stats.received == 1
    per_set = node_module.REHEARSAL_PUBLICATIONS
    assert probe.spin_until(lambda: all(len(kept) >= per_set for kept in rehearsed.values()), 5)
    probe.spin_until(lambda: False, 0.3)
    assert [len(kept) for kept in rehearsed.values()] == [per_set, per_set]
    assert all(m.header.frame_id == node.config.frame_id and m.task == 'block_in_corner'
               for kept in rehearsed.values() for m in kept)
    assert len(probe.results) == 1 and len(probe.estimates) == 1   # nothing more on the node's own topics


def test_a_failing_rehearsal_is_logged_and_the_node_goes_on(ros, monkeypatch):
    from contact_state_estimator.ros import node as node_module
    one = node_module.ContactStateEstimatorNode._one
    warnings = []

    def failing(self, data, together=False):
        if '_parameters' not in vars(self):   # a stand-in: Node.__init__ never ran on it
            raise RuntimeError('broken rehearsal')
        one(self, data, together)
    monkeypatch.setattr(node_module.ContactStateEstimatorNode, '_one', failing)
    monkeypatch.setattr(node_module.ContactStateEstimatorNode, 'get_logger',
                        lambda self: type('L', (), {'warning': lambda _, text: warnings.append(text),
                                                    'info': lambda _, text: None})())
    node, probe = start(ros, **EPS)
    assert sum('broken rehearsal' in w for w in warnings) == 1
    assert len(send(node, probe, [wrench_msg([0.5, 4.0, 0.0], [0.0, 0.0, 0.16], 'block', *stamp(0.0))])) == 1
    # after a set too: the set stands, and so does the node
    from rclpy.parameter import Parameter
    assert node.set_parameters([Parameter('epsilon.tau', value=EPS['epsilon.tau'] * 2)])[0].successful
    assert sum('broken rehearsal' in w for w in warnings) == 2 and node.config.eps[2] == EPS['epsilon.tau'] * 2
    assert len(send(node, probe, [wrench_msg([0.5, 4.0, 0.0], [0.0, 0.0, 0.16], 'block', *stamp(0.1))])) == 1
