"""The node over real Fast DDS, in one process: each test its own Context and executor."""

from __future__ import annotations

import math
from pathlib import Path
import re

import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from ros_helpers import EPS, TASK, send, stamp_of, start, wrench_msg
from std_srvs.srv import Trigger

from contact_state_estimator import TaskError, compiled, load_task
from contact_state_estimator.estimation.sensor import SensorModel
from contact_state_estimator.ros import compiled_input
from contact_state_estimator.ros import node as node_module
from contact_state_estimator.ros.node import ContactStateEstimatorNode, _Snapshot
from contact_state_estimator.tasks.synthetic import labelled_samples
from contact_state_msgs.srv import Classify

PUSH = ([0.0, 3.0, 0.0], [0.0, 0.0, 0.12])   # straight down-push reaction through x = 0.04: v2_on_floor


def test_results_equal_the_library_in_order_with_stamp_and_frame(ros):
    node, probe = start(ros)
    task = load_task(TASK)
    samples = labelled_samples(np.random.default_rng(1), task, np.array(EPS), 2)
    msgs = [wrench_msg([w[0], w[1], 0.0], [0.0, 0.0, w[2]], 'block', sec=100 + i, nanosec=7 * i)
            for i, (_, w) in enumerate(samples)]
    msgs.append(wrench_msg([0.01, -0.02, 0.0], [0.0, 0.0, 0.0], 'block', sec=999))   # inside the zero box
    results = send(node, probe, msgs)
    assert len(results) == len(msgs)
    for i, ((label, w), result) in enumerate(zip(samples, results)):
        assert stamp_of(result) == {'sec': 100 + i, 'nanosec': 7 * i}
        assert result.header.frame_id == 'block' and result.task == 'block_in_corner'
        expected = task.classify(w, EPS)
        assert list(result.compatible) == expected
        assert list(result.minimal) == task.minimal(expected)
        assert result.uninformative is bool(np.all(np.abs(w) <= EPS)) and result.samples == 1
        assert list(result.wrench) == pytest.approx(w)
        assert label in result.compatible
    last = results[-1]
    assert last.uninformative is True and list(last.compatible) == task.situation_names
    assert list(last.minimal) == ['free']


def test_negative_epsilon_is_rejected_through_the_parameter_service(ros):
    node, probe = start(ros)
    client = probe.node.create_client(SetParameters, '/contact_state_estimator/set_parameters')
    request = SetParameters.Request(parameters=[Parameter('epsilon.fx', value=-0.1).to_parameter_msg()])
    (result,) = probe.call(client, request).results
    assert result.successful is False
    assert 'epsilon.fx' in result.reason
    assert node.get_parameter('epsilon.fx').value == EPS[0]
    assert node.config.eps == EPS
    assert len(send(node, probe, [wrench_msg(*PUSH)])) == 1   # still working


@pytest.mark.parametrize(('name', 'value', 'reason'), [
    ('epsilon.tau', 0.0, 'epsilon.tau must be > 0'),
    ('epsilon.fy', math.inf, 'epsilon.fy must be finite'),
    ('epsilon.fx', 'abc', 'epsilon.fx must be a number'),
    ('sensor_pose', [0.0, 1.0], 'sensor_pose must be a list of 3 numbers'),
    ('plane', 'xz', 'plane must be one of xy, yz, zx'),
    ('reaction_sign', 0, 'reaction_sign must be one of 1, -1'),
    ('bias.force', [0.0, math.nan, 0.0], 'bias.force[1] must be finite'),
    ('output.mode', 'sometimes', 'output.mode must be one of every_sample, on_change'),
    ('tare.samples', 0, 'tare.samples must be >= 1'),
])
def test_invalid_sets_are_rejected_and_old_values_stay(ros, name, value, reason):
    node, _ = start(ros)
    old = node.get_parameter(name).value
    (result,) = node.set_parameters([Parameter(name, value=value)])
    assert result.successful is False and reason in result.reason, result.reason
    assert node.get_parameter(name).value == old


