"""Shared test set-up: DDS isolation for the node tests, and stacks from any crash."""

import os
import zlib

#: Domain IDs the tests use (the node tests' own; a few tests add 100 or 120 for a second, separate domain).
DOMAIN_BASE, DOMAIN_SPAN = 20, 80


def _domain_id() -> int:
    """This test process's ROS_DOMAIN_ID: one per xdist worker of a run, distinct between the workers.

    Without xdist, the process id spreads concurrent runs (as before).  Under xdist
    (``PYTEST_XDIST_WORKER`` is ``gw0``, ``gw1``, ...), the run's id picks a block of
    consecutive domains and each worker takes its own: two workers of one run never share a
    domain, so one's nodes never see the other's.
    """
    worker = os.environ.get('PYTEST_XDIST_WORKER')
    if not worker:
        return DOMAIN_BASE + os.getpid() % DOMAIN_SPAN
    index = int(worker.removeprefix('gw'))
    workers = max(int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1')), index + 1)
    blocks = max(DOMAIN_SPAN // workers, 1)
    run = zlib.crc32(os.environ.get('PYTEST_XDIST_TESTRUNUID', str(os.getppid())).encode())
    return DOMAIN_BASE + (run % blocks) * workers + index


# Keep DDS traffic on this machine and away from other test runs (and from the other workers of this one).
if os.environ.get('PYTEST_XDIST_WORKER'):
    os.environ['ROS_DOMAIN_ID'] = str(_domain_id())
else:
    os.environ.setdefault('ROS_DOMAIN_ID', str(_domain_id()))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

# Every Python process the tests start (nodes, tools, probes) inherits this: one that dies on a fatal signal
# (SIGSEGV, SIGABRT, ...) prints each thread's Python stack on stderr, which most tests show when they report
# a bad exit.
os.environ.setdefault('PYTHONFAULTHANDLER', '1')


def pytest_configure(config) -> None:
    config.addinivalue_line('markers', 'heavy(seconds=10): runs for about that long on two workers; scheduled '
                                       'before the rest, the longest first')


def _heavy_seconds(item) -> float:
    mark = item.get_closest_marker('heavy')
    if mark is None:
        return 0.0
    return float(mark.args[0]) if mark.args else 10.0


def pytest_collection_modifyitems(items) -> None:
    """The heavy tests first, the longest first; then the rest, in their order.

    Under xdist the workers take tests in this order (after the groups, which its load-group
    scheduler hands out first).  A long test that starts last keeps one worker busy while the other
    has nothing left, so the long ones start early and the short ones fill the gaps at the end.
    """
    items.sort(key=lambda item: -_heavy_seconds(item))
