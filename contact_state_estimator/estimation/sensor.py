"""From a sensor's 6-axis wrench to the task's planar wrench.

- ``plane`` picks the components: ``xy`` is (force.x, force.y, torque.z),
  ``yz`` is (force.y, force.z, torque.x), ``zx`` is (force.z, force.x,
  torque.y).  These are cyclic, so the planar torque keeps its sign
  convention ``tau = a*fb - b*fa``.
- ``reaction_sign`` (+1 or -1) flips all three, for sensors that report the
  force the part exerts rather than the force on the part.
- ``pose = (x, y, yaw)`` places the sensor frame in the task frame.  A
  sensor-frame wrench ``w_s`` is ``w_t = T @ w_s`` in the task frame, with
  the torque moved to O: ``tau_t = tau_s + p x (R f_s)``.

The resolution box is axis-aligned in the sensor's axes, which in the task
frame is a rotated box.  Rather than bound it, the classifier works in the
sensor frame against the domains mapped by ``T^-1`` (:meth:`Task.seen_from`).
That is exact: ``T U`` meets ``G`` iff ``U`` meets ``T^-1 G``.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import ArrayLike

from ..geometry.cones import FloatArray

PLANES: dict[str, tuple[int, int, int]] = {'xy': (0, 1, 2), 'yz': (1, 2, 0), 'zx': (2, 0, 1)}


@dataclass(frozen=True)
class SensorModel:
    """How the sensor's readings map to the task's planar wrench."""

    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    reaction_sign: int = 1
    plane: str = 'xy'

    def planar(self, force: ArrayLike, torque: ArrayLike) -> FloatArray:
        """Planar wrench in the sensor's axes, sign applied; rows of ``(..., 3)`` inputs."""
        a, b, normal = PLANES[self.plane]
        f = np.asarray(force, dtype=np.float64)
        t = np.asarray(torque, dtype=np.float64)
        out = np.stack([f[..., a], f[..., b], t[..., normal]], axis=-1)
        return np.asarray(out * self.reaction_sign)

    @property
    def to_task(self) -> FloatArray:
        """``T`` with ``w_task = T @ w_sensor`` (torque about O)."""
        x, y, yaw = self.pose
        c, s = math.cos(yaw), math.sin(yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [x * s - y * c, x * c + y * s, 1.0]])

    @property
    def is_identity(self) -> bool:
        """True when the sensor frame is the task frame."""
        return self.pose == (0.0, 0.0, 0.0)

    def task_wrench(self, planar: ArrayLike) -> FloatArray:
        """Sensor-frame planar wrenches to the task frame."""
        with np.errstate(over='ignore', invalid='ignore'):
            return np.asarray(np.asarray(planar) @ self.to_task.T)
