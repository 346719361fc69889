"""The compiled message path: the node's Python path's bytes and tracker state, byte for byte, or a fallback.

Each message goes both ways.  The Python way is what the node does for a
wake-up of one message in every_sample: ``decode_wrench``,
``Estimator.sample``, ``SituationsEncoder.encode_flags``,
``Fusion.update_one`` and ``EstimateEncoder.encode_prefix``.  The compiled way
is ``classify_message`` and ``track_message`` on a ``MessageModel``.  Where
the compiled way hands a message back (FALLBACK), the Python way must have a
reason to treat it apart (a status, a pose note with an age, a frame that is
not ASCII, values whose sum overflows); an empty set is the compiled way's too, and the test then steps the compiled side's
tracker the Python way, as the node does.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from random_tasks import random_task, random_wrenches
from ros_helpers import with_unset_padding

from contact_state_estimator import compiled, load_task
from contact_state_estimator.compiled import message_path as mp
from contact_state_estimator.estimation.estimator import OK, Estimator, build_config
from contact_state_estimator.estimation.fusion import Fusion, FusionSettings
from contact_state_estimator.estimation.output import OutputPolicy
from contact_state_estimator.estimation.parameters import EVERY_SAMPLE, ON_CHANGE
from contact_state_estimator.estimation.tracking import TrackingSettings, probability_of
from contact_state_estimator.io.cdr import (
    EstimateEncoder,
    SituationsEncoder,
    decode_wrench,
    encode_wrench,
    with_samples,
)
from contact_state_estimator.ros.message_model import MessageModel
from contact_state_estimator.tasks.configuration import PlanarPose

ROOT = Path(__file__).resolve().parents[2]
GEOMETRIC = ROOT / 'config' / 'tasks' / 'block_in_corner.yaml'

# One worker runs the module: its compiled functions are loaded once (a few seconds).
pytestmark = [pytest.mark.xdist_group('message_path'),
              pytest.mark.skipif(compiled.loops() is None, reason=f'the loops are not compiled: {compiled.status()}')]


@pytest.fixture(scope='module')
def functions():
    """(classify_message, track_message), compiled (numba is there: the module is skipped otherwise)."""
    import numba
    loops = compiled.inner_loops
    jit = numba.njit
    return mp.compile_with(jit, {'separating_axis_flags': jit(loops.separating_axis_flags),
                                 'tracker_step': jit(loops.tracker_step)})


def _run(functions, task, values, settings, messages, poses=(), resets=(), listening=(True, True), orientations=()):
    """Feed both ways ``messages`` (serialized); compare every output and the trackers' state."""
    classify, track = functions
    config = build_config({'task_file': 'x', **values}, loader=lambda _: task)
    est_a, fusion_a = Estimator(config), Fusion(task, settings)
    est_b, fusion_b = Estimator(config), Fusion(task, settings)
    names = list(est_a.names)
    situations, estimates = SituationsEncoder(task.name, names), EstimateEncoder(task.name, names)
    model = MessageModel.of(est_b, fusion_b, OutputPolicy(EVERY_SAMPLE, 0.1))
    assert model is not None
    poses, orientations = dict(poses), dict(orientations)
    handled = fell_back = empty = 0
    for k, data in enumerate(messages):
        if k in orientations:   # as the pose thread does: the payload first, then the pose's flags
            for estimator in (est_a, est_b):
                estimator.set_orientation(orientations[k])
        if k in poses:
            for fusion in (fusion_a, fusion_b):
                fusion.set_pose(*poses[k])
        if k in resets:
            fusion_a.request_reset()
            fusion_b.request_reset()
        model.load(*listening)
        n = len(data)
        model.data[:n] = np.frombuffer(data, dtype=np.uint8)
        (cfg_f, cfg_i, frame, augmented, piece_start, piece_axes, target_start, target_pieces, subsets_t, pose,
         pose_f, pose_i, task_chunk, name_chunks, starts, notes, note_starts, scratch, scratch_bytes, compatible,
         fused, result, estimate, out_i, belief, move, explain, proper, rate, prior, state_f, state_i,
         *_) = model.arguments()
        code = classify(model.data, n, cfg_f, cfg_i, frame, augmented, piece_start, piece_axes, target_start,
                        target_pieces, subsets_t, pose, pose_f, pose_i, task_chunk, name_chunks, starts, scratch,
                        scratch_bytes, compatible, fused, result, out_i)
        # the Python way
        try:
            sec, nanosec, frame_id, six = decode_wrench(data)
        except ValueError:
            assert code == mp.FALLBACK, k
            fell_back += 1
            continue
        stamp = sec + nanosec * 1e-9
        s = est_a.sample(six, frame_id)
        if s.status != OK or s.compatible is None:
            assert code == mp.FALLBACK, k
            fell_back += 1
            continue
        tracked = fusion_a.update_one(s.compatible, stamp) if fusion_a.tracker is not None else None
        if code == mp.FALLBACK:   # then only for a sum that overflows (the stamped values are finite)
            assert not math.isfinite(sum(six)), k
            if fusion_b.tracker is not None:
                fusion_b.update_one(s.compatible, stamp)
            fell_back += 1
            continue
        handled += 1
        empty += not s.compatible.any()
        assert np.array_equal(compatible, s.compatible) and out_i[mp.EMPTY] == (not s.compatible.any()), k
        expected = situations.encode_flags(sec, nanosec, frame_id, s.compatible, s.minimal, s.uninformative,
                                           s.wrench) + with_samples(1)
        if listening[0]:
            assert bytes(result[:out_i[mp.RESULT_LENGTH]]) == expected, k
        else:
            assert out_i[mp.RESULT_LENGTH] == 0
        if fusion_a.tracker is None:
            continue
        track(model.data, cfg_f, cfg_i, fused, belief, move, explain, proper, rate, prior, state_f, state_i, task_chunk,
              name_chunks, starts, notes, note_starts, scratch, scratch_bytes, estimate, out_i)
        model.store()
        fused_a, used, note, estimated, time_in = tracked
        tracker_a, tracker_b = fusion_a.tracker, fusion_b.tracker
        assert np.array_equal(tracker_a.belief, tracker_b.belief), k   # bit for bit
        assert (tracker_a.estimate, tracker_a.changed_at, tracker_a.last_stamp, tracker_a.outside) == \
               (tracker_b.estimate, tracker_b.changed_at, tracker_b.last_stamp, tracker_b.outside), k
        assert np.array_equal(fused, fused_a), k
        prefix = estimates.encode_prefix(sec, nanosec, frame_id, estimated, probability_of(estimated, tracker_a.belief),
                                         tracker_a.belief, time_in, fused_a, used, note)
        if listening[1]:
            assert bytes(estimate[:out_i[mp.ESTIMATE_LENGTH]]) == EstimateEncoder.finish(prefix, 1), k
        else:
            assert out_i[mp.ESTIMATE_LENGTH] == 0
    return handled, fell_back, empty


