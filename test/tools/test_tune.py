"""``contact_state_tune estimate`` and ``sweep``."""

from __future__ import annotations

from pathlib import Path

from bag_helpers import write_bag
import numpy as np
import pytest
from ros_helpers import close_context, new_context
import yaml

from contact_state_estimator import load_task
from contact_state_estimator.ros.node import ContactStateEstimatorNode
from contact_state_estimator.tasks.synthetic import sample_wrench
from contact_state_estimator.tools.tune import main

ROOT = Path(__file__).resolve().parents[2]
TASK = str(ROOT / 'config' / 'tasks' / 'block_in_corner.yaml')
SHARED = Path(__file__).resolve().parents[3] / 'shared' / 'data' / 'real'
BOUNDS = np.array([0.05, 0.08, 0.002])
OFFSET = np.array([0.3, -0.2, 0.01])
DRIFT = np.array([0.02, 0.0, -0.001])     # total change over the recording


def noise_rows(n=4000, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 10.0, n)
    values = OFFSET + rng.uniform(-1, 1, (n, 3)) * BOUNDS + np.outer(t / 10.0, DRIFT)
    return t, values


def _report(err: str) -> dict[str, list[float]]:
    return {line.split()[0]: [float(v) for v in line.split()[1:5]] for line in err.splitlines()
            if line.split() and line.split()[0] in ('fx', 'fy', 'tau')}


def test_estimate_recovers_known_bounds_from_csv(tmp_path, capsys):
    t, values = noise_rows()
    order = np.random.default_rng(1).permutation(len(t))   # rows need not be sorted by t
    csv_path = tmp_path / 'noise.csv'
    csv_path.write_text('t,fx,fy,tau\n' + '\n'.join(f'{t[i]},{values[i][0]},{values[i][1]},{values[i][2]}'
                                                     for i in order))
    out = tmp_path / 'eps.yaml'
    assert main(['estimate', str(csv_path), '--margin', '1.0', '-o', str(out)]) == 0
    captured = capsys.readouterr()
    assert captured.out == '' and 'warning' not in captured.err
    rows = _report(captured.err)
    for k, axis in enumerate(('fx', 'fy', 'tau')):
        noise, max_dev, drift, eps = rows[axis]
        assert drift == pytest.approx(DRIFT[k], abs=0.05 * BOUNDS[k])
        assert 0.9 * BOUNDS[k] < max_dev <= 1.05 * BOUNDS[k]   # the trend is taken out
        assert noise == max_dev                                   # --quantile 1 (default): the largest
        assert eps == pytest.approx(noise + abs(drift), rel=1e-4)
    # The written params file is accepted by a real node, with the offset as its bias.
    context = new_context()
    try:
        node = ContactStateEstimatorNode(context=context, cli_args=[
            '--ros-args', '-p', f'task_file:={TASK}', '--params-file', str(out)])
        assert node.config.eps == pytest.approx([rows[a][3] for a in ('fx', 'fy', 'tau')], rel=1e-6)
        bias = (*node.config.bias_force[:2], node.config.bias_torque[2])
        for got, want, bound in zip(bias, OFFSET + DRIFT / 2, BOUNDS):
            assert got == pytest.approx(want, abs=0.1 * bound)
        node.destroy_node()
    finally:
        close_context(context)


def test_estimate_quantile_narrows_the_noise_figure(tmp_path, capsys):
    t, values = noise_rows()
    csv_path = tmp_path / 'noise.csv'
    csv_path.write_text('t,fx,fy,tau\n' + '\n'.join(f'{a},{b},{c},{d}' for a, (b, c, d) in zip(t, values)))
    assert main(['estimate', str(csv_path), '--quantile', '0.5', '--margin', '1']) == 0
    captured = capsys.readouterr()
    rows = _report(captured.err)
    for k, axis in enumerate(('fx', 'fy', 'tau')):
        noise, max_dev, _, _ = rows[axis]
        assert noise == pytest.approx(0.5 * BOUNDS[k], rel=0.15) and noise < 0.7 * max_dev
    assert captured.out.startswith('# Proposed by contact_state_tune estimate')   # YAML alone on stdout
    assert '/**:' in captured.out and 'fx' not in captured.out.split('/**:')[1].split('epsilon')[0]


