"""Hand-written CDR against rclpy's own serialiser: valid, random and malformed messages."""

from __future__ import annotations

import math
import struct

from fuzzing import fuzz_settings
from hypothesis import given
from hypothesis import strategies as st
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from ros_helpers import with_unset_padding, wrench_msg

from contact_state_estimator.io.cdr import CdrError, SituationsEncoder, decode_wrench, decode_wrenches
from contact_state_msgs.msg import ContactSituations

FRAMES = ['', 'a', 'ab', 'abc', 'abcd', 'sensor_link', 'blöck', '帧', 'x' * 300]


@pytest.mark.parametrize('frame', FRAMES)
def test_decode_equals_rclpy(frame):
    rng = np.random.default_rng(len(frame))
    for _ in range(20):
        force, torque = rng.normal(0, 100, 3), rng.normal(0, 1, 3)
        sec, nanosec = int(rng.integers(-2**31, 2**31)), int(rng.integers(0, 2**32))
        data = serialize_message(wrench_msg(force, torque, frame, sec, nanosec))
        got = decode_wrench(data)
        assert got[:3] == (sec, nanosec, frame)
        assert got[3] == tuple(force.tolist()) + tuple(torque.tolist())


def test_special_floats_are_decoded_as_they_are():
    data = serialize_message(wrench_msg([math.nan, math.inf, -math.inf], [-0.0, 1e308, 5e-324]))
    values = decode_wrench(data)[3]
    assert math.isnan(values[0]) and values[1:3] == (math.inf, -math.inf) and values[3:] == (-0.0, 1e308, 5e-324)


@pytest.mark.parametrize('frame', FRAMES)
def test_padding_bytes_are_not_read(frame):
    data = serialize_message(wrench_msg([1.5, -2.0, 0.0], [0.0, 0.0, 0.25], frame, 3, 4))
    padded = with_unset_padding(data)
    assert len(padded) == len(data)
    assert decode_wrench(padded) == decode_wrench(data) == (3, 4, frame, (1.5, -2.0, 0.0, 0.0, 0.0, 0.25))
    assert (padded == data) == (len(frame.encode()) % 8 == 3)   # (no padding when the NUL ends 8-aligned)


def _valid(frame='frame'):
    return serialize_message(wrench_msg([1, 2, 3], [4, 5, 6], frame, 7, 8))


MALFORMED = [
    (b'', 'too short'),
    (b'\x00\x01\x00', 'too short'),
    (b'\x00\x02\x00\x00' + _valid()[4:], 'unknown CDR encapsulation'),
    (_valid()[:10], 'too short for a Header'),
    (_valid()[:-1], 'too short for the wrench'),
    (_valid()[:20], 'runs past the end'),
    (_valid()[:12] + struct.pack('<I', 0) + _valid()[16:], 'length 0 is not valid'),
    (_valid()[:12] + struct.pack('<I', 10**9) + _valid()[16:], 'is not valid'),
    (_valid()[:12] + struct.pack('<I', 5000) + _valid()[16:], 'runs past the end'),
    (_valid('abc')[:16] + b'ab\xff\x00' + _valid('abc')[20:], 'not UTF-8'),
    (_valid('abc')[:16] + b'abcd' + _valid('abc')[20:], 'not NUL-terminated'),
]


# Named by position and reason, not by the bytes: rmw leaves CDR's padding unset, so the bytes (and ids made from
# them) differ between processes, and pytest-xdist's workers must collect the same ids.
@pytest.mark.parametrize(('data', 'reason'), MALFORMED, ids=[f'{k}-{r}' for k, (_, r) in enumerate(MALFORMED)])
def test_malformed_messages_are_cdr_errors(data, reason):
    with pytest.raises(CdrError, match=reason):
        decode_wrench(data)


