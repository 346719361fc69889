"""The node benchmark runs end to end (a smoke run in its own process: no timings are asserted).

Three processes as in ``make bench``: the publisher (the subprocess below), the node or the echo,
and the receiver; short runs at a rate every machine keeps up with.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

pytestmark = pytest.mark.heavy(40)
ROOT = Path(__file__).resolve().parents[1]

#: Run first in every group's process: the harness's waits shortened (no figure is asserted here).
PRELUDE = """
import json, sys
sys.path.insert(0, 'benchmarks')
import node_bench as nb
nb.Harness.warm_up_period, nb.Harness.idle, nb.Harness.settle = 0.03, 3.0, 0.3   # (idle: see receive)
nb.FIRST_TRIALS, nb.IDLE_ROUNDS, nb.PART_ROUNDS = 2, 8, 12   # (the first-sample case's loops: a table each)
out = {'warm_ups': nb.WARM_UPS, 'status': nb.compiled_loops.status()}
KEYS = ('sent', 'messages', 'accounted', 'drops', 'estimates', 'node_received', 'threads_us', 'loops', 'per_wakeup',
        'warm_ups', 'ready')


def arm(label, **kwargs):
    r = nb.run_case(500.0, 1.0, **kwargs)
    out[label] = {k: r[k] for k in KEYS}
    out[label]['row'] = nb._row(label, r)
"""

#: The arms, in groups that run in parallel (each group one process, as ``make bench`` runs them one by one).
GROUPS = {
    'node': """
arm('node', target='node', mode='on_change', steady=True)
arm('lean', target='node', estimates=False)
arm('numpy', target='node', compiled=False)
arm('python loop', target='node', compiled_input=False)
""",
    'echoes': """
arm('echo', target='echo')
arm('echo two', target='echo', echo_estimates=True)
arm('numba echo two', target='numba_echo', echo_estimates=True)
arm('profile', target='node', fastdds='off')
arm('old harness', target='node', lean=False)
""",
    'c': """
try:
    nb.build_c_echo()
except RuntimeError as exc:   # no gcc, or no ROS headers: the floor is not measured, and says why
    out['c_echo'] = str(exc)
else:
    r = nb.run_case(500.0, 1.0, 'c_echo')
    out['c_echo'] = {k: r[k] for k in ('sent', 'accounted', 'drops', 'exit', 'threads_us', 'estimates', 'ready')}
    r = nb.run_case(500.0, 1.0, 'c_echo', echo_estimates=True)   # the node's two outputs
    out['c_echo two'] = {k: r[k] for k in ('sent', 'accounted', 'drops', 'exit', 'estimates', 'warm_ups', 'ready')}
    # the C neighbours: a driver and a consumer on rcl, as C++ ones would be
    r = nb.run_case(500.0, 1.0, 'node', receiver='c', publisher='c')
    out['c_peers'] = {k: r[k] for k in ('sent', 'messages', 'accounted', 'drops', 'estimates', 'node_received',
                                        'loops', 'per_wakeup', 'publisher_cpu_pct', 'receiver_cpu_s', 'warm_ups',
                                        'ready')}
    out['c_peers']['lags'] = (r['stamps'] - r['sent_stamps']).tolist()
    out['c_peers']['consistent'] = nb._consistency(r)   # (results equal to their input's classification, checked)
    out['c_peers']['distinct_sets'] = len(set(r['sets']))
    for bad in (dict(receiver='C'), dict(publisher='rust'), dict(publisher='c', rss_every=1.0)):
        try:
            nb.run_case(500.0, 1.0, 'node', **bad)
        except ValueError as exc:
            out.setdefault('refused', []).append(str(exc))
""",
    'first': """
out['interleaved'] = nb._interleaved(500.0, 1.0, 1, {'echo': {'target': 'echo'}})
out['cpus'] = sorted(nb.os.sched_getaffinity(0))
if nb.os.access(nb.LATENCY_DEVICE, nb.os.W_OK):   # the wakeup case's arms: the node's request; the echo's, pinned
    out['wakeup'] = {label: {k: r[k] for k in ('sent', 'accounted', 'drops', 'node_cpus')} for label, r in (
        ('node', nb.run_case(500.0, 1.0, 'node', wakeup_us=0)),
        ('echo pinned', nb.run_case(500.0, 1.0, 'echo', wakeup_us=0, pin=True)))}
