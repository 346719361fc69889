"""Benchmark section: payload compensation (issue 40).

- Identification: ``fit_payload`` on made-up recordings of a tool turned by
  ±0.3 rad about each axis (Mini45 resolution as noise on every axis, a
  constant bias), with and without contact pushes: the mass and centre of
  mass errors.
- Classification: the vertical-plane corner (plane zx, gravity in the task
  plane) with a 1 kg payload turned by ±0.05 rad, noise at epsilon / 1.2.
  Without compensation the user tared once at the start orientation (a
  constant offset); with it, the payload and bias come from the fit of an
  identification recording. The share of no-contact samples that read free
  (uninformative), and of pushed samples that do not.
- Cost: ``Estimator.in_plane`` with and without a payload (the Python path's
  per-sample work), and ``Payload.reading`` (the pose thread's, per pose).
"""

from __future__ import annotations

from pathlib import Path
import timeit

import numpy as np

from contact_state_estimator.estimation.estimator import Estimator, build_config
from contact_state_estimator.estimation.payload import Payload
from contact_state_estimator.estimation.payload_fit import fit_payload
from contact_state_estimator.estimation.payload_recording import turning_payload
from contact_state_estimator.tasks.sequences import MINI45_EPS

ROOT = Path(__file__).resolve().parents[1]
TASK = str(ROOT / 'config' / 'tasks' / 'block_in_corner.yaml')
NOISE = (MINI45_EPS[0],) * 3 + (MINI45_EPS[2],) * 3
BIAS = (0.4, -1.1, 2.5, 0.03, -0.02, 0.011)
TRUTH = Payload(1.0, (0.012, -0.008, 0.06), (0.0, 0.0, -9.81), 'pose', (0, 0, 0, 1), 'zx', 0.0)


def _identification(seeds: int) -> list[str]:
    lines = ['| recording | mass error | centre of mass error | residual fx / tx (RMS) | dropped / pushed |',
             '|---|---|---|---|---|']
    for pushes in (0, 6):
        for seed in range(seeds):
            rec = turning_payload(TRUTH, BIAS, NOISE, seconds=10.0, pushes=pushes, seed=seed)
            fit = fit_payload(rec.force, rec.torque, TRUTH.gravity_in_sensor(rec.orientation))
            error = np.linalg.norm(np.subtract(fit.centre_of_mass, TRUTH.centre_of_mass))
            lines.append(f'| ±0.3 rad, {pushes} pushes, seed {seed} | {100 * abs(fit.mass - TRUTH.mass):.3f} % | '
                         f'{1e3 * error:.4f} mm | {fit.residual[0]:.3g} N / {fit.residual[3]:.3g} N·m | '
                         f'{fit.dropped} / {int(rec.pushed.sum())} |')
    return lines


def _classification(seeds: int) -> list[str]:
    lines = ['| run | no-contact samples free, tared once | free, compensated | pushes read as contact, '
             'compensated |', '|---|---|---|---|']
    eps = {'epsilon.fx': MINI45_EPS[0], 'epsilon.fy': MINI45_EPS[1], 'epsilon.tau': MINI45_EPS[2]}
    for seed in range(seeds):
        ident = turning_payload(TRUTH, BIAS, NOISE, seconds=10.0, seed=100 + seed)
        fit = fit_payload(ident.force, ident.torque, TRUTH.gravity_in_sensor(ident.orientation))
        noise = tuple(n / 1.2 for n in NOISE)
        rec = turning_payload(TRUTH, BIAS, noise, seconds=10.0, amplitude=0.05, pushes=8, seed=200 + seed)
        rest = TRUTH.readings(rec.orientation[:1])[0] + np.array(BIAS)   # a tare at the start: a constant offset
        tared = Estimator(build_config({'task_file': TASK, 'plane': 'zx', **eps, 'bias.force': list(rest[:3]),
                                        'bias.torque': list(rest[3:])}))
        compensated = Estimator(build_config({
            'task_file': TASK, 'plane': 'zx', **eps, 'bias.force': list(fit.bias_force),
            'bias.torque': list(fit.bias_torque), 'payload.mass': fit.mass,
            'payload.centre_of_mass': list(fit.centre_of_mass)}))
        plain = tared.classify(rec.force, rec.torque).uninformative
        comp = compensated.classify(rec.force, rec.torque,
                                    payload=compensated.payload_rows(rec.orientation)).uninformative
        quiet = ~rec.pushed
        lines.append(f'| seed {seed} | {100 * plain[quiet].mean():.1f} % | {100 * comp[quiet].mean():.2f} % | '
                     f'{100 * (~comp[rec.pushed]).mean():.1f} % of {int(rec.pushed.sum())} |')
    return lines


def _cost(quick: bool) -> list[str]:
    number = 20_000 if quick else 200_000
    values = [0.1, -0.2, 9.7, 0.01, 0.02, -0.003]
    off = Estimator(build_config({'task_file': TASK, 'plane': 'zx'}))
    on = Estimator(build_config({'task_file': TASK, 'plane': 'zx', 'payload.mass': 1.0,
                                 'payload.centre_of_mass': [0.01, 0.0, 0.05]}))
    on.set_orientation([0.01, 0.02, 0.03, 1.0])
    rows = []
    for name, estimator in (('without a payload', off), ('with a payload', on)):
        best = min(timeit.repeat(lambda e=estimator: e.in_plane(values, ''), number=number, repeat=5)) / number
        rows.append((name, best))
    reading = min(timeit.repeat(lambda: TRUTH.reading((0.01, 0.02, 0.03, 1.0)), number=number // 4,
                                repeat=5)) / (number // 4)
    lines = ['| work | µs |', '|---|---|']
    lines += [f'| `Estimator.in_plane`, {name} | {1e6 * t:.3f} |' for name, t in rows]
    lines.append(f'| difference (the compensation, per sample, Python path) | {1e6 * (rows[1][1] - rows[0][1]):.3f} |')
    lines.append(f'| `Payload.reading` (the pose thread, per pose) | {1e6 * reading:.2f} |')
    return lines


def section_payload(quick: bool) -> list[str]:
    """The section's lines (markdown)."""
    seeds = 1 if quick else 3
    return ['## 8. Payload compensation', '',
            'Identification (`fit_payload`; a 1 kg tool, centre of mass [12, -8, 60] mm, turned by ±0.3 rad about '
            'each axis for 10 s at 500 Hz; noise uniform within the Mini45 resolution on each axis):', '',
            *_identification(seeds), '',
            'Classification on the vertical-plane corner (plane zx), the payload turned by ±0.05 rad, noise within '
            'epsilon / 1.2, 8 pushes of 2 N; compensated with the payload and bias fitted from a separate '
            'identification recording:', '',
            *_classification(seeds), '',
            'Cost (best of 5, this machine): the compiled loop adds three loads and subtractions per message '
            '(`pose_f[slot, 1:]`), the Python path:', '', *_cost(quick)]
