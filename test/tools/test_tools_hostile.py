"""Hostile input to the tools (issue 11): exit 2 with one line naming the file, key or value; no traceback.

In-process tests call ``main(argv)``; the pipe, disk-full and SIGINT cases run
the console scripts as processes, since they are about the process's ends.
"""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from bag_helpers import write_bag
import numpy as np
import pytest
import yaml

from contact_state_estimator.tools import classify, explicit, replay, tune

ROOT = Path(__file__).resolve().parents[2]
TASK = str(ROOT / 'config' / 'tasks' / 'block_in_corner.yaml')
EPS = ['0.0625', '0.0625', '0.0007']
BIN = Path(sys.executable).parent
needs_scripts = pytest.mark.skipif(not (BIN / 'contact_state_classify').exists(),
                                   reason='console scripts not installed in this Python')


def fails_with(capsys, main, argv, message: str) -> str:
    """``main(argv)`` exits 2 with a single ``error:`` line holding ``message``."""
    start = time.monotonic()
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, (argv, code, err)
    lines = [line for line in err.splitlines() if line.startswith('error:')]
    assert len(lines) == 1 and message in lines[0], (argv, err)
    assert 'Traceback' not in err
    assert time.monotonic() - start < 30
    return lines[0]


@pytest.fixture
def csvs(tmp_path):
    """Bad CSV files of every kind, by name."""
    files = {}
    files['latin1'] = tmp_path / 'latin1.csv'
    files['latin1'].write_bytes(b'fx,fy,tau\n1,2,3\n\xe9\xff,1,1\n')
    files['long_field'] = tmp_path / 'long.csv'
    files['long_field'].write_text('fx,fy,tau\n' + '"' + 'x' * 140_000 + '",1,1\n')
    files['no_newlines'] = tmp_path / 'flat.csv'
    files['no_newlines'].write_text('fx,fy,tau\n' + '1' * (2 << 20))
    files['fifo'] = tmp_path / 'fifo.csv'
    os.mkfifo(files['fifo'])
    files['zero_link'] = tmp_path / 'zero.csv'
    files['zero_link'].symlink_to('/dev/zero')
    return files


CSV_MESSAGES = {'latin1': 'not UTF-8 text', 'long_field': 'field larger than field limit',
                'no_newlines': 'longer than', 'fifo': 'it is a FIFO', 'zero_link': 'it is a device'}


@pytest.mark.parametrize('kind', list(CSV_MESSAGES))
def test_classify_bad_csv(capsys, csvs, kind):
    line = fails_with(capsys, classify.main, [TASK, '--epsilon', *EPS, '--input', str(csvs[kind])],
                      CSV_MESSAGES[kind])
    assert str(csvs[kind]) in line


def test_classify_dev_zero_as_input(capsys):
    fails_with(capsys, classify.main, [TASK, '--epsilon', *EPS, '--input', '/dev/zero'], 'it is a device')


def test_classify_bom_before_the_header(capsys, tmp_path):
    path = tmp_path / 'bom.csv'
    path.write_bytes(b'\xef\xbb\xbffx,fy,tau\n0,3,0.12\n')
    assert classify.main([TASK, '--epsilon', *EPS, '--input', str(path)]) == 0
    assert 'v2_on_floor' in capsys.readouterr().out


@pytest.mark.parametrize('kind', list(CSV_MESSAGES))
def test_tune_estimate_bad_csv(capsys, csvs, kind):
    fails_with(capsys, tune.main, ['estimate', str(csvs[kind])], CSV_MESSAGES[kind])


@pytest.mark.parametrize('kind', ['latin1', 'long_field', 'fifo'])
def test_tune_sweep_bad_labels(capsys, tmp_path, csvs, kind):
    bag = write_bag(tmp_path / 'bag', 'sqlite3', [(10**9, 'block', (0, 3, 0), (0, 0, 0.12))])
    if kind == 'long_field':
        csvs[kind].write_text('start,end,situation\n0,1,"' + 'x' * 140_000 + '"\n')
    fails_with(capsys, tune.main, ['sweep', str(bag), str(csvs[kind]), '--task', TASK], CSV_MESSAGES[kind])


def test_explicit_fifo_task_does_not_hang(capsys, csvs):
    fails_with(capsys, explicit.main, [str(csvs['fifo'])], 'it is a FIFO')


