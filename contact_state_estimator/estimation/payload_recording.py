"""Made-up recordings of a turning payload, with a known truth: for identification and for the benchmark.

A tool of known mass and centre of mass is turned about each of the three
axes at once (``amplitude`` rad, at three different slow frequencies, from a
base orientation), while the sensor reads its weight, a constant bias and
noise uniform inside the resolution box. Optional pushes add a contact
force in the task plane at the sensor's origin (and its torque about it) for
short spells; the truth says which samples are pushed.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

import numpy as np

from ..geometry.cones import FloatArray
from .payload import Payload
from .sensor import PLANES

#: The turning frequencies (Hz) about x, y and z: incommensurate, so that all orientations mix.
FREQUENCIES = (0.23, 0.31, 0.17)


def _quaternion_product(p: FloatArray, q: FloatArray) -> FloatArray:
    px, py, pz, pw = np.moveaxis(p, -1, 0)
    qx, qy, qz, qw = np.moveaxis(q, -1, 0)
    return np.stack([pw * qx + px * qw + py * qz - pz * qy, pw * qy - px * qz + py * qw + pz * qx,
                     pw * qz + px * qy - py * qx + pz * qw, pw * qw - px * qx - py * qy - pz * qz], axis=-1)


def turned(base: Sequence[float], rotation_vectors: FloatArray) -> FloatArray:
    """Quaternions (N, 4): ``base`` (x, y, z, w) followed by the rotations (N, 3) (axis x angle, in the part)."""
    v = np.asarray(rotation_vectors, dtype=np.float64).reshape(-1, 3)
    angle = np.linalg.norm(v, axis=1)
    half = np.sin(angle / 2) / np.where(angle > 0, angle, 1.0)
    local = np.hstack([v * np.where(angle > 0, half, 0.5)[:, None], np.cos(angle / 2)[:, None]])
    b = np.asarray(base, dtype=np.float64) / np.linalg.norm(base)
    return _quaternion_product(np.broadcast_to(b, local.shape), local)


@dataclass(frozen=True)
class PayloadRecording:
    """Readings of a turning payload, each with the pose's orientation at its time, and the truth."""

    times: FloatArray         #: (N,) s
    force: FloatArray         #: (N, 3) raw, sensor frame
    torque: FloatArray        #: (N, 3)
    orientation: FloatArray   #: (N, 4) the moving part in the pose frame (x, y, z, w)
    pushed: np.ndarray        #: (N,) bool: a contact force is on
    push: FloatArray          #: (N, 3) the planar push (fx, fy, tau) added to the raw plane components


def turning_payload(payload: Payload, bias: Sequence[float], noise: Sequence[float], seconds: float = 12.0,
                    rate: float = 500.0, amplitude: float = 0.3, base: Sequence[float] = (0.0, 0.0, 0.0, 1.0),
                    pushes: int = 0, push_force: float = 2.0, push_seconds: float = 0.3,
                    seed: int = 0) -> PayloadRecording:
    """A recording of ``payload`` turned by ``amplitude`` rad about each axis.

    ``bias``: the sensor's constant offset (6); ``noise``: half-widths (6) of
    the uniform noise on each raw axis; ``pushes``: that many spells of a
    contact force of ``push_force`` N (in a random in-plane direction, with
    the torque of a contact point 2 cm from the sensor's origin).
    """
    rng = np.random.default_rng(seed)
    n = int(round(seconds * rate))
    times = np.arange(n) / rate
    phase = rng.uniform(0, 2 * math.pi, 3)
    vectors = amplitude * np.sin(2 * math.pi * np.outer(times, FREQUENCIES) + phase)
    orientation = turned(base, vectors)
    reading = payload.readings(orientation)
    reading += np.asarray(bias, dtype=np.float64)
    reading += rng.uniform(-1.0, 1.0, (n, 6)) * np.asarray(noise, dtype=np.float64)
    pushed = np.zeros(n, dtype=bool)
    push = np.zeros((n, 3))
    a, b, normal = PLANES[payload.plane]
    for _ in range(pushes):
        start = int(rng.integers(0, max(1, n - int(push_seconds * rate))))
        stop = min(n, start + int(push_seconds * rate))
        angle = rng.uniform(0, 2 * math.pi)
        fa, fb = push_force * math.cos(angle), push_force * math.sin(angle)
        lever = rng.uniform(-0.02, 0.02, 2)
        tau = lever[0] * fb - lever[1] * fa
        pushed[start:stop] = True
        push[start:stop] = (fa, fb, tau)
        reading[start:stop, a] += fa
        reading[start:stop, b] += fb
        reading[start:stop, 3 + normal] += tau
    return PayloadRecording(times, reading[:, :3].copy(), reading[:, 3:].copy(), orientation, pushed, push)
