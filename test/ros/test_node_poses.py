"""Poses at robot rates on the node's own pose thread: cold cells on the worker, services still answering,
and the compiled loop serving stale poses and any UTF-8 frame_id."""

from __future__ import annotations

import dataclasses
import math
import threading
import time

import numpy as np
import pytest
from rcl_interfaces.srv import GetParameters
from ros_helpers import STAMP_T0, TASK, pose_msg, send, stamp, start, until, wait_cell, wrench_msg

from contact_state_estimator import compiled
from contact_state_estimator.estimation.fusion import stale_note
from contact_state_estimator.ros import compiled_input
from contact_state_estimator.tasks.sequences import CORNER_CHAINS, MINI45_EPS, SequenceGenerator

EPS = {'epsilon.fx': MINI45_EPS[0], 'epsilon.fy': MINI45_EPS[1], 'epsilon.tau': MINI45_EPS[2]}


def test_a_moving_pose_stream_at_1_khz_keeps_the_estimate_and_the_services(ros):
    """Poses at 1 kHz (the segment's pose, moving within the noise), wrenches of a labelled sequence, and a
    get_parameters call after every few wrenches: every call answers while cells are solved on the worker,
    no pose reaches the executor, and the estimate follows the labels."""
    from contact_state_estimator import load_task
    task = load_task(TASK)
    seq = SequenceGenerator(task).generate(CORNER_CHAINS['via_v1'], 21)
    node, probe = start(ros, **EPS)
    assert probe.spin_until(lambda: probe.pose_pub.get_subscription_count() > 0)
    clock = {'t': 0.0}
    stop = threading.Event()
    starts = np.array([a for a, _, _ in seq.segments])

    def stream() -> None:   # 1 kHz, the pose of the segment the wrenches are in, with a small motion
        k = 0
        while not stop.is_set():
            t = clock['t']
            x, y, yaw = seq.poses[min(int(np.searchsorted(seq.pose_stamps, t)), len(seq.poses) - 1)]
            wobble = 0.0003 * math.sin(k / 7.0)
            probe.pose_pub.publish(pose_msg(x + wobble, y, yaw + 0.003 * math.sin(k / 11.0), *stamp(t)))
            k += 1
            time.sleep(0.001)
    thread = threading.Thread(target=stream, daemon=True)
    client = probe.node.create_client(GetParameters, '/contact_state_estimator/get_parameters')
    assert client.wait_for_service(timeout_sec=10.0)
    thread.start()
    answered, slowest, solving = 0, 0.0, 0
    try:
        keep = np.arange(0, len(seq.stamps), 4)
        for n, k in enumerate(keep):
            clock['t'] = t = float(seq.stamps[k])
            # as from a robot whose pose and wrench streams share one clock: the wrench of time t goes out once
            # the node holds a pose of time t (the test's own threads share one GIL with the node's), and once
            # that pose's cell is solved and a later pose has used it: the estimate is then checked with the
            # configuration, whatever the load (the worker runs at nice 19: beside busy processes it can take
            # seconds a cell, and meanwhile the samples go unfiltered, soundly, and less often right)
            assert until(lambda t=t: (node._poses._latest or (0, 0, 0.0))[2] >= STAMP_T0 + t - 1e-6), 'no pose of time t'
            if not node._poses.cells.wait_for(*node._poses._latest[:2], 0.0):
                solving += 1
                assert wait_cell(node, 120.0), 'cell not solved'
                seen = node.stats.poses
                assert until(lambda seen=seen: node.stats.poses > seen + 1), 'no pose after the solve'
            fx, fy, tau = seq.wrenches[k]
            send(node, probe, [wrench_msg([fx, fy, 0.0], [0.0, 0.0, tau], 'block', *stamp(float(seq.stamps[k])))])
            if n % 25 == 0:
                begun = time.monotonic()
                future = client.call_async(GetParameters.Request(names=['epsilon.fx']))
                assert probe.spin_until(future.done, 10.0), 'get_parameters did not answer'
                assert future.result().values[0].double_value == MINI45_EPS[0]
                answered += 1
                slowest = max(slowest, time.monotonic() - begun)
    finally:
        stop.set()
        thread.join()
    assert answered > 20 and node.stats.poses > 50
    assert solving >= 1   # (the wrenches met cold cells: the calls were answered while the worker solved)
    assert probe.spin_until(lambda: len(probe.estimates) >= len(keep), 10.0)
    names = task.situation_names
    truth = seq.truth[keep]
    got = [e.estimate for e in probe.estimates[-len(keep):]]
    accuracy = np.mean([g == names[t] for g, t in zip(got, truth)])
    assert accuracy >= 0.9, accuracy
    assert node._poses.cells.solved > 0                      # cells were solved on the worker
    assert any(e.configuration_used for e in probe.estimates)
    del starts


