"""Random sequences of parameter sets over every declared parameter, in and out of range, while the node
streams: after each set, the effective configuration equals the parameters, or the set was refused and the
old value stays.  Also every parameter at both ends of its range, and a set whose build fails."""

from __future__ import annotations

import math
import threading
import time

from fuzzing import fuzz_settings
from hypothesis import given
from hypothesis import strategies as st
import pytest
from rclpy.parameter import Parameter
from ros_helpers import start, wrench_msg

from contact_state_estimator.estimation.parameters import PARAMETERS, ParameterSpec

#: What a set may not change at runtime (read-only) or what the fuzz leaves alone (a file path that exists).
SKIPPED = {'task_file', 'realtime.cpu_wakeup_latency_us'}
SETTABLE = [p for p in PARAMETERS if not p.read_only and p.name not in SKIPPED]


def _values(spec: ParameterSpec) -> st.SearchStrategy:
    """Values in range, at its ends, just out of it, of the wrong type."""
    wrong = st.sampled_from(['x', True, [1.0], None]) if spec.kind != 'string' else st.sampled_from([1, 2.5])
    if spec.choices:
        return st.one_of(st.sampled_from(list(spec.choices)), wrong)
    if spec.kind == 'bool':
        return st.one_of(st.booleans(), wrong)
    if spec.kind == 'string':
        return st.one_of(st.text(max_size=12), st.just('a' * 70_000), wrong)
    low = spec.minimum if spec.minimum is not None else -1e3
    high = spec.maximum if spec.maximum is not None else 1e3
    numbers = st.one_of(st.floats(low, high), st.sampled_from([low, high, math.nextafter(low, -math.inf),
                                                              math.nextafter(high, math.inf), math.inf, math.nan]))
    if spec.kind == 'integer':
        numbers = st.integers(int(low) - 2, int(min(high, 1e7)) + 2)
    if spec.kind == 'double_array':
        return st.one_of(st.lists(st.floats(low, high), min_size=spec.length or 0, max_size=spec.length or 0),
                         st.lists(st.floats(allow_nan=True), max_size=4), wrong)
    return st.one_of(numbers, wrong)


def effective(node, name: str):
    """The value the running configuration uses (not the parameter's)."""
    return node.config.values[name]


def same(a, b) -> bool:
    if isinstance(a, (list, tuple)) or hasattr(a, 'tolist'):
        return list(a) == list(b)
    return a == b


class Stream:
    """Wrenches from the probe, in the background, while parameters change."""

    def __init__(self, probe) -> None:
        self.probe, self.stop, self.sent = probe, threading.Event(), 0
        self.thread = threading.Thread(target=self.run, daemon=True)

    def run(self) -> None:
        while not self.stop.is_set():
            self.probe.pub.publish(wrench_msg([0.0, 3.0, 0.0], [0.0, 0.0, 0.12], 'block', sec=self.sent // 1000,
                                              nanosec=(self.sent % 1000) * 1_000_000))
            self.sent += 1
            time.sleep(0.002)


@pytest.fixture
def streaming(ros):
    node, probe = start(ros)
    stream = Stream(probe)
    stream.thread.start()
    yield node, probe
    stream.stop.set()
    stream.thread.join()


def test_random_parameter_sets_while_streaming(streaming, capsys):
    node, _ = streaming
    counts = {'accepted': 0, 'refused': 0}

    @fuzz_settings(150)
    @given(st.lists(st.sampled_from(SETTABLE).flatmap(lambda spec: st.tuples(st.just(spec.name), _values(spec))),
                    min_size=1, max_size=3))
    def check(sets):
        for name, value in sets:
            before = node.get_parameter(name).value
            effective_before = effective(node, name)
            try:
                result = node.set_parameters([Parameter(name, value=value)])[0]
            except Exception:   # noqa: BLE001 - rclpy refuses a value it cannot even type (None): a refusal
                result = None
            if result is not None and result.successful:
                counts['accepted'] += 1
                assert same(effective(node, name), node.get_parameter(name).value), (name, value)
                assert same(node.get_parameter(name).value, value) or isinstance(value, int), (name, value)
            else:
                counts['refused'] += 1
                assert same(node.get_parameter(name).value, before), (name, value)
                assert same(effective(node, name), effective_before), (name, value)
            # the snapshot in use is the one the configuration says (nothing half-applied)
            assert node._snapshot.estimator.config is node.config
    check()
    with capsys.disabled():
        print(f'\nparameter sets while streaming: {counts["accepted"] + counts["refused"]} sets '
              f'({counts["accepted"]} accepted, {counts["refused"]} refused); every accepted one in effect')
    assert counts['accepted'] and counts['refused']


@pytest.mark.parametrize('spec', [p for p in SETTABLE if p.kind in ('double', 'integer', 'double_array')],
                         ids=lambda p: p.name)
def test_every_parameter_at_both_ends_of_its_range_takes_effect(ros, spec):
    node, _ = start(ros)
    for end in (spec.minimum, spec.maximum):
        if end is None:
            continue
        value = end if not spec.minimum_exclusive or end != spec.minimum else math.nextafter(end, math.inf)
        if spec.kind == 'integer':
            value = int(value)
        if spec.kind == 'double_array':
            value = [float(value)] * (spec.length or 3)
        result = node.set_parameters([Parameter(spec.name, value=value)])[0]
        assert result.successful, (spec.name, value, result.reason)
        assert same(effective(node, spec.name), value)
        assert node._snapshot.estimator.config is node.config


def test_a_set_whose_build_fails_is_refused_and_nothing_changes(ros):
    node, probe = start(ros)
    eps = effective(node, 'epsilon.fx')
    result = node.set_parameters([Parameter('frame_id', value='f' * 70_000)])[0]
    assert not result.successful and 'at most 65535 bytes' in result.reason
    assert node.get_parameter('frame_id').value == '' and effective(node, 'frame_id') == ''
    # a later set still takes effect (the node is not wedged), and so does a tare's bias
    assert node.set_parameters([Parameter('epsilon.fx', value=0.5)])[0].successful
    assert effective(node, 'epsilon.fx') == 0.5 != eps and node._snapshot.estimator.config.eps[0] == 0.5
    bad = node.set_parameters([Parameter('task_file', value='/nonexistent/task.yaml')])[0]
    assert not bad.successful and node.config.task.name == 'block_in_corner'


@pytest.mark.parametrize('switch_task', [False, True], ids=['epsilon sets', 'task switches'])
def test_on_change_samples_add_up_across_sets_and_task_switches(ros, switch_task):
    """A constant wrench in on_change (one run), with sets in between: every input is in some result's count."""
    from ros_helpers import TASK, send
    explicit = TASK.replace('block_in_corner.yaml', 'block_in_corner_explicit.yaml')
    node, probe = start(ros, **{'output.mode': 'on_change', 'output.max_period': 0.5})
    inputs = 0
    for k in range(6):
        send(node, probe, [wrench_msg([0.0, 3.0, 0.0], [0.0, 0.0, 0.12], 'block', sec=100 + k, nanosec=j * 1000)
                           for j in range(40)])
        inputs += 40
        change = (Parameter('task_file', value=explicit if k % 2 == 0 else TASK) if switch_task else
                  Parameter('epsilon.tau', value=(0.0007, 0.0009)[k % 2]))
        assert node.set_parameters([change])[0].successful
    assert probe.spin_until(lambda: sum(r.samples for r in probe.results) >= inputs, 5.0)
    assert sum(r.samples for r in probe.results) == inputs