def test_estimate_from_a_bag_writes_the_offset_as_the_bias(tmp_path, capsys):
    t, values = noise_rows(600)
    values[:, 0] += 5.0     # an untared sensor
    rows = [(int(ti * 1e9) + 1, '', [v[0], v[1], 0.7], [0.01, 0.0, v[2]]) for ti, v in zip(t, values)]
    bag = write_bag(tmp_path / 'noise', 'mcap', rows)
    assert main(['estimate', str(bag), '--margin', '1.0', '--start', '2', '--end', '8']) == 0
    captured = capsys.readouterr()
    params = yaml.safe_load(captured.out)['/**']['ros__parameters']
    assert params['bias']['force'] == pytest.approx([5.3, -0.2, 0.7], abs=0.05)
    assert params['bias']['torque'] == pytest.approx([0.01, 0.0, 0.01], abs=0.002)
    assert params['epsilon']['fx'] < 0.2                 # the offset is in the bias, not in epsilon
    assert captured.err.splitlines()[0].split(': ')[1].startswith(f'{int(((t >= 2) & (t <= 8)).sum())} samples')


@pytest.mark.skipif(not SHARED.is_dir(), reason='shared real bags not present')
def test_estimate_on_the_real_no_contact_bag(capsys):
    assert main(['estimate', str(SHARED / 'ur3_wrench_noforces.bag')]) == 0
    captured = capsys.readouterr()
    assert '2462 samples' in captured.err
    bias = yaml.safe_load(captured.out)['/**']['ros__parameters']['bias']
    assert bias['force'][0] == pytest.approx(-28.7, abs=0.5) and bias['torque'][2] == pytest.approx(1.96, abs=0.1)


@pytest.mark.skipif(not SHARED.is_dir(), reason='shared real bags not present')
def test_estimate_on_a_recording_with_contact_warns(capsys):
    assert main(['estimate', str(SHARED / 'ur3_wrench.bag')]) == 0
    err = capsys.readouterr().err
    assert 'wander' in err and 'does not look like a recording of a resting sensor' in err


def test_estimate_warns_against_the_given_resolution(tmp_path, capsys):
    t, values = noise_rows(500)
    csv_path = tmp_path / 'noise.csv'
    csv_path.write_text('t,fx,fy,tau\n' + '\n'.join(f'{a},{b},{c},{d}' for a, (b, c, d) in zip(t, values)))
    params = tmp_path / 'nano17.yaml'
    params.write_text('/**:\n  ros__parameters:\n    epsilon: {fx: 0.003, fy: 0.003, tau: 0.00001}\n')
    assert main(['estimate', str(csv_path), '--params-file', str(params)]) == 0
    assert 'x the given epsilon' in capsys.readouterr().err


def test_estimate_errors(tmp_path, capsys):
    few = tmp_path / 'few.csv'
    few.write_text('fx,fy,tau\n1,2,3\n')
    bad = tmp_path / 'bad.csv'
    bad.write_text('fx,fy\n1,2\n')
    t, values = noise_rows(50)
    inf_t = tmp_path / 'inf.csv'
    inf_t.write_text('t,fx,fy,tau\n' + '\n'.join(f'{a},{b},{c},{d}' for a, (b, c, d) in zip(t, values))
                     + '\ninf,0,0,0\n')
    huge = tmp_path / 'huge.csv'
    huge.write_text('fx,fy,tau\n' + '\n'.join(f'{(-1) ** i * 1e307},0,0' for i in range(20)))
    good = tmp_path / 'good.csv'
    good.write_text('fx,fy,tau\n' + '\n'.join(f'{b},{c},{d}' for b, c, d in values))
    sign = tmp_path / 'sign.yaml'
    sign.write_text('/**:\n  ros__parameters:\n    reaction_sign: abc\n')
    plane = tmp_path / 'plane.yaml'
    plane.write_text('/**:\n  ros__parameters:\n    plane: [xy]\n')
    for argv, message in [(['estimate', str(few)], 'need at least 10'),
                          (['estimate', str(bad)], 'needs columns fx,fy,tau'),
                          (['estimate', str(few), '--quantile', '2'], '--quantile must be in (0, 1]'),
                          (['estimate', str(good), '--margin', 'nan'], '--margin must be finite and > 0'),
                          (['estimate', str(good), '--margin', 'inf'], '--margin must be finite and > 0'),
                          (['estimate', str(few), '--plane', 'xz'], 'plane must be one of'),
                          (['estimate', str(inf_t)], 't is not a finite number'),
                          (['estimate', str(huge)], 'the proposed epsilon is not usable'),
                          (['estimate', str(good), '--params-file', str(sign)], 'reaction_sign must be one of'),
                          (['estimate', str(good), '--params-file', str(plane)], 'plane must be one of'),
                          (['estimate', str(tmp_path / 'none.bag')], 'no such bag')]:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert message in err and 'Traceback' not in err, (argv, err)


