"""``contact_state_tune payload`` on made-up recordings (issue 40), and replay applying the same compensation."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from contact_state_estimator.estimation.estimator import build_config
from contact_state_estimator.estimation.payload import Payload
from contact_state_estimator.estimation.payload_recording import turning_payload
from contact_state_estimator.io.bag_writer import write_recording
from contact_state_estimator.tasks.sequences import MINI45_EPS
from contact_state_estimator.tools import checked_params_file, replay, tune

ROOT = Path(__file__).resolve().parents[2]
EXPLICIT = str(ROOT / 'config' / 'tasks' / 'block_in_corner_explicit.yaml')
#: Noise with the margin that ``tune estimate`` gives epsilon (1.2): the Mini45's box holds it with room to spare.
NOISE = tuple(e / 1.2 for e in (MINI45_EPS[0],) * 3 + (MINI45_EPS[2],) * 3)
BIAS = (0.4, -1.1, 2.5, 0.03, -0.02, 0.011)
TRUTH = Payload(1.2, (0.015, -0.01, 0.065), (0.0, 0.0, -9.81), 'pose', (0, 0, 0, 1), 'zx', 0.3)


def recording(tmp_path, name: str, amplitude: float = 0.3, pushes: int = 4, seed: int = 2, seconds: float = 6.0):
    rec = turning_payload(TRUTH, BIAS, NOISE, seconds=seconds, amplitude=amplitude, pushes=pushes, seed=seed)
    return write_recording(tmp_path / name, rec.times, rec.force, rec.torque, rec.orientation), rec


def test_payload_fits_writes_a_params_file_that_the_node_and_replay_take(tmp_path, capsys):
    bag, rec = recording(tmp_path, 'turning')
    given = tmp_path / 'sensor.yaml'
    given.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'plane': 'zx', 'sensor_pose': [0.0, 0.0, 0.3]}}}))
    out = tmp_path / 'payload.yaml'
    assert tune.main(['payload', str(bag), '--pose-topic', '/pose', '--params-file', str(given),
                      '-o', str(out)]) == 0
    err = capsys.readouterr().err
    assert 'residual (RMS) fx' in err and 'conditioning' in err and f'wrote {out}' in err
    values = checked_params_file(str(out))
    assert values['payload.mass'] == pytest.approx(TRUTH.mass, rel=0.01)
    assert np.linalg.norm(np.subtract(values['payload.centre_of_mass'], TRUTH.centre_of_mass)) < 1e-3
    assert values['bias.force'] == pytest.approx(BIAS[:3], abs=0.02)
    config = build_config({**values, 'task_file': EXPLICIT, 'sensor_pose': [0.0, 0.0, 0.3]})   # the node's check
    assert config.payload.active and config.payload.from_pose
    # replay the same recording with the fitted payload, and with its mass 0: the no-contact samples read free
    fitted = yaml.safe_load(out.read_text())['/**']['ros__parameters']
    shares = {}
    for name, mass in (('with', fitted['payload']['mass']), ('without', 0.0)):
        params = tmp_path / f'{name}.yaml'
        params.write_text(yaml.safe_dump({'/**': {'ros__parameters': {
            **fitted, 'payload': {**fitted['payload'], 'mass': mass}, 'sensor_pose': [0.0, 0.0, 0.3],
            'epsilon': {'fx': MINI45_EPS[0], 'fy': MINI45_EPS[1], 'tau': MINI45_EPS[2]}}}}))
        rows_path = tmp_path / f'{name}.jsonl'
        assert replay.main([str(bag), '--task', EXPLICIT, '--params-file', str(params), '--topic', '/wrench',
                            '--pose-topic', '/pose', '--no-tracking', '--output', str(rows_path)]) == 0
        rows = [json.loads(line) for line in rows_path.read_text().splitlines()]
        assert len(rows) == len(rec.times)
        free = np.array([row['uninformative'] or row['minimal'] == ['free'] for row in rows])
        shares[name] = free[~rec.pushed].mean()
    report = capsys.readouterr().out
    assert 'payload: 1.' in report and ' kg at [' in report and 'from pose' in report
    assert shares['with'] >= 0.99 and shares['without'] < 0.1, shares


def test_without_the_pose_topic_replay_says_nothing_is_subtracted(tmp_path, capsys):
    bag, _ = recording(tmp_path, 'still', amplitude=0.05, pushes=0, seconds=1.0)
    params = tmp_path / 'p.yaml'
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'payload': {'mass': 1.2}, 'plane': 'zx'}}}))
    assert replay.main([str(bag), '--task', EXPLICIT, '--params-file', str(params), '--topic', '/wrench']) == 0
    assert 'nothing subtracted (give --pose-topic' in capsys.readouterr().out


@pytest.mark.parametrize(('amplitude', 'message'), [(0.0, 'span too little to identify the mass')])
def test_a_recording_that_does_not_turn_is_refused_with_the_reason(tmp_path, capsys, amplitude, message):
    bag, _ = recording(tmp_path, 'flat', amplitude=amplitude, pushes=0, seconds=1.0)
    assert tune.main(['payload', str(bag), '--pose-topic', '/pose']) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_a_missing_pose_topic_is_named(tmp_path, capsys):
    bag, _ = recording(tmp_path, 'short', pushes=0, seconds=0.5)
    assert tune.main(['payload', str(bag), '--pose-topic', '/tool_pose']) == 2
    assert "no pose topic '/tool_pose'" in capsys.readouterr().err


def test_classify_with_a_params_file_and_a_pose_column_compensates_as_replay_does(tmp_path):
    from contact_state_estimator.tools import classify
    bag, rec = recording(tmp_path, 'csv', pushes=3, seconds=2.0)
    params = tmp_path / 'p.yaml'
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': {
        'payload': {'mass': TRUTH.mass, 'centre_of_mass': list(TRUTH.centre_of_mass)}, 'plane': 'zx',
        'sensor_pose': [0.0, 0.0, 0.3], 'bias': {'force': list(BIAS[:3]), 'torque': list(BIAS[3:])},
        'epsilon': {'fx': MINI45_EPS[0], 'fy': MINI45_EPS[1], 'tau': MINI45_EPS[2]}}}}))
    csv = tmp_path / 'raw.csv'
    lines = ['force_x,force_y,force_z,torque_x,torque_y,torque_z,qx,qy,qz,qw']
    lines += [','.join(repr(float(v)) for v in (*f, *t, *q)) for f, t, q in zip(rec.force, rec.torque, rec.orientation)]
    csv.write_text('\n'.join(lines) + '\n')
    out = tmp_path / 'out.jsonl'
    assert classify.main([EXPLICIT, '--params-file', str(params), '--input', str(csv), '--output', str(out)]) == 0
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    free = np.array([row['uninformative'] for row in rows])
    assert free[~rec.pushed].mean() >= 0.99 and not free[rec.pushed].any()
    replayed = tmp_path / 'replay.jsonl'
    assert replay.main([str(bag), '--task', EXPLICIT, '--params-file', str(params), '--topic', '/wrench',
                        '--pose-topic', '/pose', '--no-tracking', '--output', str(replayed)]) == 0
    again = [json.loads(line) for line in replayed.read_text().splitlines()]
    assert np.mean([a['compatible'] == b['compatible'] for a, b in zip(rows, again)]) >= 0.999
    # without the orientation columns nothing turns the payload (no pose: nothing subtracted)
    csv.write_text('\n'.join(line.rsplit(',', 4)[0] for line in lines) + '\n')
    assert classify.main([EXPLICIT, '--params-file', str(params), '--input', str(csv), '--output', str(out)]) == 0
    assert not any(json.loads(line)['uninformative'] for line in out.read_text().splitlines())