def test_integers_are_accepted_for_doubles(ros):
    node, _ = start(ros)
    (result,) = node.set_parameters([Parameter('sensor_pose', value=[0, 1, 0])])
    assert result.successful, result.reason
    assert node.config.sensor.pose == (0.0, 1.0, 0.0)
    (result,) = node.set_parameters([Parameter('epsilon.fx', value=1)])
    assert result.successful and node.config.eps[0] == 1.0


def test_bad_task_file_is_rejected_and_the_old_task_kept(ros, tmp_path):
    node, probe = start(ros)
    bad = tmp_path / 'bad.yaml'
    bad.write_text('task: broken\nbasic_contacts: {}\nsituations: {free: []}\n')
    (result,) = node.set_parameters([Parameter('task_file', value=str(bad))])
    assert result.successful is False
    assert f'{bad}: basic_contacts: expected at least one basic contact' in result.reason
    assert node.get_parameter('task_file').value == TASK
    assert node.config.task.name == 'block_in_corner'
    assert send(node, probe, [wrench_msg(*PUSH)])[0].task == 'block_in_corner'
    # A good file replaces the task completely.
    good = tmp_path / 'other.yaml'
    good.write_text(Path(TASK).read_text().replace('task: block_in_corner', 'task: renamed'))
    (result,) = node.set_parameters([Parameter('task_file', value=str(good))])
    assert result.successful is True
    assert send(node, probe, [wrench_msg(*PUSH)])[0].task == 'renamed'


def test_task_description_reaches_a_late_subscriber_and_follows_changes(ros, tmp_path):
    node, probe = start(ros)
    probe.subscribe_task()   # subscribes after the node published it: transient local
    assert probe.spin_until(lambda: len(probe.tasks) >= 1)
    description = probe.tasks[-1]
    task = load_task(TASK)
    assert description.task == 'block_in_corner' and description.header.frame_id == 'block'
    assert list(description.basic_contacts) == [c.name for c in task.contacts]
    assert [s.name for s in description.situations] == task.situation_names
    assert [tuple(s.contacts) for s in description.situations] == [s.contacts for s in task.situations]
    good = tmp_path / 'other.yaml'
    good.write_text(Path(TASK).read_text().replace('task: block_in_corner', 'task: renamed'))
    assert node.set_parameters([Parameter('task_file', value=str(good))])[0].successful
    assert probe.spin_until(lambda: probe.tasks[-1].task == 'renamed')
    assert probe.tasks[-1].source == str(good)
    node.set_parameters([Parameter('epsilon.fx', value=0.1)])   # not a task change: nothing new
    count = len(probe.tasks)
    probe.spin_until(lambda: False, 0.3)
    assert len(probe.tasks) == count