def labelled_bag(tmp_path, noise_scale: float):
    """Segments of three situations, model wrenches plus noise up to noise_scale x epsilon."""
    task = load_task(TASK)
    by_name = {c.name: c for c in task.contacts}
    eps = np.array([0.0625, 0.0625, 0.0007])
    rng = np.random.default_rng(11)
    rows, labels, t_ns = [], [], 10**9
    origin = t_ns / 1e9   # labels count from the first message's header stamp
    for situation in ('v2_on_floor', 'bottom_on_floor', 'seated'):
        contacts = [by_name[n] for n in next(s for s in task.situations if s.name == situation).contacts]
        labels.append((t_ns / 1e9 - origin - 0.001, t_ns / 1e9 - origin + 0.995, situation))
        for _ in range(100):
            w = sample_wrench(rng, contacts) + rng.uniform(-1, 1, 3) * eps * noise_scale
            rows.append((t_ns, 'block', [w[0], w[1], 0.0], [0.0, 0.0, w[2]]))
            t_ns += 10_000_000
        t_ns += 500_000_000
    bag = write_bag(tmp_path / 'labelled', 'sqlite3', rows)
    csv_path = tmp_path / 'labels.csv'
    csv_path.write_text('start,end,situation\n' + '\n'.join(f'{a},{b},{s}' for a, b, s in labels))
    params = tmp_path / 'params.yaml'
    params.write_text('/**:\n  ros__parameters:\n    epsilon: {fx: 0.0625, fy: 0.0625, tau: 0.0007}\n')
    return bag, csv_path, params


def test_sweep_finds_the_smallest_factor_with_no_misses(tmp_path, capsys):
    bag, labels, params = labelled_bag(tmp_path, noise_scale=2.5)
    plot = tmp_path / 'sweep.png'
    assert main(['sweep', str(bag), str(labels), '--task', TASK, '--params-file', str(params),
                 '--factors', '0.5', '1', '2', '3', '4', '--plot', str(plot)]) == 0
    out = capsys.readouterr().out
    table = {float(line.split()[0]): line.split() for line in out.splitlines()
             if line.split() and line.split()[0].replace('.', '').isdigit()}
    assert int(table[0.5][5]) > int(table[3.0][5]) == 0           # misses fall to zero
    assert all(int(row[4]) == 300 for row in table.values())        # every sample was labelled
    assert float(table[4.0][7]) >= float(table[0.5][7])             # ambiguity grows
    recommended = float(out.split('recommendation: factor ')[1].split()[0])
    assert recommended == min(f for f, row in table.items() if int(row[5]) == 0)
    assert recommended <= 3.0
    assert plot.stat().st_size > 1000


def test_sweep_errors(tmp_path, capsys):
    bag, labels, params = labelled_bag(tmp_path, 1.0)
    unknown = tmp_path / 'unknown.csv'
    unknown.write_text('start,end,situation\n0,1,flying\n')
    overlap = tmp_path / 'overlap.csv'
    overlap.write_text('start,end,situation\n0,2,seated\n1,3,free\n')
    nowhere = tmp_path / 'nowhere.csv'
    nowhere.write_text('start,end,situation\n500,501,seated\n')
    for argv, message in [
        (['sweep', str(bag), str(unknown), '--task', TASK], "unknown situation 'flying'"),
        (['sweep', str(bag), str(overlap), '--task', TASK], 'overlap'),
        (['sweep', str(bag), str(nowhere), '--task', TASK], 'no sample'),
        (['sweep', str(bag), str(labels)], 'no task'),
        (['sweep', str(bag), str(labels), '--task', TASK, '--factors', '0'], 'must be finite and > 0'),
    ]:
        assert main(argv) == 2, argv
        assert message in capsys.readouterr().err