out['after_pinning'] = sorted(nb.os.sched_getaffinity(0))
out['first'] = nb.first_sample()
r = nb.run_case(500.0, 1.0, 'node', pose_rate=500.0, moving=True, query_rate=5.0)   # the poses case's arm
out['poses'] = {k: r[k] for k in ('sent', 'accounted', 'drops', 'queries', 'poses_sent', 'threads_us')}
out['pose_costs'] = nb.pose_costs()
out['compiled_first'] = nb.COMPILED_FIRST if nb.compiled_input.loaded().serve is not None else None
""",
}


def run_group(group: str) -> dict:
    """Run one group's arms in a process of its own; what they gave (JSON)."""
    env = {**os.environ, 'PYTHONPATH': str(ROOT)}
    done = subprocess.run([sys.executable, '-c', PRELUDE + GROUPS[group] + 'print(json.dumps(out))'], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def check_runs(out: dict, labels: tuple[str, ...]) -> None:
    """What every Python-harness arm must show: all 500 inputs accounted for, a full table row, ready."""
    for r in (out[label] for label in labels):   # all 500 accounted for
        assert r['sent'] == r['accounted'] == 500 and r['drops'] == 0
        assert r['row'].count('|') == 13
        # the timed inputs began once the receiver had results: the warm-ups went on until then
        assert r['ready'] and r['warm_ups'] >= out['warm_ups']


def test_node_arms():
    out = run_group('node')
    node, lean, numpy, python_loop = out['node'], out['lean'], out['numpy'], out['python loop']
    check_runs(out, ('node', 'lean', 'numpy', 'python loop'))
    # on_change: few results, each standing for its run; the estimates come with them (and with
    # the results of the warm-up inputs, which the receiver does not count)
    assert node['node_received'] == 500 and node['messages'] < node['accounted']
    assert node['messages'] < node['estimates'] <= node['messages'] + node['warm_ups']
    assert lean['node_received'] == 500 and lean['estimates'] == 0 and lean['messages'] == lean['accounted']
    assert python_loop['node_received'] == 500 and python_loop['loops'] == out['status']
    for r in (node, lean, numpy):   # the node's samples per input wake-up, from its diagnostics
        assert r['per_wakeup'] >= 1.0, r['per_wakeup']
    # the inner loops each arm asked for, as the node's diagnostics reported them
    assert node['loops'] == out['status'] and numpy['loops'] == 'numpy (CONTACT_STATE_ESTIMATOR_COMPILED=off)'
    for r in (node, lean):   # CPU split by thread: the wrench thread is named, and found
        assert {'input', 'main'} <= set(r['threads_us']) and all(v >= 0 for v in r['threads_us'].values())


def test_echo_arms():
    out = run_group('echoes')
    echo, two, profile, old, numba_two = (out[k] for k in ('echo', 'echo two', 'profile', 'old harness',
                                                            'numba echo two'))
    check_runs(out, ('echo', 'echo two', 'profile', 'old harness', 'numba echo two'))
    assert echo['node_received'] == -1   # the echo has no diagnostics
    assert echo['estimates'] == 0 and 500 <= two['estimates'] <= 500 + two['warm_ups']   # (and the warm-ups')
    assert 500 <= numba_two['estimates'] <= 500 + numba_two['warm_ups']   # the compiled echo, both outputs too
    for r in (profile, old):   # the node's samples per input wake-up, from its diagnostics
        assert r['per_wakeup'] >= 1.0, r['per_wakeup']
    assert echo['per_wakeup'] != echo['per_wakeup']   # nan: the echo does not say
    assert profile['node_received'] == 500   # the node without the shipped Fast DDS profile (it is the default)
    assert echo['loops'] == ''
    for r in (echo, profile):   # CPU split by thread: the wrench thread is named, and found
        assert {'input', 'main'} <= set(r['threads_us']) and all(v >= 0 for v in r['threads_us'].values())


def test_c_arms():
    out = run_group('c')
    c_echo = out['c_echo']
    if shutil.which('gcc'):   # the floor: the C echo builds against the wheels' headers and answers every input
        assert isinstance(c_echo, dict), c_echo
        assert c_echo['sent'] == c_echo['accounted'] == 500 and c_echo['drops'] == 0 and c_echo['exit'] == 0
        assert 'main' in c_echo['threads_us'] and 'input' not in c_echo['threads_us']   # one thread, C
        c_two = out['c_echo two']
        assert c_echo['estimates'] == 0 and c_two['exit'] == 0
        assert c_two['sent'] == c_two['accounted'] == 500 and c_two['drops'] == 0
        assert c_echo['ready'] and c_two['ready'] and 500 <= c_two['estimates'] <= 500 + c_two['warm_ups']
        # with the C publisher and receiver: every input answered, in order, with the Python neighbours' results
        peers = out['c_peers']
        assert peers['sent'] == peers['messages'] == peers['accounted'] == peers['node_received'] == 500
        assert peers['drops'] == 0 and peers['per_wakeup'] >= 1.0 and peers['loops'] == out['status']
        assert peers['ready']   # (the C receiver says so too)
        assert 500 <= peers['estimates'] <= 500 + peers['warm_ups']   # the C receiver counts the warm-ups' too
        assert peers['lags'] == [0] * 500   # each result carries the stamp its input was sent with
        assert peers['consistent'] == [500, 500] and peers['distinct_sets'] > 1
        assert 0 < peers['publisher_cpu_pct'] < 100 and peers['receiver_cpu_s'] > 0
        assert out['refused'] == ["receiver must be 'python' or 'c', not 'C'",
                                  "publisher must be 'python' or 'c', not 'rust'",
                                  "rss_every needs publisher='python' (it samples the node's RSS while it publishes)"]


def test_interleaved_wakeup_and_first_sample():
    out = run_group('first')
    interleaved = out['interleaved']   # the A/B cases' table: a row per run, then each arm's medians and threads
    assert interleaved[0] == '#### every_sample at 500 Hz (1 s a run)'
    assert interleaved[4].startswith('| echo, run 1 | 500 Hz') and interleaved[4].count('|') == 13
    assert interleaved[6].startswith('- echo: median ') and 'threads input ' in interleaved[6]
    first = '\n'.join(out['first'])
    assert '| CPU wake-up request | inner loops | after start | after a parameter set | steady state |' in first
    assert f'\n| none | {out["status"]} |' in first and '\n| 0 us' in first   # without and with the request
    assert '| numpy (CONTACT_STATE_ESTIMATOR_COMPILED=off) |' in first
    if out['compiled_first'] is not None:   # where the compiled input loop is there: its path's first sample too
        assert f'| none | {out["compiled_first"]} |' in first
    assert '| 50 ms |' in first
    # the path part by part: every part ran (both topics as if subscribed for the whole section), then the rest
    table = out['first'][out['first'].index('| part | back to back | after 1 ms and the evicting pass |') + 2:]
    parts = {row.split(' | ')[0][2:]: [float(v.split()[0]) for v in row.split(' | ')[1:]] for row in table}
    for part in ('decoding', 'classification', 'statistics', 'encoding the result', 'publishing the result',
                 'tracker and fusion', 'encoding the estimate', 'publishing the estimate', 'whole path'):
        assert parts[part][0] > 0 and parts[part][1] > 0, (part, parts)
    if 'wakeup' in out:   # the node with its CPU wake-up request, the echo under it pinned: every input answered
        node, pinned = out['wakeup']['node'], out['wakeup']['echo pinned']
        assert node['sent'] == node['accounted'] == pinned['sent'] == pinned['accounted'] == 500
        assert node['node_cpus'] == out['cpus']
        assert pinned['node_cpus'] == (out['cpus'][-1:] if len(out['cpus']) > 1 else out['cpus'])
    assert out['after_pinning'] == out['cpus']   # the benchmark gives its own CPUs back after a pinned run
    poses = out['poses']   # wrenches, a moving pose stream and get_parameters calls: all answered
    assert poses['sent'] == poses['accounted'] == 500 and poses['drops'] == 0 and poses['poses_sent'] >= 400
    assert poses['queries'] and max(poses['queries']) < 10.0 and 'pose' in poses['threads_us']
    assert len(out['pose_costs']) == 4 and out['pose_costs'][2].startswith('| block_in_corner (16 situations) |')