def _messages(rng, task, eps, count, frame='block'):
    rows = random_wrenches(rng, task, eps, count)
    stamps = 10.0 + np.cumsum(rng.uniform(0.0, 2e-3, count))
    out = []
    for k, row in enumerate(rows):
        six = [0.0] * 6
        six[0], six[1], six[5] = (float(v) for v in row)
        sec = int(stamps[k])
        out.append(encode_wrench(sec, int((stamps[k] - sec) * 1e9), frame, six))
    return out


EPS = np.array([0.0625, 0.0625, 0.001])   #: the parameters' default epsilon


def test_random_tasks_with_the_awkward_samples(functions):
    rng = np.random.default_rng(12)
    eps = np.array([0.1, 0.1, 0.05])
    values = {'epsilon.fx': 0.1, 'epsilon.fy': 0.1, 'epsilon.tau': 0.05, 'frame_id': 'block'}
    totals = [0, 0, 0]
    for trial in range(8):
        task = random_task(rng, n_contacts=3 + trial % 2, opposed=trial % 2 == 0)
        messages = _messages(rng, task, eps, 120)
        messages += [encode_wrench(20, 0, 'block', [0.0] * 6),                              # everything
                     encode_wrench(20, 1, 'block', [0.1, -0.1, 0.0, 0.0, 0.0, 0.05]),       # corner on zero
                     encode_wrench(20, 2, 'block', [0.0, 3.0, 0.0, 0.0, 0.0, 0.0]),         # zero torque
                     encode_wrench(20, 3, 'block', [math.nan, 0.0, 0.0, 0.0, 0.0, 0.0]),     # not finite
                     encode_wrench(20, 4, 'block', [0.0, 0.0, math.inf, 0.0, 0.0, 0.0]),     # off the plane
                     encode_wrench(20, 5, 'block', [1e308, 1e308, 0.0, 0.0, 0.0, 0.0]),      # sum overflows
                     encode_wrench(20, 6, 'tool', [0.0, 3.0, 0.0, 0.0, 0.0, 0.1]),           # another frame
                     encode_wrench(20, 7, 'blocks', [0.0, 3.0, 0.0, 0.0, 0.0, 0.1]),         # a longer one
                     encode_wrench(-3, 8, 'block', [0.0, 3.0, 0.0, 0.0, 0.0, 0.1]),          # before 1970
                     encode_wrench(20, 9, 'block', [0.0, 3.0, 0.0, 0.0, 0.0, 0.1])[:40],     # truncated
                     b'\x00\x00\x00\x00' + encode_wrench(20, 9, 'block', [0.0] * 6)[4:],     # big-endian
                     encode_wrench(20, 10, 'block', [0.0, 3.0, 0.0, 0.0, 0.0, 0.1])]
        messages += [encode_wrench(21, k, 'block', [30.0 * math.cos(k), 30.0 * math.sin(k), 0.0, 0.0, 0.0,
                                                    5.0 * math.cos(3 * k)]) for k in range(12)]   # far: some empty
        handled, fell_back, empty = _run(functions, task, values, FusionSettings(), messages, resets={30, 31, 77})
        totals = [t + v for t, v in zip(totals, (handled, fell_back, empty))]
    assert totals[0] > 500 and totals[1] >= 8 * 6 and totals[2] > 0


