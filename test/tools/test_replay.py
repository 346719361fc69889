"""``contact_state_replay``: offline results equal the library and the node; publish mode; errors."""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path
import subprocess
import sys

from bag_helpers import write_bag
import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from ros_helpers import Probe, close_context, new_context, stamp_of

from contact_state_estimator import load_task
from contact_state_estimator.estimation.estimator import STATUS_NAMES, Estimator, build_config
from contact_state_estimator.ros.node import ContactStateEstimatorNode
from contact_state_estimator.tasks.synthetic import labelled_samples
from contact_state_estimator.tools.replay import main

ROOT = Path(__file__).resolve().parents[2]
TASK = str(ROOT / 'config' / 'tasks' / 'block_in_corner.yaml')
SHARED = Path(__file__).resolve().parents[3] / 'shared' / 'data' / 'real'
EPS = (0.0625, 0.0625, 0.0007)
SENSOR = {'sensor_pose': [0.01, -0.02, 0.3], 'reaction_sign': -1, 'plane': 'yz'}


def corner_samples(n_per=2, seed=3):
    """Bag rows: model wrenches of every situation, as a sensor with SENSOR would report them."""
    task = load_task(TASK)
    from contact_state_estimator.estimation.sensor import SensorModel
    model = SensorModel(tuple(SENSOR['sensor_pose']), SENSOR['reaction_sign'], SENSOR['plane'])
    rows = []
    for i, (_, w) in enumerate(labelled_samples(np.random.default_rng(seed), task, np.array(EPS), n_per)):
        planar = np.linalg.solve(model.to_task, w) * model.reaction_sign   # raw sensor planar values
        force, torque = [0.0, planar[0], planar[1]], [planar[2], 0.0, 0.0]   # plane yz
        rows.append((10**9 + 20_000_000 * i, 'block', force, torque))
    rows.insert(5, (10**9 + 20_000_000 * 5 + 1, 'block', [0, math.nan, 0], [0, 0, 0]))
    rows.insert(9, (10**9 + 20_000_000 * 9 + 1, 'tool0', [0, 1, 0], [0, 0, 0]))
    return sorted(rows, key=lambda r: r[0])   # bags are read in log-time order


def params_file(tmp_path: Path) -> Path:
    path = tmp_path / 'params.yaml'
    path.write_text('/**:\n  ros__parameters:\n'
                    f'    epsilon: {{fx: {EPS[0]}, fy: {EPS[1]}, tau: {EPS[2]}}}\n'
                    f'    sensor_pose: {SENSOR["sensor_pose"]}\n    reaction_sign: -1\n    plane: yz\n'
                    '    frame_id: block\n')
    return path


@pytest.mark.parametrize('fmt', ['sqlite3', 'mcap', 'ros1'])
@pytest.mark.parametrize('suffix', ['.jsonl', '.csv'])
def test_replay_equals_the_library(tmp_path, capsys, fmt, suffix):
    rows = corner_samples()
    bag = write_bag(tmp_path / 'bag', fmt, rows)
    out = tmp_path / f'out{suffix}'
    assert main([str(bag), '--task', TASK, '--params-file', str(params_file(tmp_path)),
                 '--output', str(out), '--plot', str(tmp_path / 't.png'), '--no-progress']) == 0
    estimator = Estimator(build_config({'task_file': TASK, 'epsilon.fx': EPS[0], 'epsilon.fy': EPS[1],
                                        'epsilon.tau': EPS[2], **SENSOR, 'frame_id': 'block'}))
    if suffix == '.jsonl':
        got = [json.loads(line) for line in out.read_text().splitlines()]
        statuses = [g['status'] for g in got]
        lists = [g['compatible'] for g in got]
        minimal = [g['minimal'] for g in got]
        uninformative = [g['uninformative'] for g in got]
        wrenches = [g['wrench'] for g in got]
    else:
        with open(out, newline='') as f:
            got = list(csv.DictReader(f))
        statuses = [g['status'] for g in got]
        lists = [g['compatible'].split(';') if g['compatible'] else [] for g in got]
        minimal = [g['minimal'].split(';') if g['minimal'] else [] for g in got]
        uninformative = [g['uninformative'] == '1' for g in got]
        wrenches = [[float(g['fx']), float(g['fy']), float(g['tau'])] for g in got]
    assert len(got) == len(rows)
    names = estimator.names
    for (_, frame, force, torque), status, compatible, mini, unin, wrench in zip(
            rows, statuses, lists, minimal, uninformative, wrenches):
        one = estimator.classify_one(force, torque, frame)
        assert status == STATUS_NAMES[one.status[0]]
        assert compatible == one.names(0, names)
        assert mini == one.names(0, names, 'minimal')
        assert unin is bool(one.uninformative[0])
        if status == 'ok':
            assert wrench == pytest.approx(one.wrench[0].tolist())
    assert statuses.count('non_finite') == 1 and statuses.count('frame_mismatch') == 1
    assert (tmp_path / 't.png').stat().st_size > 1000
    assert 'samples' in capsys.readouterr().out