def test_relative_task_file_resolves_against_installed_config(ros, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    node, _ = start(ros, task_file='block_in_corner.yaml')
    assert node.config.task.name == 'block_in_corner'


def test_non_finite_samples_are_skipped_and_counted_whatever_the_axis(ros):
    node, probe = start(ros)
    results = send(node, probe, [wrench_msg([math.nan, 1, 0], [0, 0, 0]),
                                 wrench_msg([0, 1, 0], [0, 0, math.inf]),
                                 wrench_msg([0, 1, math.nan], [0, 0, 0]),   # force.z: not in the plane
                                 wrench_msg(*PUSH)])
    assert len(results) == 1
    assert node.stats.non_finite == 3 and node.stats.classified == 1


def test_frame_mismatch_is_skipped(ros):
    node, probe = start(ros, frame_id='block')
    results = send(node, probe, [wrench_msg(*PUSH, 'tool0'), wrench_msg(*PUSH, 'block')])
    assert [r.header.frame_id for r in results] == ['block']
    assert node.stats.frame_mismatch == 1


def test_empty_result_is_published_and_counted(ros):
    node, probe = start(ros)
    results = send(node, probe, [wrench_msg([0, -30, 0], [0, 0, 0])])   # pulling the block up
    assert list(results[0].compatible) == [] and list(results[0].minimal) == [] and node.stats.empty == 1


def test_node_survives_absurd_values(ros):
    node, probe = start(ros)
    results = send(node, probe, [wrench_msg([1e308, -1e308, 1e308], [1e308, 1e308, -1e308]),
                                 wrench_msg(*PUSH)])
    assert len(results) == 2


def test_sensor_pose_reaction_sign_and_plane(ros):
    pose = [0.05, -0.02, math.pi / 2]
    node, probe = start(ros, sensor_pose=pose, reaction_sign=-1, plane='yz')
    task = load_task(TASK)
    # A wrench of 'v2_on_floor' in the task frame: 4 N straight up through v2 = (0.04, -0.03).
    task_wrench = np.array([0.0, 4.0, 0.04 * 4.0])
    # By hand: sensor at (0.05, -0.02) rotated +90 deg, so the task's +y is the sensor's +x.
    # Sensor force (4, 0); torque about the sensor origin: (0.04 - 0.05) * 4 = -0.04.
    sensor_planar = np.array([4.0, 0.0, -0.04])
    model = SensorModel(tuple(pose), -1, 'yz')
    assert model.task_wrench(sensor_planar) == pytest.approx(task_wrench)
    # plane yz reads (force.y, force.z, torque.x); the sensor reports the opposite force.
    raw_force, raw_torque = [0.0, -4.0, 0.0], [0.04, 0.0, 0.0]
    (result,) = send(node, probe, [wrench_msg(raw_force, raw_torque)])
    expected = task.seen_from(model.to_task).classify(sensor_planar, EPS)
    assert list(result.compatible) == expected
    assert 'v2_on_floor' in expected
    assert list(result.wrench) == pytest.approx(task_wrench)


OFFSET_FORCE, OFFSET_TORQUE = [-28.7, -10.6, 5.0], [0.3, -0.2, 1.96]


def _biased(force, torque):
    return [a + b for a, b in zip(force, OFFSET_FORCE)], [a + b for a, b in zip(torque, OFFSET_TORQUE)]


def test_bias_is_removed_before_the_plane_sign_and_pose(ros):
    node, probe = start(ros, sensor_pose=[0.01, 0.0, 0.2], reaction_sign=-1)
    plain = send(node, probe, [wrench_msg(*PUSH, sec=1)])
    result = node.set_parameters_atomically([Parameter('bias.force', value=OFFSET_FORCE),
                                             Parameter('bias.torque', value=OFFSET_TORQUE)])
    assert result.successful and node.config.bias_force == tuple(OFFSET_FORCE)
    biased = send(node, probe, [wrench_msg(*_biased(*PUSH), sec=2)])
    assert list(biased[0].compatible) == list(plain[0].compatible)
    assert list(biased[0].wrench) == pytest.approx(list(plain[0].wrench))


class Stream:
    """Publishes wrenches from a thread of its own (the node's executor is busy while it tares)."""

    def __init__(self, probe, sample, rate=500.0):
        import threading
        self.probe, self.sample, self.period = probe, sample, 1.0 / rate
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        import time
        while not self.stop.is_set():
            self.probe.pub.publish(wrench_msg(*self.sample()))
            time.sleep(self.period)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.stop.set()
        self.thread.join()


def _tare(probe):
    client = probe.node.create_client(Trigger, '/contact_state_estimator/tare')
    return probe.call(client, Trigger.Request(), timeout=15)


def test_tare_on_a_stream_with_an_offset_then_results_equal_the_unbiased_stream(ros):
    node, probe = start(ros, **{'tare.samples': 20})
    rng = np.random.default_rng(4)

    def resting():   # a resting sensor: offset plus noise well inside epsilon
        noise = rng.uniform(-0.01, 0.01, 6) * [1, 1, 1, 0.01, 0.01, 0.01]
        return _biased(noise[:3], noise[3:])

    with Stream(probe, resting):
        answer = _tare(probe)
    assert answer.success, answer.message
    assert 'bias.force' in answer.message
    assert list(node.get_parameter('bias.force').value) == pytest.approx(OFFSET_FORCE, abs=0.01)
    assert node.config.bias_torque == pytest.approx(OFFSET_TORQUE, abs=1e-4)
    assert probe.spin_until(lambda: len(probe.results) >= node.stats.published)   # the stream's results
    task = load_task(TASK)
    samples = labelled_samples(np.random.default_rng(8), task, np.array(EPS) / 4, 1)
    msgs = [wrench_msg(*_biased([w[0], w[1], 0.0], [0.0, 0.0, w[2]]), sec=10 + i)
            for i, (_, w) in enumerate(samples)]
    results = send(node, probe, msgs)
    for (label, w), result in zip(samples, results):
        assert list(result.wrench) == pytest.approx(w, abs=0.011)
        assert label in result.compatible


def test_tare_is_refused_on_a_noisy_stream_and_the_bias_stays(ros):
    node, probe = start(ros, **{'tare.samples': 20})
    rng = np.random.default_rng(5)
    with Stream(probe, lambda: (rng.normal(0, 3, 3), rng.normal(0, 0.1, 3))):   # something pushes
        answer = _tare(probe)
    assert answer.success is False and 'spread' in answer.message and 'unchanged' in answer.message
    assert node.config.bias_force == (0.0, 0.0, 0.0)


def test_tare_is_refused_when_a_sample_is_not_finite(ros):
    node, probe = start(ros, **{'tare.samples': 50})
    with Stream(probe, lambda: ([0.0, math.nan, 0.0], [0.0, 0.0, 0.0])):
        answer = _tare(probe)
    assert answer.success is False and 'NaN' in answer.message


def test_tare_times_out_without_samples(ros):
    node, probe = start(ros, **{'tare.timeout': 0.3})
    client = probe.node.create_client(Trigger, '/contact_state_estimator/tare')
    answer = probe.call(client, Trigger.Request())
    assert answer.success is False and 'tare.timeout' in answer.message
    assert node.config.bias_force == (0.0, 0.0, 0.0)


def test_classify_service_equals_the_topic_path(ros):
    node, probe = start(ros, sensor_pose=[0.02, 0.0, 0.1], **{'bias.force': [1.0, 0.0, 0.0]})
    client = probe.node.create_client(Classify, '/contact_state_estimator/classify')
    msgs = [wrench_msg([1.0 + 0.2 * k, 3.0, 0.0], [0.0, 0.0, 0.12 - 0.03 * k], 'block', sec=k) for k in range(4)]
    topic = send(node, probe, msgs)
    for msg, expected in zip(msgs, topic):
        answer = probe.call(client, Classify.Request(wrench=msg))
        assert answer.error == ''
        got = answer.result
        assert list(got.compatible) == list(expected.compatible)
        assert list(got.minimal) == list(expected.minimal)
        assert list(got.wrench) == pytest.approx(list(expected.wrench))
        assert stamp_of(got) == stamp_of(expected)
    # An epsilon override: a wide box is uninformative.
    answer = probe.call(client, Classify.Request(wrench=msgs[0], epsilon=[100.0, 100.0, 100.0]))
    assert answer.error == '' and answer.result.uninformative is True


@pytest.mark.parametrize(('wrench', 'epsilon', 'error'), [
    (wrench_msg([math.nan, 0, 0], [0, 0, 0]), [], 'NaN or inf'),
    (wrench_msg(*PUSH), [0.1, 0.1], 'expected 3 numbers'),
    (wrench_msg(*PUSH), [0.1, -0.1, 0.1], 'must be finite and >= 0'),
    (wrench_msg(*PUSH), [0.1, 0.0, 0.1], 'must be > 0'),
    (wrench_msg(*PUSH), [0.1, math.inf, 0.1], 'must be finite'),
])
def test_classify_service_bad_requests_give_an_error_and_the_node_lives_on(ros, wrench, epsilon, error):
    node, probe = start(ros)
    client = probe.node.create_client(Classify, '/contact_state_estimator/classify')
    answer = probe.call(client, Classify.Request(wrench=wrench, epsilon=epsilon))
    assert error in answer.error and list(answer.result.compatible) == []
    assert len(send(node, probe, [wrench_msg(*PUSH)])) == 1


def test_classify_service_refuses_another_frame(ros):
    node, probe = start(ros, frame_id='block')
    client = probe.node.create_client(Classify, '/contact_state_estimator/classify')
    answer = probe.call(client, Classify.Request(wrench=wrench_msg(*PUSH, 'tool0')))
    assert "frame 'tool0'" in answer.error


def test_diagnostics_content(ros):
    node, probe = start(ros, **{'bias.torque': [0.0, 0.0, 0.5]})
    send(node, probe, [wrench_msg([0, 3, 0], [0, 0, 0.62]), wrench_msg([math.nan, 0, 0], [0, 0, 0])])
    node.publish_diagnostics()
    assert probe.spin_until(lambda: any(
        s.values and dict((kv.key, kv.value) for kv in s.values).get('samples classified') == '1'
        for d in probe.diagnostics for s in d.status))
    status = next(s for d in probe.diagnostics for s in d.status
                  if dict((kv.key, kv.value) for kv in s.values).get('samples classified') == '1')
    values = {kv.key: kv.value for kv in status.values}
    assert status.name == 'contact_state_estimator: classification'
    assert values['samples skipped (non-finite)'] == '1'
    assert values['samples skipped (frame mismatch)'] == '0'
    assert values['messages malformed'] == '0' and values['errors'] == '0'
    assert values['empty results'] == '0'
    assert values['results published'] == '1'
    for period in ('last period', 'since start'):
        assert float(values[f'classification time mean, {period} (us)']) > 0
        assert float(values[f'classification time max, {period} (us)']) >= \
            float(values[f'classification time mean, {period} (us)'])
    assert 'input rate (Hz)' in values
    assert values['task'] == 'block_in_corner'
    assert values['epsilon (fx N, fy N, tau N*m)'] == '0.0625, 0.0625, 0.0007'
    assert values['bias torque (N*m)'] == '0, 0, 0.5'
    assert values['rotated box bound'].startswith('none: exact')
    assert values['inner loops'] == compiled.status()   # e.g. 'compiled (numba 0.68.1)'
    assert values['inner loops'].startswith(('compiled (numba ', 'numpy ('))
    assert values['pose input'] == ('compiled' if compiled_input.loaded().drain is not None else 'Python') + \
        ' (its wait and takes)'
    wakeups, per_wakeup = re.fullmatch(r'(\d+) \((\d+\.\d\d) samples a wake-up\)', values['input wake-ups']).groups()
    assert 1 <= int(wakeups) <= 2   # the two inputs came in one or two wake-ups of the input thread
    assert int(wakeups) * float(per_wakeup) == pytest.approx(int(values['samples received']), abs=0.01)
    assert status.level == bytes([1])   # a skipped sample is worth a warning
    # The next period starts afresh: no samples, no time.
    node.publish_diagnostics()
    assert probe.spin_until(lambda: any(
        dict((kv.key, kv.value) for kv in s.values).get('classification time max, last period (us)') == '0.0'
        for d in probe.diagnostics for s in d.status))


def test_bad_task_file_at_start_raises(ros, tmp_path):
    context, _, _ = ros
    with pytest.raises(TaskError, match='cannot read task file'):
        ContactStateEstimatorNode(context=context, parameter_overrides=[
            Parameter('task_file', value=str(tmp_path / 'missing.yaml'))])


def test_bad_start_value_raises_with_the_reason(ros):
    context, _, _ = ros
    with pytest.raises(TaskError, match='plane must be one of'):
        ContactStateEstimatorNode(context=context, parameter_overrides=[
            Parameter('task_file', value=TASK), Parameter('plane', value='xyz')])


@pytest.mark.parametrize('reliable', [False, True])
def test_input_reliable_chooses_the_wrench_subscriptions_reliability_and_is_read_only(ros, reliable):
    from rclpy.qos import ReliabilityPolicy
    node, probe = start(ros, **{'input.reliable': reliable})
    (info,) = probe.node.get_subscriptions_info_by_topic('/wrench')
    expected = ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT
    assert info.qos_profile.reliability == expected   # (the graph does not carry the depth)
    (result,) = node.set_parameters([Parameter('input.reliable', value=not reliable)])
    assert not result.successful and 'read-only' in result.reason
    assert node.get_parameter('input.reliable').value is reliable
    assert len(send(node, probe, [wrench_msg(*PUSH, 'block')])) == 1   # the probe's reliable publisher connects


def test_malformed_messages_are_counted_and_the_node_lives_on(ros):
    from rclpy.serialization import serialize_message
    node, probe = start(ros)
    good = serialize_message(wrench_msg(*PUSH, 'block', sec=3))
    for data in (b'\x00\x01\x00\x00\x01', good[:20], good[:12] + b'\xff\xff\xff\x7f' + good[16:]):
        seen = node.stats.received
        probe.pub.publish(data)
        assert probe.spin_until(lambda seen=seen: node.stats.received > seen)
    assert node.stats.malformed == 3 and node.stats.classified == 0
    assert [r.header.stamp.sec for r in send(node, probe, [wrench_msg(*PUSH, 'block', sec=4)])] == [4]


def count_batches(node: ContactStateEstimatorNode) -> list[int]:
    """Wrap the node's batch path: the sizes of the batches it classifies, as they come."""
    sizes: list[int] = []
    original = node.process_batch

    def counted(force, torque, frames, sec, nanosec):
        sizes.append(len(frames))
        original(force, torque, frames, sec, nanosec)
    node.process_batch = counted   # type: ignore[method-assign]
    return sizes


def test_a_wake_up_of_up_to_small_batch_messages_takes_the_single_path_and_a_larger_one_the_batch_path(ros):
    """Both send a wake-up's results together; a wake-up of one message sends at once."""
    node, probe = start(ros, **{'tracking.enabled': True})
    node._input.compiled = None   # the Python paths, whose publishers are wrapped below
    sizes = count_batches(node)
    rows = [([0.1 * k, 3.0, 0.0], [0.0, 0.0, 0.12 * (-1) ** k]) for k in range(node_module.SMALL_BATCH + 1)]
    raw = [serialize_message(wrench_msg(f, t, 'block', sec=k)) for k, (f, t) in enumerate(rows)]
    node._to_situations = node._to_estimate = True   # both topics subscribed (the probe is)
    first, first_estimate = len(probe.results), len(probe.estimates)
    sent: list[str] = []
    class Recorded:   # the result publishers' rcl handles, on which the input thread publishes raw bytes
        def __init__(self, topic: str, handle) -> None:
            self.topic, self.handle = topic, handle

        def publish_raw(self, data: bytes) -> None:
            sent.append(self.topic)
            self.handle.publish_raw(data)
    node._output_raw = Recorded('situations', node._output_raw)
    node._estimate_raw = Recorded('estimate', node._estimate_raw)
    node._on_raw_batch(raw[:-1])
    assert sizes == []   # SMALL_BATCH messages: one by one
    # and sent together at the end of the wake-up, each topic in input order, as from the batch path
    assert sent == ['situations'] * (len(raw) - 1) + ['estimate'] * (len(raw) - 1)
    node._on_raw_batch(raw[:1])   # a single message is sent as soon as it is classified
    assert sent[-2:] == ['situations', 'estimate']
    del sent[:]
    node._on_raw_batch(raw)
    assert sizes == [len(raw)]   # one more: one batch
    assert sent == ['situations'] * len(raw) + ['estimate'] * len(raw)
    total = 2 * len(raw)
    assert probe.spin_until(lambda: len(probe.results) - first >= total and
                            len(probe.estimates) - first_estimate >= total)
    one_by_one, batched = probe.results[first:first + len(raw) - 1], probe.results[first + len(raw):]
    assert [(r.header.stamp.sec, list(r.compatible), list(r.minimal)) for r in one_by_one] == \
        [(r.header.stamp.sec, list(r.compatible), list(r.minimal)) for r in batched[:-1]]


def test_wake_ups_of_a_few_messages_classify_and_track_in_one_call_with_the_same_results(ros):
    """One message a wake-up (two calls: the result first, then the tracker) and three a wake-up (one compiled
    call each, where numba is): the same bytes on both topics, message for message."""
    rng = np.random.default_rng(8)
    rows = [(rng.normal(0.0, 3.0, 3).tolist(), [0.0, 0.0, float(rng.normal(0.0, 0.1))]) for _ in range(60)]
    rows[10] = ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])   # the zero wrench: every situation compatible
    raw = [serialize_message(wrench_msg(f, t, 'block', sec=100, nanosec=k * 1_000_000))
           for k, (f, t) in enumerate(rows)]
    sent: dict[str, tuple[list[bytes], list[bytes]]] = {}
    steps = []
    for label, size in (('alone', 1), ('together', 3)):
        node, _ = start(ros, **{'tracking.enabled': True})
        node._input.compiled = None   # the Python paths (test_compiled_input.py has the compiled loop's)
        node._to_situations = node._to_estimate = True
        node._ask_listeners = lambda now: None   # (kept on: the idle wake-ups would ask DDS, and find no one)
        results, estimates = sent.setdefault(label, ([], []))
        node._output_raw = type('Kept', (), {'publish_raw': staticmethod(results.append)})()
        node._estimate_raw = type('Kept', (), {'publish_raw': staticmethod(estimates.append)})()
        step = node._snapshot.step
        if step is not None:
            run = step.run

            def counted(*args, run=run, label=label):
                steps.append(label)
                return run(*args)
            step.run = counted
        for k in range(0, len(raw), size):
            node._on_raw_batch(raw[k:k + size])
        assert node.stats.received == len(raw) and node.stats.errors == 0
    assert [len(kept) for kept in sent['alone']] == [len(kept) for kept in sent['together']] == [len(raw)] * 2
    assert sent['alone'] == sent['together']
    if compiled.loops() is not None:
        assert steps == ['together'] * len(raw)


