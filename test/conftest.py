"""Shared test set-up: DDS isolation for the node tests, and stacks from any crash."""

import os

# Keep DDS traffic on this machine and away from other test runs.
os.environ.setdefault('ROS_DOMAIN_ID', str(20 + os.getpid() % 80))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

# Every Python process the tests start (nodes, tools, probes) inherits this: one that dies on a fatal signal
# (SIGSEGV, SIGABRT, ...) prints each thread's Python stack on stderr, which most tests show when they report
# a bad exit.
os.environ.setdefault('PYTHONFAULTHANDLER', '1')