def test_a_batch_keeps_the_good_and_lists_the_bad():
    good = [_valid('a'), _valid('b')]
    decoded = decode_wrenches([good[0], b'\x00\x01', good[1], 'not bytes'])   # type: ignore[list-item]
    assert decoded.frames == ['a', 'b'] and [i for i, _ in decoded.bad] == [1, 3]
    assert decoded.force.shape == (2, 3)


@fuzz_settings(3000)
@given(st.binary(max_size=200))
def test_fuzz_random_bytes_end_in_a_result_or_a_cdr_error(data):
    try:
        sec, nanosec, frame, values = decode_wrench(data)
    except CdrError:
        return
    assert isinstance(frame, str) and len(values) == 6


@fuzz_settings(2000)
@given(st.data())
def test_fuzz_mutated_messages(data):
    raw = bytearray(_valid(data.draw(st.sampled_from(FRAMES))))
    for _ in range(data.draw(st.integers(1, 4))):
        raw[data.draw(st.integers(0, len(raw) - 1))] = data.draw(st.integers(0, 255))
    cut = data.draw(st.integers(0, len(raw)))
    try:
        decode_wrench(bytes(raw[:cut]))
    except CdrError:
        pass


@pytest.mark.parametrize('frame', FRAMES)
def test_encoded_results_deserialise_to_the_same_message(frame):
    names = ['free', 'a', 'bb', 'ccc', 'dddd', 'ü', 'longer_situation_name']
    encoder = SituationsEncoder('task', names)
    rng = np.random.default_rng(len(frame))
    for _ in range(40):
        compatible = sorted(rng.choice(len(names), int(rng.integers(0, len(names) + 1)), replace=False).tolist())
        minimal = compatible[:int(rng.integers(0, len(compatible) + 1))]
        wrench = rng.normal(0, 5, 3).tolist()
        sec, nanosec, samples = int(rng.integers(-2**31, 2**31)), int(rng.integers(0, 2**32)), int(rng.integers(1, 2**32))
        data = encoder.encode(sec, nanosec, frame, compatible, minimal, bool(len(compatible) % 2), wrench, samples)
        expected = ContactSituations(task='task', compatible=[names[i] for i in compatible],
                                     minimal=[names[i] for i in minimal], uninformative=bool(len(compatible) % 2),
                                     samples=samples)
        expected.header.frame_id, expected.header.stamp.sec, expected.header.stamp.nanosec = frame, sec, nanosec
        expected.wrench = wrench
        assert len(data) == len(serialize_message(expected))   # same layout (padding bytes are unspecified)
        assert deserialize_message(data, ContactSituations) == expected


def test_encoding_from_flags_equals_encoding_from_indices_and_the_cache_is_bounded():
    names = [f's{i}' for i in range(12)]
    encoder = SituationsEncoder('t', names)
    rng = np.random.default_rng(5)
    for k in range(300):
        compatible = rng.random(12) < 0.4
        minimal = compatible & (np.cumsum(compatible) <= 2)   # a function of compatible, as the cache needs
        frame = FRAME_LENGTHS[k % len(FRAME_LENGTHS)] if k < 290 else 'x' * (1000 + k)   # long: not cached
        wrench = rng.normal(0, 1, 3).tolist()
        for _ in range(2):   # the second call hits the cache
            got = encoder.encode_flags(k, 2 * k, frame, compatible, minimal, bool(k % 2), wrench)
            want = encoder.encode_prefix(k, 2 * k, frame, np.flatnonzero(compatible).tolist(),
                                         np.flatnonzero(minimal).tolist(), bool(k % 2), wrench)
            assert deserialize_message(got + struct.pack('<I', 1), ContactSituations) == \
                deserialize_message(want + struct.pack('<I', 1), ContactSituations)
    assert encoder._cached_bytes <= SituationsEncoder.CACHE_BYTES
    assert all(len(f) <= 256 for f in encoder._frames) and len(encoder._frames) <= 16
    # a set's middle serves every frame_id: one per set and frame_id end (modulo 8: two kinds)
    assert {position for position, _, _ in encoder._middles} == {0, 4}