def test_estimate_window_counts_from_the_earliest_time(capsys, tmp_path):
    """Rows out of order: the window starts at the earliest t, not at the first row's."""
    rng = np.random.default_rng(0)
    t = rng.permutation(np.linspace(0, 5, 50))
    path = tmp_path / 'unsorted.csv'
    path.write_text('t,fx,fy,tau\n' + '\n'.join(f'{v},{rng.uniform(-0.01, 0.01)},0,0' for v in t))
    assert tune.main(['estimate', str(path), '--start', '0', '--end', '5']) == 0
    assert '50 samples' in capsys.readouterr().err


def test_estimate_writes_only_yaml_to_standard_output(capsys, tmp_path):
    rng = np.random.default_rng(0)
    path = tmp_path / 'noise.csv'
    path.write_text('fx,fy,tau\n' + '\n'.join(f'{a},{b},{c}' for a, b, c in rng.uniform(-0.01, 0.01, (200, 3))))
    assert tune.main(['estimate', str(path)]) == 0
    out = capsys.readouterr().out
    params = yaml.safe_load(out)
    eps = params['/**']['ros__parameters']['epsilon']
    assert all(isinstance(eps[k], float) and 0 < eps[k] < 1 for k in ('fx', 'fy', 'tau'))


def test_sweep_factors_the_node_would_refuse(capsys, tmp_path):
    bag = write_bag(tmp_path / 'bag', 'sqlite3', [(10**9, 'block', (0, 3, 0), (0, 0, 0.12))])
    labels = tmp_path / 'labels.csv'
    labels.write_text('start,end,situation\n0,1,v2_on_floor\n')
    fails_with(capsys, tune.main, ['sweep', str(bag), str(labels), '--task', TASK, '--factors', '1', '1e300'],
               'factor 1e+300 gives epsilon.fx must be <= 1e+06')
    fails_with(capsys, tune.main, ['sweep', str(bag), str(labels), '--task', TASK, '--plot', 'x.xyz'],
               "unknown picture format '.xyz'")


@pytest.fixture
def bag(tmp_path):
    rows = [(10**9 + i * 10**7, 'block', (0, 3, 0), (0, 0, 0.12)) for i in range(20)]
    return str(write_bag(tmp_path / 'bag', 'sqlite3', rows))


def test_replay_bad_plot_suffix_fails_before_the_replay(capsys, tmp_path, bag):
    out = tmp_path / 'out.csv'
    fails_with(capsys, replay.main, [bag, '--task', TASK, '--output', str(out), '--plot', str(tmp_path / 'x.xyz')],
               "unknown picture format '.xyz'")
    assert not out.exists()
    fails_with(capsys, replay.main, [bag, '--task', TASK, '--plot', str(tmp_path / 'nowhere' / 'x.png')],
               'no such directory')


@pytest.mark.parametrize(('args', 'message'), [
    (['--publish', 'bad topic!'], "'bad topic!' is not a valid topic name"),
    (['--publish', '--rate', '1e-300'], '--rate must be between'),
    (['--publish', '--rate', 'nan'], '--rate must be between'),
    (['--publish', '--rate', '1e300'], '--rate must be between'),
    (['--publish', '--wait', '-1'], '--wait must be between'),
    (['--publish', '--delay', 'nan'], '--delay must be between'),
])
def test_replay_publish_arguments(capsys, bag, args, message):
    fails_with(capsys, replay.main, [bag, *args], message)


def test_outputs_on_a_full_disk(capsys, tmp_path, bag):
    full = tmp_path / 'full.csv'
    full.symlink_to('/dev/full')
    line = fails_with(capsys, replay.main, [bag, '--task', TASK, '--output', str(full)], str(full))
    assert 'No space left on device' in line
    line = fails_with(capsys, classify.main, [TASK, '--epsilon', *EPS, '--input', str(ROOT / 'config' / 'examples' /
                      'block_in_corner_wrenches.csv'), '--output', '/dev/full'], '/dev/full')
    assert 'No space left on device' in line and 'None' not in line