@pytest.mark.skipif(not SHARED.is_dir(), reason='shared real bags not present')
@pytest.mark.parametrize(('name', 'count'), [('ur3_wrench.bag', 7718), ('ur3_wrench_noforces.bag', 2462),
                                             ('hebi_bag.bag', 2946)])
def test_real_bags_replay_with_matching_counts(tmp_path, capsys, name, count):
    out = tmp_path / 'out.jsonl'
    assert main([str(SHARED / name), '--task', TASK, '--output', str(out), '--no-progress']) == 0
    assert len(out.read_text().splitlines()) == count
    assert f'{count} samples, {count} classified' in capsys.readouterr().out


SCRIPT = Path(sys.executable).parent / 'contact_state_replay'


@pytest.mark.skipif(not SCRIPT.exists(), reason='console script not installed')
def test_publish_mode_feeds_a_live_node_which_agrees_with_offline_replay(tmp_path):
    rows = corner_samples(n_per=1)
    bag = write_bag(tmp_path / 'bag', 'mcap', rows)
    offline = tmp_path / 'offline.jsonl'
    assert main([str(bag), '--task', TASK, '--params-file', str(params_file(tmp_path)),
                 '--output', str(offline), '--no-progress']) == 0
    expected = [json.loads(line) for line in offline.read_text().splitlines()]
    expected = [e for e in expected if e['status'] == 'ok']

    context = new_context()
    executor = SingleThreadedExecutor(context=context)
    try:
        # The node's default input, best effort: it acknowledges nothing, so the replay must stay long
        # enough for its last message to leave (it lost that one when it left at once).
        overrides = {'task_file': TASK, 'epsilon.fx': EPS[0], 'epsilon.fy': EPS[1], 'epsilon.tau': EPS[2],
                     **SENSOR, 'frame_id': 'block'}
        node = ContactStateEstimatorNode(context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()])
        executor.add_node(node)
        probe = Probe(context, executor)
        # DDS matching is not symmetric: the replay may match the node's reader before that reader
        # matches the replay (a volatile reader then misses the messages, reliable or not). The delay
        # leaves time for it, and the test checks that it happened before the first message, by the
        # node's own count of matched publishers (the probe's and the replay's).
        proc = subprocess.Popen([str(SCRIPT), str(bag), '--publish', 'wrench', '--wait', '20', '--delay', '3'],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=os.environ.copy())
        matched = probe.spin_until(lambda: node._input.publisher_count >= 2, 20)
        early = node.stats.received
        probe.spin_until(lambda: proc.poll() is not None and len(probe.results) >= len(expected), 30)
        out, _ = proc.communicate(timeout=30)
        probe.spin_until(lambda: len(probe.results) >= len(expected), 5)
    finally:
        close_context(context, executor)   # (the node and the probe: the executor spins both)
    assert proc.returncode == 0, out
    assert matched and early == 0, ('the node did not match the replay before its first message', matched, early)
    assert f'published {len(rows)} messages' in out and 'warning' not in out, out
    assert node.stats.received == len(rows)
    assert [list(r.compatible) for r in probe.results] == [e['compatible'] for e in expected]
    assert [list(r.minimal) for r in probe.results] == [e['minimal'] for e in expected]
    assert [stamp_of(r) for r in probe.results] == [e['stamp'] for e in expected]


def test_cli_error_paths(tmp_path, capsys):
    good = write_bag(tmp_path / 'good', 'sqlite3', corner_samples(1), others={'/w2': corner_samples(1)[:2]})
    cases = [
        ([str(tmp_path / 'missing.bag'), '--task', TASK], 'no such bag'),
        ([str(good), '--task', TASK], 'choose one with --topic'),
        ([str(good), '--task', TASK, '--topic', '/nope'], "no topic '/nope'"),
        ([str(good), '--topic', '/w2'], 'no task: give --task'),
        ([str(good), '--task', TASK, '--topic', '/w2', '--output', str(tmp_path / 'x.txt')], 'must end in .csv or .jsonl'),
        ([str(good), '--task', str(tmp_path / 'none.yaml'), '--topic', '/w2'], 'cannot read task file'),
        ([str(good), '--task', TASK, '--topic', '/w2', '--params-file', str(tmp_path / 'none.yaml')], 'cannot read'),
        ([str(good), '--topic', '/w2', '--publish', '--rate', '0'], '--rate must be between'),
    ]
    bad_params = tmp_path / 'bad_params.yaml'
    bad_params.write_text('/**:\n  ros__parameters:\n    epsilon: {fx: -1.0}\n')
    cases.append(([str(good), '--task', TASK, '--topic', '/w2', '--params-file', str(bad_params)],
                  'epsilon.fx must be > 0'))
    for argv, message in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert message in err and 'Traceback' not in err, (argv, err)