def test_the_compiled_loop_serves_stale_poses_and_utf8_frames(ros):
    if compiled_input.loaded().serve is None:
        pytest.skip(f'no compiled input loop: {compiled.status()}')
    node, probe = start(ros, **EPS, pose_timeout=0.05)
    assert probe.spin_until(lambda: probe.pose_pub.get_subscription_count() > 0)
    seen = node.stats.poses
    probe.pose_pub.publish(pose_msg(0.03, 0.03, 0.3, *stamp(0.0)))
    assert until(lambda: node.stats.poses > seen) and wait_cell(node)
    python_before = node.stats._classified
    compiled_before = int(node.stats.live[0])
    push = ([0.0, 3.0, 0.0], [0.0, 0.0, 0.12])
    frames = ['block', 'blöck', 'блок', 'ブロック']
    messages = [wrench_msg(*push, frame, *stamp(1.0 + 0.001 * k)) for k, frame in enumerate(frames * 5)]
    send(node, probe, messages)
    assert probe.spin_until(lambda: len(probe.estimates) >= len(messages), 10.0)
    assert node.stats._classified == python_before                      # the Python path served none
    assert int(node.stats.live[0]) - compiled_before == len(messages)   # the compiled loop all
    last = probe.estimates[-len(messages):]
    assert all(not e.configuration_used and e.note.startswith(stale_note(0.05)) for e in last)
    assert [e.header.frame_id for e in last] == frames * 5


@pytest.mark.parametrize('loop', ['compiled', 'Python'])
def test_the_pose_thread_takes_the_newest_pose_in_either_loop(ros, monkeypatch, loop):
    """Compiled (rcl's wait and takes from numba, compiled_input.drain_latest) where built, else rclpy's: a
    burst of poses leaves the newest in use; a pose longer than the compiled loop's buffer (a long frame_id)
    is still taken, through its fallback.  (DDS keeps one pose: most of a burst is dropped before a take.)"""
    if loop == 'compiled' and compiled_input.loaded().drain is None:
        pytest.skip(f'no compiled input loop: {compiled_input.loaded().status}')
    if loop == 'Python':
        python_path = dataclasses.replace(compiled_input.loaded(), drain=None)
        monkeypatch.setattr(compiled_input, 'loaded', lambda: python_path)
    node, probe = start(ros, **EPS)
    assert node._poses.loop == loop
    assert probe.spin_until(lambda: probe.pose_pub.get_subscription_count() > 0)
    for frame, t in (('corner', 1.0), ('c' * 1500, 2.0)):
        seen, superseded = node.stats.poses, node._poses.superseded
        for k in range(20):   # faster than the thread's 2 ms wait
            probe.pose_pub.publish(pose_msg(0.001 * k, 0.0, 0.0, *stamp(t + 0.0001 * k), frame_id=frame))
        last = STAMP_T0 + t + 0.0019
        assert until(lambda last=last: (node._poses._latest or (0, 0, 0.0))[2] >= last - 1e-9), frame
        assert node._poses._latest[1].x == pytest.approx(0.019)
        taken = node.stats.poses - seen
        assert taken >= 1 and taken + node._poses.superseded - superseded <= 20