def test_parameter_sets_while_wake_ups_of_a_few_messages_stream_all_apply(ros):
    """A wake-up's results held to its end and a parameter set being validated are separate state."""
    import threading

    node, probe = start(ros)
    raw = [serialize_message(wrench_msg([0.1 * k, 3.0, 0.0], [0.0, 0.0, 0.12], 'block', sec=k)) for k in range(3)]
    assert 1 < len(raw) <= node_module.SMALL_BATCH
    node._to_situations = node._to_estimate = True
    stop = threading.Event()
    errors: list[BaseException] = []

    def stream() -> None:
        while not stop.is_set():
            try:
                node._on_raw_batch(raw)
            except BaseException as exc:  # noqa: BLE001 - reported below
                errors.append(exc)
                return
    streamer = threading.Thread(target=stream)
    streamer.start()
    try:
        for k in range(40):
            tau = 0.001 + 0.0001 * k
            assert node.set_parameters([Parameter('epsilon.tau', value=tau)])[0].successful
            assert node.config.eps[2] == tau
    finally:
        stop.set()
        streamer.join(10)
    assert errors == [] and node.stats.errors == 0


def test_a_burst_takes_the_batch_path_with_the_same_results(ros, monkeypatch):
    monkeypatch.setattr(node_module, 'SMALL_BATCH', 1)   # every wake-up with 2 or more messages: the batch path
    # The wrench thread waits 0.1 s after a wake-up before it drains, so the burst queues up even where
    # the node keeps pace with the publisher (a fast machine did, and the test saw no batch). A coalesce
    # turns the compiled loop off too (it takes each message alone: test_compiled_input.py).
    node, probe = start(ros, **{'input.coalesce': 0.1})
    assert node._input.coalesce == 0.1 and node._input.compiled is None
    sizes = count_batches(node)
    task = load_task(TASK)
    samples = labelled_samples(np.random.default_rng(12), task, np.array(EPS), 3)
    first = len(probe.results)
    for i, (_, w) in enumerate(samples):   # no waiting: the node drains several per wake-up
        probe.pub.publish(wrench_msg([w[0], w[1], 0.0], [0.0, 0.0, w[2]], 'block', sec=i))
    assert probe.spin_until(lambda: len(probe.results) - first >= len(samples), 10)
    assert sizes, 'the burst never took the batch path'
    results = probe.results[first:]
    assert [r.header.stamp.sec for r in results] == list(range(len(samples)))
    for (_, w), result in zip(samples, results):
        assert list(result.compatible) == task.classify(w, EPS)
        assert list(result.minimal) == task.minimal(task.classify(w, EPS))


