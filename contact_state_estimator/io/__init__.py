"""Readers of recorded data and configuration: wrench bags and ROS params files."""
