"""Shared test set-up: DDS isolation for the node tests."""

import os

# Keep DDS traffic on this machine and away from other test runs.
os.environ.setdefault('ROS_DOMAIN_ID', str(20 + os.getpid() % 80))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