A_WRENCH = ([0.0, 3.0, 0.0], [0.0, 0.0, 0.12])     # v2 on the floor
B_WRENCH = ([0.0, 3.0, 0.0], [0.0, 0.0, -0.12])    # v1 on the floor


def test_on_change_publishes_changes_and_closes_runs(ros):
    node, probe = start(ros, **{'output.mode': 'on_change', 'output.max_period': 60.0, 'tracking.enabled': False})
    sets = 'AAABBA'
    msgs = [wrench_msg(*(A_WRENCH if s == 'A' else B_WRENCH), 'block', sec=k) for k, s in enumerate(sets)]
    results = send(node, probe, msgs)
    assert [(r.header.stamp.sec, r.samples) for r in results] == [(0, 1), (2, 2), (3, 1), (4, 1), (5, 1)]
    assert sum(r.samples for r in results) == len(sets)
    assert 'v2_on_floor' in results[0].minimal and 'v1_on_floor' in results[2].minimal


def test_on_change_flushes_a_run_after_max_period_without_input(ros):
    node, probe = start(ros, **{'output.mode': 'on_change', 'output.max_period': 0.2, 'tracking.enabled': False})
    results = send(node, probe, [wrench_msg(*A_WRENCH, 'block', sec=k) for k in range(3)])
    assert [(r.header.stamp.sec, r.samples) for r in results] == [(0, 1)]
    assert probe.spin_until(lambda: len(probe.results) >= 2, 3.0)
    flushed = probe.results[-1]
    assert (flushed.header.stamp.sec, flushed.samples) == (2, 2)