@pytest.mark.parametrize('frame', ['', 'b', 'ab', 'abc', 'abcd', 'a_longer_frame_id', 'sensör', 'блок', '力覚センサ',
                                   'grip😀'])
def test_every_frame_length_and_no_frame_check(functions, frame):
    """The frame_id's length moves every later field's padding; '' in the parameters accepts any frame.
    Any valid UTF-8 is served (two, three and four bytes a character)."""
    task = load_task(GEOMETRIC)
    rng = np.random.default_rng(len(frame))
    messages = _messages(rng, task, EPS, 60, frame)
    handled, fell_back, _ = _run(functions, task, {'frame_id': ''}, FusionSettings(), messages)
    assert handled > 30 and fell_back == 0
    handled, fell_back, _ = _run(functions, task, {'frame_id': frame}, FusionSettings(), messages)
    assert handled > 30 and fell_back == 0   # the configured frame, compared as UTF-8 bytes


@pytest.mark.parametrize('raw', [b'\xff', b'\xc0\x80', b'\xe0\x80\x80', b'\xed\xa0\x80', b'\xf4\x90\x80\x80',
                                 b'\xf8\x88\x80\x80\x80', b'ab\xc3', b'\xe2\x82', b'\x80', b'\xc3\x28'])
def test_invalid_utf8_frames_go_to_the_python_path(functions, raw):
    """Overlong forms, surrogates, beyond U+10FFFF, cut sequences, stray continuation bytes: as Python says."""
    with pytest.raises(UnicodeDecodeError):
        raw.decode('utf-8')
    task = load_task(GEOMETRIC)
    good = encode_wrench(1, 2, 'x' * len(raw), [0.0, 3.0, 0.0, 0.0, 0.0, 0.05])
    bad = good[:16] + raw + good[16 + len(raw):]
    assert _run(functions, task, {'frame_id': ''}, FusionSettings(), [good, bad])[:2] == (1, 1)


@pytest.mark.parametrize('frame', ['b', 'ab', 'abcd', 'a_longer_frame_id'])
def test_padding_bytes_set_by_the_writer_are_not_copied(functions, frame):
    """A serialiser may leave CDR's padding unset: the outputs are the same bytes as from a zero-padded input."""
    task = load_task(GEOMETRIC)
    rng = np.random.default_rng(7)
    messages = [with_unset_padding(data) for data in _messages(rng, task, EPS, 40, frame)]
    assert all(b'\xa5' in data for data in messages)
    handled, _, _ = _run(functions, task, {'frame_id': frame}, FusionSettings(), messages)
    assert handled > 20


