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
    quaternion = values[3:]
    scale = max(abs(v) for v in quaternion)   # scaled first: components of 1e200 do not overflow the norm
    if scale == 0.0:
        return None
    qx, qy, qz, qw = (v / scale for v in quaternion)
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if norm * scale < 1e-9:
        return None
    qx, qy, qz, qw = qx / norm, qy / norm, qz / norm, qw / norm
    rotation = np.array([
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
        [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
        [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)]])
    a, b, _ = PLANES[plane]
    yaw = math.atan2(rotation[b, a], rotation[a, a])
    return PlanarPose(values[a], values[b], yaw)
