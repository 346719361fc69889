"""The held tool's weight in the sensor frame: what the sensor reads of it, to subtract from each reading.

Frames (docs/payload.md draws them):

- **W**, the frame of the ``pose`` messages (the static parts' frame). The
  ``gravity`` parameter is the gravity vector in W (default ``[0, 0, -9.81]``).
- **P**, the moving part's frame, whose orientation in W is the pose's
  quaternion ``q``. The task plane is P's plane named by ``plane``: for
  ``xy`` the task axes are P's x and y and the plane's normal is P's z;
  ``yz`` and ``zx`` are the cyclic permutations.
- **S**, the sensor's frame: in P it is turned by ``sensor_pose``'s yaw
  about the plane's normal (``v_P = R_PS v_S``).

So ``R_WS = R(q) R_PS`` and gravity in the sensor frame is
``g_S = R_WS^T g_W``. A payload of mass ``m`` with its centre of mass at
``c`` (m, in S) loads the sensor with the force ``m g_S`` and, about the
sensor's origin, the torque ``c x (m g_S)``: that is what the sensor reads
of it, at rest, and what :meth:`Payload.reading` returns as
``(fx, fy, fz, tx, ty, tz)``. It is subtracted from the raw reading before
the bias, the plane, the sign and the sensor pose.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Mapping, Sequence

import numpy as np

from ..geometry.cones import FloatArray
from .poses import Matrix
from .sensor import PLANES

#: Where the payload's orientation comes from.
FROM_POSE, FIXED = 'pose', 'fixed'
SOURCES = (FROM_POSE, FIXED)
#: The reading of no payload.
NOTHING = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
Six = tuple[float, float, float, float, float, float]


def sensor_in_part(plane: str, yaw: float) -> Matrix:
    """``R_PS``: the sensor's axes in the moving part's, turned by ``yaw`` about the plane's normal."""
    a, b, n = PLANES[plane]
    c, s = math.cos(yaw), math.sin(yaw)
    rows = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    rows[a][a], rows[a][b], rows[b][a], rows[b][b], rows[n][n] = c, -s, s, c, 1.0
    return (tuple(rows[0]), tuple(rows[1]), tuple(rows[2]))   # type: ignore[return-value]




@dataclass(frozen=True)
class Payload:
    """The payload's parameters, and its reading for an orientation."""

    mass: float = 0.0                                              #: kg; 0: no compensation
    centre_of_mass: tuple[float, float, float] = (0.0, 0.0, 0.0)   #: m, in the sensor frame
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)        #: m/s^2, in the pose frame W
    source: str = FROM_POSE                                        #: 'pose' or 'fixed'
    fixed_orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)   #: (x, y, z, w) of P in W
    plane: str = 'xy'
    sensor_yaw: float = 0.0
    _sensor_in_part: Matrix = field(init=False, repr=False, compare=False, default=((1.0, 0.0, 0.0),) * 3)

    @property
    def active(self) -> bool:
        """Whether anything is subtracted at all."""
        return self.mass > 0.0

    @property
    def from_pose(self) -> bool:
        """Whether the orientation is the pose stream's (else fixed, or nothing to subtract)."""
        return self.active and self.source == FROM_POSE

    def reading(self, orientation: Sequence[float]) -> Six | None:
        """What the sensor reads of the payload with the part at quaternion ``orientation`` (x, y, z, w).

        None for a quaternion that is not usable (not finite, or of zero length).
        """
        if not self.active:
            return NOTHING
        qx, qy, qz, qw = orientation   # (plain floats from the pose thread; numpy's work too)
        scale = max(abs(qx), abs(qy), abs(qz), abs(qw))   # scaled first: components of 1e200 do not overflow
        if not (math.isfinite(scale) and scale > 0.0):
            return None
        qx, qy, qz, qw = qx / scale, qy / scale, qz / scale, qw / scale
        n2 = qx * qx + qy * qy + qz * qz + qw * qw
        if n2 * scale * scale < 1e-18:
            return None
        # v = R(q)^T g (gravity in the part's axes), R(q) the rotation of the unit quaternion q / |q|
        gx, gy, gz = self.gravity
        k = 2.0 / n2
        vx = (1 - k * (qy * qy + qz * qz)) * gx + k * (qx * qy + qz * qw) * gy + k * (qx * qz - qy * qw) * gz
        vy = k * (qx * qy - qz * qw) * gx + (1 - k * (qx * qx + qz * qz)) * gy + k * (qy * qz + qx * qw) * gz
        vz = k * (qx * qz + qy * qw) * gx + k * (qy * qz - qx * qw) * gy + (1 - k * (qx * qx + qy * qy)) * gz
        # g_S = R_PS^T v, times the mass: the force; then the torque c x f
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self._sensor_in_part
        m = self.mass
        fx = m * (r00 * vx + r10 * vy + r20 * vz)
        fy = m * (r01 * vx + r11 * vy + r21 * vz)
        fz = m * (r02 * vx + r12 * vy + r22 * vz)
        cx, cy, cz = self.centre_of_mass
        return fx, fy, fz, cy * fz - cz * fy, cz * fx - cx * fz, cx * fy - cy * fx

    def __post_init__(self) -> None:
        object.__setattr__(self, '_sensor_in_part', sensor_in_part(self.plane, self.sensor_yaw))   # (frozen)

    def gravity_in_sensor(self, orientations: FloatArray) -> FloatArray:
        """``g_S`` (N, 3) for quaternions (N, 4) (x, y, z, w): NaN rows where a quaternion is not usable."""
        return gravity_in_sensor(orientations, self.gravity, self.plane, self.sensor_yaw)

    def readings(self, orientations: FloatArray) -> FloatArray:
        """:meth:`reading` for quaternions (N, 4): (N, 6), NaN rows where a quaternion is not usable."""
        force = self.mass * self.gravity_in_sensor(orientations)
        return np.hstack([force, np.cross(np.asarray(self.centre_of_mass), force)])

    def fixed_reading(self) -> Six | None:
        """The reading with the fixed orientation (``source: fixed``), or None for the pose source."""
        if not self.active:
            return NOTHING
        if self.source != FIXED:
            return None
        return self.reading(self.fixed_orientation)

    def describe(self, orientation_known: bool) -> str:
        """The diagnostics' line: off, fixed, from the pose, or nothing subtracted yet."""
        if not self.active:
            return 'off (payload.mass 0)'
        what = f'{self.mass:g} kg at {list(self.centre_of_mass)} m'
        if self.source == FIXED:
            return f'{what}, fixed orientation {list(self.fixed_orientation)}'
        if not orientation_known:
            return f'{what}, from pose: no orientation received yet, nothing subtracted'
        return f'{what}, from pose'


