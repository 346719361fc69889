"""Identify the payload (mass, centre of mass) and the sensor's bias from readings without contact.

At rest, a reading at an orientation whose gravity in the sensor frame is
``g`` is ``f = m g + b_f`` and ``t = h x g + b_t`` with ``h = m c``: linear in
the unknowns. The force rows give ``(m, b_f)`` and the torque rows
``(h, b_t)``, each by linear least squares (numpy's ``lstsq``).

Identifiable only when the orientations turn gravity enough: ``m`` apart
from ``b_f`` needs ``g`` to change at all, and ``c`` needs the changes of
``g`` to span two directions (turns about two axes). Both spans are the
singular values of the centred gravity directions, in radians (RMS); below
:data:`MIN_SPAN` the fit is refused with that reason.

Trimming drops the samples whose residual on any axis is more than
:data:`TRIM` robust standard deviations (a touch, a bump, an outlier) and
fits again, until the kept set stays the same.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from ..errors import TaskError
from ..geometry.cones import FloatArray

#: Least spread of the gravity directions (rad, RMS) for the mass (the first) and the centre of mass (the second).
MIN_SPAN = 0.02
#: Samples whose residual on an axis is more than this many robust (MAD) standard deviations from the median are
#: dropped, and the rest fitted again, for at most ROUNDS rounds (4: a Gaussian inlier is dropped once in 16,000;
#: uniform noise spans 1.35 of them).
TRIM = 4.0
ROUNDS = 20
#: Fewest samples to fit.
MIN_SAMPLES = 20
AXES = ('fx', 'fy', 'fz', 'tx', 'ty', 'tz')


class PayloadFitError(TaskError):
    """Why the payload cannot be identified from these readings."""


@dataclass(frozen=True)
class PayloadFit:
    """The identified payload and bias, and how well the model fits."""

    mass: float
    centre_of_mass: tuple[float, float, float]
    bias_force: tuple[float, float, float]
    bias_torque: tuple[float, float, float]
    residual: tuple[float, ...]      #: RMS residual per axis (fx, fy, fz: N; tx, ty, tz: N*m)
    condition: tuple[float, float]   #: condition numbers of the force and the torque systems (columns scaled)
    span: tuple[float, float, float]  #: the gravity directions' spread (rad, RMS), largest first
    samples: int
    dropped: int                     #: samples trimmed as outliers

    def lines(self) -> list[str]:
        """The report, one fact a line."""
        c = ', '.join(f'{v:.6g}' for v in self.centre_of_mass)
        return [f'mass {self.mass:.6g} kg, centre of mass [{c}] m (sensor frame)',
                'bias.force  ' + ', '.join(f'{v:.6g}' for v in self.bias_force) + ' N',
                'bias.torque ' + ', '.join(f'{v:.6g}' for v in self.bias_torque) + ' N*m',
                'residual (RMS) ' + ', '.join(f'{a} {r:.3g}' for a, r in zip(AXES, self.residual)) +
                ' (N, N*m)',
                f'conditioning: force system {self.condition[0]:.3g}, torque system {self.condition[1]:.3g}; '
                'gravity directions spread ' + ', '.join(f'{s:.3g}' for s in self.span) + ' rad (RMS)',
                f'{self.samples} samples used, {self.dropped} dropped as outliers']


def _scaled_condition(a: FloatArray) -> float:
    norms = np.linalg.norm(a, axis=0)
    s = np.linalg.svd(a / np.where(norms > 0, norms, 1.0), compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else math.inf


def _systems(force: FloatArray, torque: FloatArray, g: FloatArray) -> tuple[FloatArray, ...]:
    n = len(g)
    eye = np.tile(np.eye(3), (n, 1))
    a_f = np.hstack([g.reshape(-1, 1), eye])                       # (3n, 4): m, b_f
    gx, gy, gz = g[:, 0], g[:, 1], g[:, 2]
    zero = np.zeros(n)
    cross = np.stack([np.stack([zero, gz, -gy], axis=1),          # h x g = -[g]x h, row by row
                      np.stack([-gz, zero, gx], axis=1),
                      np.stack([gy, -gx, zero], axis=1)], axis=1).reshape(-1, 3)
    a_t = np.hstack([cross, eye])                                 # (3n, 6): h, b_t
    return a_f, force.reshape(-1), a_t, torque.reshape(-1)


def _residual(force: FloatArray, torque: FloatArray, g: FloatArray, u_f: FloatArray, u_t: FloatArray) -> FloatArray:
    a_f, y_f, a_t, y_t = _systems(force, torque, g)
    return np.hstack([(y_f - a_f @ u_f).reshape(-1, 3), (y_t - a_t @ u_t).reshape(-1, 3)])


def _solve(force: FloatArray, torque: FloatArray, g: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    a_f, y_f, a_t, y_t = _systems(force, torque, g)
    u_f = np.asarray(np.linalg.lstsq(a_f, y_f, rcond=None)[0], dtype=np.float64)
    u_t = np.asarray(np.linalg.lstsq(a_t, y_t, rcond=None)[0], dtype=np.float64)
    return u_f, u_t, _residual(force, torque, g, u_f, u_t)


def fit_payload(force: FloatArray, torque: FloatArray, gravity: FloatArray) -> PayloadFit:
    """The payload and bias from raw readings (N, 3) each and gravity in the sensor frame (N, 3) at each."""
    f = np.asarray(force, dtype=np.float64).reshape(-1, 3)
    t = np.asarray(torque, dtype=np.float64).reshape(-1, 3)
    g = np.asarray(gravity, dtype=np.float64).reshape(-1, 3)
    keep = np.isfinite(f).all(axis=1) & np.isfinite(t).all(axis=1) & np.isfinite(g).all(axis=1)
    f, t, g = f[keep], t[keep], g[keep]
    if len(g) < MIN_SAMPLES:
        raise PayloadFitError(f'only {len(g)} usable samples with a pose; need at least {MIN_SAMPLES}')
    size = np.linalg.norm(g, axis=1)
    if not (size > 0).all():
        raise PayloadFitError('gravity is zero in the sensor frame: set the gravity parameter')
    directions = g / size[:, None]
    spread = np.linalg.svd(directions - directions.mean(axis=0), compute_uv=False) / math.sqrt(len(g))
    span = (float(spread[0]), float(spread[1]), float(spread[2]))
    if span[0] < MIN_SPAN:
        raise PayloadFitError(
            f'the orientations span too little to identify the mass: gravity turns by {span[0]:.3g} rad (RMS) in '
            f'the sensor frame, less than {MIN_SPAN:g}; record the tool turned through a few tenths of a radian')
    if span[1] < MIN_SPAN:
        raise PayloadFitError(
            f'the orientations span too little to identify the centre of mass: gravity turns about one axis only '
            f'({span[0]:.3g} rad RMS, {span[1]:.3g} about a second, less than {MIN_SPAN:g}); record turns about '
            'two different axes')
    keep = np.ones(len(g), dtype=bool)
    u_f, u_t, residual = _solve(f, t, g)
    for _ in range(ROUNDS):   # drop what fits worst, refit, until the kept set stays the same
        scale = 1.4826 * np.median(np.abs(residual[keep] - np.median(residual[keep], axis=0)), axis=0)
        inlier = (np.abs(residual - np.median(residual[keep], axis=0)) <= TRIM * np.maximum(scale, 1e-12)).all(axis=1)
        if np.array_equal(inlier, keep) or inlier.sum() < MIN_SAMPLES:
            break
        keep = inlier
        u_f, u_t, _ = _solve(f[keep], t[keep], g[keep])
        residual = _residual(f, t, g, u_f, u_t)
    dropped = int((~keep).sum())
    f, t, g, residual = f[keep], t[keep], g[keep], residual[keep]
    mass = float(u_f[0])
    if not mass > 0:
        raise PayloadFitError(f'the fitted mass is {mass:.4g} kg: not a payload (is gravity the right way round, '
                              'or does the sensor report the force with the opposite sign?)')
    centre = u_t[:3] / mass
    a_f, _, a_t, _ = _systems(f, t, g)
    return PayloadFit(mass, (float(centre[0]), float(centre[1]), float(centre[2])),
                      (float(u_f[1]), float(u_f[2]), float(u_f[3])), (float(u_t[3]), float(u_t[4]), float(u_t[5])),
                      tuple(float(v) for v in np.sqrt((residual ** 2).mean(axis=0))),
                      (_scaled_condition(a_f), _scaled_condition(a_t)), span, len(g), dropped)
