"""numpy's BLAS on one thread in the node's process.

The node's matrix products are small: at most a batch of 1,024 wrenches
against the task's separating axes (123 for the corner task).  OpenBLAS splits
a product above its size threshold over one thread per CPU, and after each
split product those threads spin, waiting for more work, before they sleep.
Beside a sensor driver and the consumers of the results on two cores, that
spinning takes CPU from the processes the stream needs, so that a stall
(which brings a large batch) leads to the next.  At 7 kHz on 2026-12-17,
OpenBLAS's threads took 31 us of CPU a message, and with BLAS on one thread
the node's p99 latency fell from 56-78 ms to 4-13 ms, round by round
(README, Performance).

The console script limits BLAS to one thread with threadpoolctl, unless the
user chose a thread count with the BLAS libraries' own environment variables.
The library and the tools leave it as it is (offline, large batches may gain
from more threads).
"""

from __future__ import annotations

import os

#: The BLAS libraries' own thread-count variables: when one is set, the node leaves BLAS as it says.
ENV_VARIABLES = ('OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS', 'BLIS_NUM_THREADS', 'FLEXIBLAS_NUM_THREADS')

_status = 'not limited (only the console script limits it)'


def limit_to_one_thread() -> str:
    """Limit the loaded BLAS libraries to one thread (see the module); what was done, as for diagnostics."""
    global _status
    chosen = [f'{name}={os.environ[name]}' for name in ENV_VARIABLES if os.environ.get(name)]
    if chosen:
        _status = f'as the environment sets it ({", ".join(chosen)})'
        return _status
    try:
        from threadpoolctl import threadpool_info, threadpool_limits
    except ImportError:
        _status = 'not limited (threadpoolctl is not installed)'
        return _status
    try:
        threadpool_limits(limits=1, user_api='blas')
        libraries = sorted({f'{info["internal_api"]} {info["version"]}' for info in threadpool_info()
                            if info.get('user_api') == 'blas' and info.get('num_threads') == 1})
    except Exception as exc:  # noqa: BLE001 - threadpoolctl inspects native libraries: any failure is reported
        _status = f'not limited (threadpoolctl failed: {" ".join(str(exc).split()) or type(exc).__name__})'
        return _status
    _status = f'one thread ({", ".join(libraries)})' if libraries else 'not limited (no BLAS library found)'
    return _status


def status() -> str:
    """What :func:`limit_to_one_thread` did in this process (the node's diagnostics show it)."""
    return _status