@needs_scripts
def test_standard_output_on_a_full_disk_is_named():
    example = ROOT / 'config' / 'examples' / 'block_in_corner_wrenches.csv'
    with open('/dev/full', 'w') as full:
        proc = subprocess.run([str(BIN / 'contact_state_classify'), TASK, '--epsilon', *EPS, '--input', str(example)],
                              stdout=full, stderr=subprocess.PIPE, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == ['error: standard output or input: No space left on device']


@needs_scripts
def test_a_closed_pipe_ends_quietly(tmp_path):
    example = ROOT / 'config' / 'examples' / 'block_in_corner_wrenches.csv'
    rows = example.read_text().splitlines()
    big = tmp_path / 'big.csv'
    big.write_text(rows[0] + '\n' + '\n'.join(rows[1:] * 2000) + '\n')   # ~100k rows: more than a pipe holds
    proc = subprocess.Popen([str(BIN / 'contact_state_classify'), TASK, '--epsilon', *EPS, '--input', str(big)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.read(100)
    proc.stdout.close()   # the reader goes away, as `| head` does
    err = proc.stderr.read().decode()
    assert proc.wait(60) == 141
    assert err == '', err


@needs_scripts
def test_sigint_while_publishing_exits_130_without_a_traceback(bag):
    env = {**os.environ, 'ROS_DOMAIN_ID': str(int(os.environ.get('ROS_DOMAIN_ID', '30')) + 100 % 200)}
    proc = subprocess.Popen([str(BIN / 'contact_state_replay'), bag, '--publish', '--wait', '30'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    time.sleep(4.0)   # started and waiting for a subscriber
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, (out, err)
    assert 'Traceback' not in err and 'KeyboardInterrupt' not in err, err


FROZEN_SUBSCRIBER = """
import os, signal, sys, time
import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy
rclpy.init()
node = rclpy.create_node('frozen_subscriber')
sub = node.create_subscription(WrenchStamped, 'wrench', lambda m: None,
                               QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
print('ready', flush=True)
while sub.get_publisher_count() == 0:
    time.sleep(0.02)
time.sleep(1.0)   # the replay has matched this reader too by now
os.kill(os.getpid(), signal.SIGSTOP)   # alive for DDS, but never acknowledges
"""


@pytest.mark.heavy(12)
@needs_scripts
def test_replay_publish_warns_when_a_subscriber_does_not_acknowledge(bag, tmp_path):
    env = {**os.environ, 'ROS_DOMAIN_ID': str((int(os.environ.get('ROS_DOMAIN_ID', '30')) + 120) % 230)}
    script = tmp_path / 'frozen.py'
    script.write_text(FROZEN_SUBSCRIBER)
    subscriber = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True, env=env)
    try:
        assert subscriber.stdout is not None and subscriber.stdout.readline().strip() == 'ready'
        start = time.monotonic()
        done = subprocess.run([str(BIN / 'contact_state_replay'), bag, '--publish', '--as-fast-as-possible',
                               '--wait', '5', '--delay', '3'], capture_output=True, text=True, env=env, timeout=60)
        took = time.monotonic() - start
    finally:
        subscriber.kill()
        subscriber.wait(10)
    assert done.returncode == 0, done
    assert 'nobody subscribes' not in done.stdout, done.stdout
    assert 'warning: not every subscriber (1) acknowledged every message within 5 s' in done.stdout, done.stdout
    assert took >= 3 + 5 - 0.5   # the delay, then the whole wait for acknowledgements


def test_replay_corrupt_bag_exit_2_then_accepted_with_a_warning(capsys, tmp_path):
    import sqlite3
    rows = [(10**9 + i * 10**7, 'block', (0, 3, 0), (0, 0, 0.12)) for i in range(20)]
    path = write_bag(tmp_path / 'bag', 'sqlite3', rows)
    with sqlite3.connect(next(path.glob('*.db3'))) as con:
        con.execute("UPDATE messages SET data = 'text' WHERE id = 4")
    fails_with(capsys, replay.main, [str(path), '--task', TASK], 'cannot be decoded')
    assert replay.main([str(path), '--task', TASK, '--accept-partial']) == 0
    captured = capsys.readouterr()
    assert 'skipped 1 message(s)' in captured.err and '19 samples' in captured.out


@pytest.mark.parametrize('signal_kind', ['step', 'ramp'])
def test_estimate_on_a_recording_with_contact_warns_without_the_shared_bags(capsys, tmp_path, signal_kind):
    rng = np.random.default_rng(4)
    t = np.linspace(0, 10, 2000)
    fy = rng.uniform(-0.05, 0.05, len(t)) + (np.where(t > 5, 6.0, 0.0) if signal_kind == 'step' else 0.8 * t)
    path = tmp_path / f'{signal_kind}.csv'
    path.write_text('t,fx,fy,tau\n' + '\n'.join(f'{a},{rng.uniform(-0.05, 0.05)},{b},0' for a, b in zip(t, fy)))
    assert tune.main(['estimate', str(path)]) == 0
    err = capsys.readouterr().err
    assert 'does not look like a recording of a resting sensor' in err, err