#: frame_ids of every length modulo 8 (each padding before and after the sets)
FRAME_LENGTHS = ['', 'a', 'ab', 'abc', 'abcd', 'abcde', 'sensor', 'ü_sens']


def test_prepared_encoders_give_the_same_bytes_for_any_frame_and_encode_nothing_more():
    from contact_state_estimator.io.cdr import EstimateEncoder
    from contact_state_msgs.msg import ContactEstimate
    names = [f's{i}' for i in range(9)]
    rng = np.random.default_rng(9)
    sets = []
    for _ in range(25):
        compatible = rng.random(9) < 0.5
        sets.append((compatible, compatible & (np.cumsum(compatible) <= 2), bool(rng.random() < 0.3)))
    prepared, estimates = SituationsEncoder('t', names), EstimateEncoder('t', names)
    prepared.prepare(sets)
    estimates.prepare(compatible for compatible, _, _ in sets)
    cached = (dict(prepared._middles), dict(estimates._heads), dict(estimates._fused))
    assert len(cached[0]) == 2 * len({(c.tobytes(), u) for c, _, u in sets}) and len(cached[1]) == 2 * (len(names) + 1)
    posterior = np.full(9, 1 / 9)
    for k, frame in enumerate(FRAME_LENGTHS * 3):
        compatible, minimal, uninformative = sets[k % len(sets)]
        fresh, fresh_estimates = SituationsEncoder('t', names), EstimateEncoder('t', names)
        got = prepared.encode_flags(k, 3, frame, compatible, minimal, uninformative, (1.0, -2.0, 0.5))
        want = fresh.encode_prefix(k, 3, frame, np.flatnonzero(compatible).tolist(), np.flatnonzero(minimal).tolist(),
                                   uninformative, (1.0, -2.0, 0.5))
        assert deserialize_message(got + struct.pack('<I', 1), ContactSituations) == \
            deserialize_message(want + struct.pack('<I', 1), ContactSituations)
        assert len(got) == len(want)
        estimate = k % len(names)
        got = estimates.encode_prefix(k, 3, frame, estimate, 0.25, posterior, 1.5, compatible, False, '')
        want = fresh_estimates.encode_prefix(k, 3, frame, estimate, 0.25, posterior, 1.5,
                                             np.flatnonzero(compatible).tolist(), False, '')
        assert deserialize_message(EstimateEncoder.finish(got, 2), ContactEstimate) == \
            deserialize_message(EstimateEncoder.finish(want, 2), ContactEstimate)
    assert (prepared._middles, estimates._heads, estimates._fused) == cached   # every one was a hit


@pytest.mark.parametrize('frame', FRAMES)
def test_encode_wrench_equals_rclpy(frame):
    values = (1.5, -2.0, 3.25, 0.125, -0.5, 7.0)
    data = serialize_message(wrench_msg(values[:3], values[3:], frame, -3, 9))
    from contact_state_estimator.io.cdr import encode_wrench
    mine = encode_wrench(-3, 9, frame, values)
    assert len(mine) == len(data) and decode_wrench(mine) == decode_wrench(data)
    assert deserialize_message(mine, type(wrench_msg([0, 0, 0], [0, 0, 0]))) == \
        wrench_msg(values[:3], values[3:], frame, -3, 9)