def test_a_parameter_change_applies_between_samples(ros):
    node, probe = start(ros)
    before = send(node, probe, [wrench_msg(*PUSH, 'block', sec=1)])
    assert node.set_parameters_atomically([Parameter(f'epsilon.{a}', value=10.0) for a in ('fx', 'fy', 'tau')]
                                          ).successful
    after = send(node, probe, [wrench_msg(*PUSH, 'block', sec=2)])
    assert before[0].uninformative is False and after[0].uninformative is True


def test_a_parameter_set_keeps_the_caches_of_the_same_task_and_a_new_task_file_does_not(ros, tmp_path):
    node, probe = start(ros)
    first = send(node, probe, [wrench_msg(*PUSH, 'block', sec=1)])[0]
    old = node._snapshot
    assert node.set_parameters([Parameter('epsilon.tau', value=0.021)])[0].successful
    new = node._snapshot
    assert new is not old and new.estimator.task is old.estimator.task
    assert set(old.encoder._middles) <= set(new.encoder._middles)   # the PUSH's set, among others
    assert set(old.estimator._minimal_of) <= set(new.estimator._minimal_of)
    again = send(node, probe, [wrench_msg(*PUSH, 'block', sec=2)])[0]
    assert (list(again.compatible), list(again.minimal)) == (list(first.compatible), list(first.minimal))
    marker = (0, b'marker', False)   # an entry only the old caches hold: it must not be carried over
    new.encoder._middles[marker] = b''
    new.estimator._minimal_of[b'marker'] = np.zeros(0, dtype=bool)
    copy = tmp_path / 'same_names.yaml'   # the same task and names, loaded afresh: nothing is carried over
    copy.write_text(Path(TASK).read_text())
    assert node.set_parameters([Parameter('task_file', value=str(copy))])[0].successful
    reloaded = node._snapshot
    assert reloaded.estimator.task is not new.estimator.task
    fresh = _Snapshot.of(node.config)   # what a snapshot built without a previous one holds: its spread's sets
    assert set(reloaded.encoder._middles) == set(fresh.encoder._middles)
    assert set(reloaded.estimator._minimal_of) == set(fresh.estimator._minimal_of)
    assert marker not in reloaded.encoder._middles and b'marker' not in reloaded.estimator._minimal_of


def test_a_wrench_that_overflows_in_the_task_frame_is_non_finite_on_both_paths(ros):
    """A sensor 1.4 km off with a force of 1e306: the torque about O overflows.  Counted as non-finite, not
    published with NaN and counted empty; the classify service says so too."""
    node, probe = start(ros, sensor_pose=[1000.0, 1000.0, 0.3])
    before = node.stats.non_finite
    results = send(node, probe, [wrench_msg([1e306, 1e306, 0.0], [0.0, 0.0, 0.0], 'block', sec=3)])
    assert results == [] and node.stats.non_finite == before + 1 and node.stats.empty == 0
    client = probe.node.create_client(Classify, '/contact_state_estimator/classify')
    answer = probe.call(client, Classify.Request(wrench=wrench_msg([1e306, 1e306, 0.0], [0.0, 0.0, 0.0], 'block')))
    assert 'NaN or inf' in answer.error
