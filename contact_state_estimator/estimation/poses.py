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

from ..tasks.configuration import PlanarPose

Matrix = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]


def unit_quaternion(orientation: Sequence[float]) -> tuple[float, float, float, float] | None:
    """(x, y, z, w) normalised, or None for a quaternion that is not finite or of (near) zero length.

    Scaled by its largest component first, so that components of 1e200 do not overflow the norm.
    """
    values = [float(v) for v in orientation]
    if len(values) != 4 or not all(math.isfinite(v) for v in values):
        return None
    scale = max(abs(v) for v in values)
    if scale == 0.0:
        return None
    qx, qy, qz, qw = (v / scale for v in values)
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if norm * scale < 1e-9:
        return None
    return qx / norm, qy / norm, qz / norm, qw / norm


def rotation_matrix(q: tuple[float, float, float, float]) -> Matrix:
    """The rotation of a unit quaternion (x, y, z, w), rows of plain floats (cheaper than numpy for one)."""
    qx, qy, qz, qw = q
    return ((1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)),
            (2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)),
            (2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)))


def planar_pose(position: Sequence[float], orientation: Sequence[float], plane: str = 'xy') -> PlanarPose | None:
    """The planar pose of a position (x, y, z) and quaternion (x, y, z, w); None if not usable.

    Not usable: a non-finite number, or a quaternion of (near) zero length.  The yaw is
    ``atan2(R[b][a], R[a][a])`` of the rotation matrix ``R``, from entries written as quadratic forms of the
    quaternion: their ratio does not need it normalised (a pose per millisecond, in plain floats).
    """
    x, y, z = float(position[0]), float(position[1]), float(position[2])
    qx, qy, qz, qw = float(orientation[0]), float(orientation[1]), float(orientation[2]), float(orientation[3])
    scale = max(abs(qx), abs(qy), abs(qz), abs(qw))   # scaled first: components of 1e200 do not overflow
    if not (math.isfinite(x + y + z) and math.isfinite(scale)) or not scale > 0.0 or \
            not all(math.isfinite(v) for v in (x, y, z)):
        return None
    qx, qy, qz, qw = qx / scale, qy / scale, qz / scale, qw / scale
    if qx * qx + qy * qy + qz * qz + qw * qw < (1e-9 / scale) ** 2:
        return None
    if plane == 'xy':
        return PlanarPose(x, y, math.atan2(2 * (qx * qy + qz * qw), qw * qw + qx * qx - qy * qy - qz * qz))
    if plane == 'yz':
        return PlanarPose(y, z, math.atan2(2 * (qy * qz + qx * qw), qw * qw - qx * qx + qy * qy - qz * qz))
    return PlanarPose(z, x, math.atan2(2 * (qx * qz + qy * qw), qw * qw - qx * qx - qy * qy + qz * qz))