def test_poses_fresh_and_old_with_a_sensor_and_a_bias(functions):
    task = load_task(GEOMETRIC)
    rng = np.random.default_rng(5)
    values = {'epsilon.fx': 0.2, 'epsilon.fy': 0.2, 'epsilon.tau': 0.004, 'reaction_sign': -1,
              'bias.force': [0.1, -0.2, 0.3], 'bias.torque': [0.0, 0.0, 0.01]}
    rows = random_wrenches(rng, task, np.array([0.2, 0.2, 0.004]), 150)
    # raw readings whose reaction, bias removed, is each row (the sign is -1)
    messages = [encode_wrench(1, k * 1_000_000, 'wrist', [0.1 - fx, -0.2 - fy, 0.3, 0.0, 0.0, 0.01 - tau])
                for k, (fx, fy, tau) in enumerate(rows.tolist())]
    poses = {20: (PlanarPose(0.0, 0.0, 0.0), 1.02),      # seated: it filters
             60: (PlanarPose(0.03, 0.03, 0.3), 1.06),    # far from everything: only free
             100: (PlanarPose(0.0, 0.0, 0.0), 0.5)}      # too old: not used, and the note says so
    handled, fell_back, _ = _run(functions, task, values, FusionSettings(pose_timeout=0.1), messages, poses,
                              resets={70})
    assert handled > 100 and fell_back == 0


@pytest.mark.parametrize('plane', ['xy', 'yz', 'zx'])
def test_a_turning_payload_is_removed_the_same_way(functions, plane):
    """Issue 40: the payload's reading (from the latest orientation) is subtracted before the bias by both
    paths, byte for byte, with a sensor yaw and sign -1; a stale pose's note says it was compensated anyway."""
    task = load_task(GEOMETRIC)
    rng = np.random.default_rng(11)
    values = {'epsilon.fx': 0.2, 'epsilon.fy': 0.2, 'epsilon.tau': 0.004, 'reaction_sign': -1, 'plane': plane,
              'sensor_pose': [0.01, -0.02, 0.4], 'bias.force': [0.1, -0.2, 0.3], 'bias.torque': [0.02, 0.0, 0.01],
              'payload.mass': 1.3, 'payload.centre_of_mass': [0.01, 0.02, 0.07], 'gravity': [0.0, -9.81, 0.0]}
    messages = [encode_wrench(1, k * 1_000_000, 'wrist', (rng.normal(size=6) * [3, 3, 3, 0.1, 0.1, 0.1]).tolist())
                for k in range(150)]
    orientations = {k: rng.normal(size=4).tolist() for k in range(0, 150, 7)}
    orientations[140] = [0.0, 0.0, 0.0, 0.0]   # unusable: the payload keeps the last orientation's
    poses = {20: (PlanarPose(0.0, 0.0, 0.0), 1.02), 100: (PlanarPose(0.0, 0.0, 0.0), 0.5)}
    settings = FusionSettings(pose_timeout=0.1, payload_from_pose=True)
    handled, fell_back, _ = _run(functions, task, values, settings, messages, poses, orientations=orientations)
    assert handled > 100 and fell_back == 0


def test_nobody_listening_and_no_tracker(functions):
    task = load_task(GEOMETRIC)
    rng = np.random.default_rng(3)
    messages = _messages(rng, task, EPS, 80)
    for listening in ((False, True), (True, False), (False, False)):
        assert _run(functions, task, {}, FusionSettings(), messages, listening=listening)[0] > 30
    assert _run(functions, task, {}, FusionSettings(tracking=None), messages)[0] > 30


def test_the_explicit_form_says_it_has_no_geometry(functions):
    task = load_task(ROOT / 'config' / 'tasks' / 'block_in_corner_explicit.yaml')
    rng = np.random.default_rng(8)
    messages = _messages(rng, task, EPS, 60)
    assert _run(functions, task, {}, FusionSettings(tracking=TrackingSettings()), messages)[0] > 20