def payload_of(values: Mapping[str, object]) -> Payload:
    """The payload of a validated parameter set (the node's, replay's and classify's)."""
    def floats(name: str, default: Sequence[float]) -> tuple[float, ...]:
        return tuple(float(v) for v in values.get(name, default))   # type: ignore[attr-defined]

    pose = floats('sensor_pose', (0.0, 0.0, 0.0))
    c = floats('payload.centre_of_mass', (0.0, 0.0, 0.0))
    g = floats('gravity', (0.0, 0.0, -9.81))
    q = floats('payload.fixed_orientation', (0.0, 0.0, 0.0, 1.0))
    return Payload(float(values.get('payload.mass', 0.0)),   # type: ignore[arg-type]
                   (c[0], c[1], c[2]), (g[0], g[1], g[2]),
                   str(values.get('payload.orientation_source', FROM_POSE)), (q[0], q[1], q[2], q[3]),
                   str(values.get('plane', 'xy')), pose[2])


def gravity_in_sensor(orientations: FloatArray, gravity: Sequence[float], plane: str, yaw: float) -> FloatArray:
    """``g_S = R_WS^T g_W`` (N, 3) for quaternions (N, 4); NaN rows where one is not usable (numpy, offline)."""
    q = np.asarray(orientations, dtype=np.float64).reshape(-1, 4)
    with np.errstate(invalid='ignore', divide='ignore', over='ignore'):
        scale = np.abs(q).max(axis=1, initial=0.0)
        q = q / scale[:, None]
        norm = np.linalg.norm(q, axis=1)
        bad = ~np.isfinite(norm) | (norm * scale < 1e-9)
        q = q / norm[:, None]
    x, y, z, w = q.T
    r = np.empty((len(q), 3, 3))
    r[:, 0] = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=1)
    r[:, 1] = np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=1)
    r[:, 2] = np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=1)
    r_ws = r @ np.array(sensor_in_part(plane, yaw))
    out: FloatArray = np.einsum('nji,j->ni', r_ws, np.asarray(gravity, dtype=np.float64))
    out[bad] = np.nan
    return out


def forward_filled(orientations: FloatArray) -> tuple[FloatArray, np.ndarray]:
    """Each unusable quaternion replaced by the latest usable one before it (as the node keeps it).

    Returns the quaternions and whether each row has a usable one at or before it.
    """
    q = np.asarray(orientations, dtype=np.float64).reshape(-1, 4)
    with np.errstate(invalid='ignore', over='ignore'):
        usable = np.isfinite(q).all(axis=1) & (np.abs(q).max(axis=1, initial=0.0) > 0)
    index = np.where(usable, np.arange(len(q)), -1)
    index = np.maximum.accumulate(index) if len(index) else index
    known = index >= 0
    out = q[np.maximum(index, 0)] if len(q) else q
    return out, known