SEQUENCE = ROOT / 'config' / 'examples' / 'block_in_corner_sequence'
SEQUENCE_LABELS = ROOT / 'config' / 'examples' / 'block_in_corner_sequence_labels.csv'
MINI45 = ROOT / 'config' / 'params' / 'block_in_corner_mini45.yaml'


def _labels_at(rows):
    labels = list(csv.DictReader(SEQUENCE_LABELS.open()))
    origin = int(rows[0]['sec']) + int(rows[0]['nanosec']) * 1e-9
    out = []
    for r in rows:
        t = int(r['sec']) + int(r['nanosec']) * 1e-9 - origin
        out.append(next(row['situation'] for row in labels if float(row['start']) - 1e-6 <= t < float(row['end']) - 1e-6))
    return out


def test_the_shipped_sequence_is_tracked_to_its_labels(tmp_path, capsys):
    out, plot = tmp_path / 'seq.csv', tmp_path / 'seq.png'
    assert main([str(SEQUENCE), '--params-file', str(MINI45), '--task', TASK, '--topic', '/wrench',
                 '--pose-topic', '/pose', '--output', str(out), '--plot', str(plot), '--no-progress']) == 0
    printed = capsys.readouterr().out
    assert '/pose: 600 poses used' in printed and 'configuration filtered 2400 samples' in printed
    rows = list(csv.DictReader(out.open()))
    truth = _labels_at(rows)
    accuracy = sum(r['estimate'] == t for r, t in zip(rows, truth)) / len(rows)
    # The misses are the near-zero-force pauses (about 40 ms in half the contact segments): labelled with the
    # contact, but the force then says nothing, and an uninformative sample favours free (docs/tracking.md).
    assert accuracy >= 0.96, accuracy
    for r in rows:
        assert set(r['fused'].split(';')) <= set(r['compatible'].split(';'))
        assert 0 < float(r['estimate_probability']) <= 1
    assert plot.stat().st_size > 1000


def test_without_poses_and_without_tracking(tmp_path):
    out = tmp_path / 'seq.jsonl'
    assert main([str(SEQUENCE), '--params-file', str(MINI45), '--task', TASK, '--topic', '/wrench',
                 '--no-tracking', '--output', str(out), '--no-progress']) == 0
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert all(r['estimate'] == '' and r['estimate_probability'] is None for r in rows)
    assert all(r['fused'] == r['compatible'] for r in rows)   # no pose: configuration does not filter


@pytest.mark.parametrize(('topic', 'message'), [('/nope', "no pose topic '/nope'"),
                                                ('/wrench', 'not geometry_msgs/msg/PoseStamped')])
def test_bad_pose_topics(capsys, topic, message):
    assert main([str(SEQUENCE), '--task', TASK, '--topic', '/wrench', '--pose-topic', topic]) == 2
    assert message in capsys.readouterr().err


def test_the_timeline_gets_an_estimate_row(tmp_path):
    from contact_state_estimator.estimation.fusion import Fusion, fusion_settings
    from contact_state_estimator.io.bags import WrenchBag, read_poses
    from contact_state_estimator.io.paramsfile import load_params_file
    from contact_state_estimator.tools.replay import replay
    from contact_state_estimator.tools.timeline import Timeline

    values = {**load_params_file(str(MINI45)), 'task_file': TASK}
    estimator = Estimator(build_config(values))
    timeline = Timeline(estimator.names)
    fusion = Fusion(estimator.config.task, fusion_settings(estimator.config.values))
    with WrenchBag(SEQUENCE, '/wrench') as bag:
        replay(bag, estimator, None, timeline, False, fusion, read_poses(SEQUENCE, '/pose'))
    timeline.close()
    # the chain, once the short runs of the near-zero-force pauses (free, then the first contact back) are left out
    runs = [estimator.names[j] for a, b, j in timeline.estimates if b - a >= 0.05]
    assert [name for k, name in enumerate(runs) if k == 0 or name != runs[k - 1]] == [
        'free', 'v1_on_floor', 'bottom_on_floor', 'seated']


@pytest.mark.parametrize('target', ['-', '/dev/stdout'])
@pytest.mark.parametrize('fmt', ['csv', 'jsonl'])
def test_the_rows_can_go_to_standard_output(capsys, target, fmt):
    assert main([str(SEQUENCE), '--task', TASK, '--topic', '/wrench', '--output', target, '--format', fmt,
                 '--no-progress']) == 0
    captured = capsys.readouterr()
    lines = captured.out.splitlines()
    assert len(lines) == 2400 + (fmt == 'csv')   # the rows alone; the summary went to standard error
    if fmt == 'jsonl':
        assert json.loads(lines[0])['status'] == 'ok'
    assert '2400 samples' in captured.err


def test_standard_output_needs_a_format(capsys):
    assert main([str(SEQUENCE), '--task', TASK, '--topic', '/wrench', '--output', '-', '--no-progress']) == 2
    assert 'give --format csv or --format jsonl' in capsys.readouterr().err
