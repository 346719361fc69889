"""numpy's BLAS on one thread in the node's process, unless the environment chose (ros/blas_threads.py).

Each case runs in a fresh interpreter: the limit is the process's, and the test process keeps its own.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import subprocess
import sys

import pytest

from contact_state_estimator.ros import blas_threads

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = """
import json, sys
if sys.argv[1] == 'missing':
    sys.modules['threadpoolctl'] = None   # as if it were not installed
import numpy
from contact_state_estimator.ros import blas_threads
before = blas_threads.status()
said = blas_threads.limit_to_one_thread()
threads = []
if sys.argv[1] != 'missing':
    from threadpoolctl import threadpool_info
    threads = [info['num_threads'] for info in threadpool_info() if info['user_api'] == 'blas']
print(json.dumps({'before': before, 'said': said, 'status': blas_threads.status(), 'threads': threads}))
"""


def _run(case: str, **env: str) -> dict:
    clean = {k: v for k, v in os.environ.items() if k not in blas_threads.ENV_VARIABLES}
    done = subprocess.run([sys.executable, '-c', SCRIPT, case], cwd=ROOT, env={**clean, **env},
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_blas_is_limited_to_one_thread_and_the_status_says_which_library():
    out = _run('limit')
    assert out['before'] == 'not limited (only the console script limits it)'
    assert out['said'] == out['status'] and out['said'].startswith('one thread (openblas ')
    assert out['threads'] and set(out['threads']) == {1}


def test_a_thread_count_the_environment_chose_is_kept():
    out = _run('limit', OPENBLAS_NUM_THREADS='2')
    assert out['said'] == 'as the environment sets it (OPENBLAS_NUM_THREADS=2)'
    assert out['threads'] and set(out['threads']) == {min(2, len(os.sched_getaffinity(0)))}   # (OpenBLAS caps it)


def test_without_threadpoolctl_blas_is_left_as_it_is_and_the_status_says_why():
    out = _run('missing')
    assert out['said'] == out['status'] == 'not limited (threadpoolctl is not installed)'


def test_a_failing_threadpoolctl_is_reported_not_raised(monkeypatch):
    threadpoolctl = pytest.importorskip('threadpoolctl')

    def broken(**kwargs):
        raise OSError('cannot\n inspect   libraries')
    monkeypatch.setattr(threadpoolctl, 'threadpool_limits', broken)
    monkeypatch.setattr(blas_threads, '_status', blas_threads.status())   # restored after the test
    for name in blas_threads.ENV_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    assert blas_threads.limit_to_one_thread() == 'not limited (threadpoolctl failed: cannot inspect libraries)'
    assert blas_threads.status() == 'not limited (threadpoolctl failed: cannot inspect libraries)'