@pytest.mark.parametrize('frame', FRAMES)
def test_encoded_estimates_deserialise_to_the_same_message(frame):
    from contact_state_estimator.io.cdr import EstimateEncoder
    from contact_state_msgs.msg import ContactEstimate
    names = ['free', 'a', 'bb', 'ccc', 'dddd', 'ü', 'longer_situation_name']
    encoder = EstimateEncoder('task', names)
    rng = np.random.default_rng(len(frame) + 1)
    for k in range(40):
        estimate = int(rng.integers(len(names)))
        posterior = rng.dirichlet(np.ones(len(names))).tolist()
        fused = sorted(rng.choice(len(names), int(rng.integers(0, len(names) + 1)), replace=False).tolist())
        note = ['', 'no pose received: configuration not used', 'é' * (k % 5)][k % 3]
        sec, nanosec, samples = int(rng.integers(-2**31, 2**31)), int(rng.integers(0, 2**32)), int(rng.integers(1, 2**32))
        time_in = float(rng.uniform(0, 100))
        data = EstimateEncoder.finish(encoder.encode_prefix(sec, nanosec, frame, estimate, posterior[estimate],
                                                            posterior, time_in, fused, bool(k % 2), note), samples)
        expected = ContactEstimate(task='task', estimate=names[estimate], probability=posterior[estimate],
                                   posterior=posterior, time_in_estimate=time_in,
                                   fused=[names[i] for i in fused], configuration_used=bool(k % 2), note=note,
                                   samples=samples)
        expected.header.frame_id, expected.header.stamp.sec, expected.header.stamp.nanosec = frame, sec, nanosec
        assert len(data) == len(serialize_message(expected))   # same layout (padding bytes are unspecified)
        got = deserialize_message(data, ContactEstimate)
        assert got == expected
        mask = np.zeros(len(names), dtype=bool)
        mask[fused] = True
        for _ in range(2):   # the node's form (a mask and an array; cached the second time): the same bytes
            again = encoder.encode_prefix(sec, nanosec, frame, estimate, posterior[estimate], np.array(posterior),
                                          time_in, mask, bool(k % 2), note)
            assert EstimateEncoder.finish(again, samples) == data


def test_a_warmed_encoder_starts_from_a_copy_of_the_caches_of_one_with_the_same_names():
    from contact_state_estimator.io.cdr import EstimateEncoder
    names = [f's{i}' for i in range(6)]
    old, old_estimates = SituationsEncoder('t', names), EstimateEncoder('t', names)
    rng = np.random.default_rng(11)
    rows = [rng.random(6) < 0.5 for _ in range(20)]
    for k, compatible in enumerate(rows):
        old.encode_flags(k, 0, 'ab', compatible, compatible, bool(k % 2), (1.0, 2.0, 3.0))
        old_estimates.encode_prefix(k, 0, 'ab', k % 6, 0.5, np.full(6, 1 / 6), 0.1, compatible, False, '')
    new, new_estimates = SituationsEncoder('t', names), EstimateEncoder('t', names)
    new.warm_from(old)
    new_estimates.warm_from(old_estimates)
    assert new._middles == old._middles and new._middles is not old._middles
    assert new._cached_bytes == old._cached_bytes   # recounted from the copy
    assert new_estimates._heads == old_estimates._heads and new_estimates._fused == old_estimates._fused
    for k, compatible in enumerate(rows):   # the same bytes as encoded afresh
        fresh = SituationsEncoder('t', names)
        assert new.encode_flags(k, 7, 'ab', compatible, compatible, bool(k % 2), (4.0, 5.0, 6.0)) == \
            fresh.encode_flags(k, 7, 'ab', compatible, compatible, bool(k % 2), (4.0, 5.0, 6.0))
    unseen = np.ones(6, dtype=bool)
    assert all(key[1] != unseen.tobytes() for key in old._middles)
    new.encode_flags(0, 0, 'cd', unseen, unseen, False, (0.0, 0.0, 0.0))
    key = (0, unseen.tobytes(), False)   # ('cd' ends 0 modulo 8)
    assert key in new._middles and key not in old._middles   # the copy is the new one's own
    for other in (SituationsEncoder('other task', names), SituationsEncoder('t', names[:5] + ['x'])):
        other.warm_from(old)   # another task or other names: nothing is taken
        assert other._middles == {} and other._cached_bytes == 0
    other_estimates = EstimateEncoder('t', names[::-1])
    other_estimates.warm_from(old_estimates)
    assert other_estimates._heads == {} and other_estimates._fused == {}