def test_the_pure_python_functions_agree_too():
    """The same source run uncompiled (as the tests would where numba is missing), on a few messages."""
    task = load_task(GEOMETRIC)
    rng = np.random.default_rng(4)
    messages = _messages(rng, task, EPS, 12)
    assert _run((mp.classify_message, mp.track_message), task, {}, FusionSettings(), messages)[0] > 4


@pytest.mark.parametrize('tracking', [False, True])
def test_the_run_step_is_the_output_policy_step(tracking):
    """on_change's run on arrays (run_step) against OutputPolicy.step: random sets, estimates, times, periods."""
    rng = np.random.default_rng(21 + tracking)
    s = 5
    for max_period in (0.0, 0.002, 0.01, 60.0):
        policy = OutputPolicy(ON_CHANGE, max_period)
        run_f, run_i, key = np.array([max_period, -math.inf]), np.zeros(mp.RUN_I, dtype=np.int64), \
            np.zeros(2 * s, dtype=np.bool_)
        run_i[mp.ON_CHANGE] = 1
        sets = [rng.random(s) < 0.5 for _ in range(3)]
        now, emitted = 0.0, 0
        for _ in range(300):
            now += float(rng.choice([0.0, 0.0005, 0.001, 0.004]))
            compatible = sets[int(rng.integers(3))]
            fused = compatible & (rng.random(s) < 0.9) if rng.random() < 0.2 else compatible.copy()
            estimate = int(rng.integers(2)) if rng.random() < 0.1 else 0
            key_bytes = compatible.tobytes() + (fused.tobytes() + estimate.to_bytes(4, 'little', signed=True) if tracking else b'')
            expected = [(e.row, e.samples) for e in policy.step(key_bytes, now)]
            held, samples = mp.run_step(compatible, fused, estimate, tracking, now, run_f, run_i, key)
            assert ([(-1, held)] if held else []) + ([(0, samples)] if samples else []) == expected
            assert (run_i[mp.PENDING], run_f[mp.LAST_EMISSION]) == policy.state()[1:]
            emitted += held + samples
        assert emitted + policy.pending == 300


def test_the_model_carries_the_run_and_its_held_result_both_ways():
    """load: the policy's run and a result the Python path held into the arrays; store: back, the same."""
    task = load_task(GEOMETRIC)
    config = build_config({'task_file': 'x', 'output.mode': 'on_change'}, loader=lambda _: task)
    estimator = Estimator(config)
    fusion = Fusion(task, FusionSettings(tracking=TrackingSettings()))
    policy = OutputPolicy(ON_CHANGE, 0.5)
    model = MessageModel.of(estimator, fusion, policy)
    assert model is not None and model.on_change
    s = len(estimator.names)
    compatible = np.arange(s) % 3 == 0
    fused = compatible & (np.arange(s) % 2 == 0)
    key = compatible.tobytes() + fused.tobytes() + (7).to_bytes(4, 'little', signed=True)
    policy.restore(key, 4, 12.5)
    result, prefix = b'result bytes', b'estimate prefix'   # (any bytes: the model only carries them)
    assert model.load(True, False, lambda: result, lambda: prefix)
    assert (model.cfg_i[mp.TO_SITUATIONS], model.cfg_i[mp.TO_ESTIMATE]) == (1, 1)   # encoded, to be held
    assert (model.run_i[mp.SEND_SITUATIONS], model.run_i[mp.SEND_ESTIMATE]) == (1, 0)
    assert list(model.key) == list(compatible) + list(fused) and model.run_i[mp.KEY_ESTIMATE] == 7
    assert (model.run_i[mp.PENDING], model.run_f[mp.LAST_EMISSION]) == (4, 12.5)
    policy.reset()
    held, held_estimate = model.store()
    assert policy.state() == (key, 4, 12.5)
    assert held is not None and held_estimate is not None
    assert held() == result and EstimateEncoder.finish(held_estimate(), 3) == EstimateEncoder.finish(prefix, 3)
    assert model.load(True, True, held, held_estimate) and model.store()[0]() == result   # its own: not re-encoded
    model.run_i[mp.PENDING] = 0
    assert model.store() == (None, None)
    assert not model.load(True, True, lambda: b'x' * (1 << 17), None)   # a held result too long for the arrays
