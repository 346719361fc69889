"""Measured poses of the moving part: the planar part of a 3-D pose, and whether it is fresh enough.

A ``geometry_msgs/Pose`` is taken on the task's plane (the node's ``plane``
parameter, as for wrenches): the position's two in-plane components, and
the rotation about the plane's normal (the angle by which the rotation turns
the plane's first axis, projected on the plane).  Tilt out of the plane is
ignored.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ..tasks.configuration import PlanarPose
from .sensor import PLANES


def planar_pose(position: Sequence[float], orientation: Sequence[float], plane: str = 'xy') -> PlanarPose | None:
    """The planar pose of a position (x, y, z) and quaternion (x, y, z, w); None if not usable.

    Not usable: a non-finite number, or a quaternion of (near) zero length.
    """
    values = [float(v) for v in (*position, *orientation)]
    if len(values) != 7 or not all(math.isfinite(v) for v in values):
        return None
    qx, qy, qz, qw = values[3:]
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if norm < 1e-9:
        return None
    qx, qy, qz, qw = qx / norm, qy / norm, qz / norm, qw / norm
    rotation = np.array([
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
        [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
        [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)]])
    a, b, _ = PLANES[plane]
    yaw = math.atan2(rotation[b, a], rotation[a, a])
    return PlanarPose(values[a], values[b], yaw)


class LatestPose:
    """The latest measured pose, and the rule for using it: not older than ``timeout`` at a sample."""

    def __init__(self, timeout: float) -> None:
        self.timeout = timeout
        self.pose: PlanarPose | None = None
        self.stamp: float | None = None

    def update(self, pose: PlanarPose, stamp: float) -> None:
        """A new measurement (its header stamp, s)."""
        self.pose, self.stamp = pose, stamp

    def at(self, stamp: float) -> tuple[PlanarPose | None, str]:
        """(the pose to use at a sample stamped ``stamp``, or None with the reason)."""
        if self.pose is None or self.stamp is None:
            return None, 'no pose received: configuration not used'
        age = stamp - self.stamp
        if age > self.timeout or age < -self.timeout:
            return None, (f'latest pose is {age:.3g} s from the sample (pose_timeout {self.timeout:g} s): '
                          'configuration not used')
        return self.pose, ''
