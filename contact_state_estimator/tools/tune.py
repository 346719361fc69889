"""``contact_state_tune``: choose epsilon for a sensor from recordings.

- ``estimate``: from a no-contact recording (bag or CSV), the offset, noise
  and drift of each planar axis, and a proposed epsilon written as a params
  file the node accepts.
- ``sweep``: from a bag and labelled intervals, the miss rate and the
  ambiguity for a range of epsilon scale factors; it recommends the smallest
  factor with no misses.
- ``payload``: from a bag of wrenches and poses without contact, at several
  orientations, the payload's mass and centre of mass and the sensor's bias
  (linear least squares), written as a params file the node accepts.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, replace
import math
from pathlib import Path
import sys
from typing import Any, Sequence, TextIO

import numpy as np
import yaml

from ..errors import TaskError
from ..estimation.estimator import OK, Estimator, EstimatorConfig, build_config
from ..estimation.noise import AXES, UNITS, axis_noise, signal_warnings
from ..estimation.parameters import validate_value
from ..estimation.payload import payload_of
from ..estimation.payload_fit import fit_payload
from ..estimation.sensor import PLANES, SensorModel
from ..geometry.cones import FloatArray
from ..io.bags import WrenchBag, read_poses
from ..io.textfiles import csv_records, open_text, write_text
from . import ACCEPT_PARTIAL, check_picture_path, checked_params_file, describe, exit_code

#: The time base of bags, everywhere in the tools: the timeline, estimate windows, sweep labels.
BAG_TIME_BASE = "the first message's header stamp (log-time order)"
#: The planar components a CSV may give (in the sensor axes, sign applied), or all six raw ones.
RAW_COLUMNS = ('force_x', 'force_y', 'force_z', 'torque_x', 'torque_y', 'torque_z')


@dataclass
class Recording:
    """Raw readings (sensor frame) with their times in seconds from the earliest one."""

    times: FloatArray     #: (n,) sorted
    force: FloatArray     #: (n, 3)
    torque: FloatArray    #: (n, 3)
    time_base: str        #: what the times count from



def _sorted(times: FloatArray, force: FloatArray, torque: FloatArray, base: str,
            origin: float | None = None) -> Recording:
    """Sorted by time; times count from ``origin`` (default: the smallest)."""
    order = np.argsort(times, kind='stable')
    times = times[order]
    if origin is None:
        origin = float(times[0]) if len(times) else 0.0
    return Recording(times - origin, force[order], torque[order], base)


def read_csv_recording(source: str, sensor: SensorModel) -> Recording:
    """A CSV of fx,fy,tau (planar, sensor axes, sign applied) or the six raw columns, with an optional t."""
    with open_text(source, 'CSV recording') as (handle, name):
        header, records = csv_records(handle, name)
        six = all(c in header for c in RAW_COLUMNS)
        columns = RAW_COLUMNS if six else AXES
        if not six and any(c not in header for c in AXES):
            raise TaskError(f'{name}: header {header} needs columns fx,fy,tau (or {",".join(RAW_COLUMNS)}), '
                            'and optionally t (seconds)')
        has_t = 't' in header
        rows = []
        for k, (line, row) in enumerate(records):
            try:
                values = [float(row[c] or 'nan') for c in columns]
                stamp = float(row['t'] or 'nan') if has_t else float(k)
            except (TypeError, ValueError):
                raise TaskError(f'{name}: line {line}: not a number in {dict(row)}') from None
            if not np.isfinite(stamp):
                raise TaskError(f'{name}: line {line}: t is not a finite number ({row["t"]!r})')
            rows.append([stamp, *values])
    data = np.array(rows, dtype=np.float64).reshape(-1, 1 + len(columns))
    if six:
        force, torque = data[:, 1:4], data[:, 4:7]
    else:   # planar values back to the raw components the plane reads (the others are zero)
        a, b, n = PLANES[sensor.plane]
        force, torque = np.zeros((len(data), 3)), np.zeros((len(data), 3))
        force[:, a], force[:, b], torque[:, n] = (data[:, 1:4] * sensor.reaction_sign).T
    base = 'the smallest t (s)' if has_t else 'the first row (t = row index)'
    return _sorted(data[:, 0], force, torque, base)


def read_recording(source: str, topic: str | None, sensor: SensorModel, accept_partial: bool = False) -> Recording:
    """A bag's or a CSV's readings; bag times are header stamps."""
    if Path(source).suffix.lower() == '.csv':
        return read_csv_recording(source, sensor)
    times, forces, torques = [], [], []
    with WrenchBag(source, topic, accept_partial=accept_partial) as bag:
        for chunk in bag.chunks():
            times.append(chunk.stamp)
            forces.append(chunk.force)
            torques.append(chunk.torque)
    if not times:
        return Recording(np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)), BAG_TIME_BASE)
    stamps = np.concatenate(times)
    return _sorted(stamps - stamps[0], np.vstack(forces), np.vstack(torques), BAG_TIME_BASE, origin=0.0)


def _sensor_settings(args: argparse.Namespace, values: dict[str, Any]) -> SensorModel:
    plane = args.plane if args.plane is not None else values.get('plane', 'xy')
    sign = args.reaction_sign if args.reaction_sign is not None else values.get('reaction_sign', 1)
    for name, value in (('plane', plane), ('reaction_sign', sign)):
        reason = validate_value(name, value)
        if reason:
            raise TaskError(reason)
    return SensorModel(plane=str(plane), reaction_sign=int(sign))


def estimate(args: argparse.Namespace, out: TextIO) -> int:
    """The ``estimate`` command: the report to standard error, the params file to -o or standard output."""
    values = checked_params_file(args.params_file) if args.params_file else {}
    sensor = _sensor_settings(args, values)
    if not 0 < args.quantile <= 1:
        raise TaskError(f'--quantile must be in (0, 1], got {args.quantile}')
    if not math.isfinite(args.margin) or args.margin <= 0:
        raise TaskError(f'--margin must be finite and > 0, got {args.margin}')
    rec = read_recording(args.source, args.topic, sensor, args.accept_partial)
    finite = np.isfinite(rec.force).all(axis=1) & np.isfinite(rec.torque).all(axis=1)
    start = args.start if args.start is not None else -math.inf
    end = args.end if args.end is not None else math.inf
    keep = finite & (rec.times >= start) & (rec.times <= end)
    times, force, torque = rec.times[keep], rec.force[keep], rec.torque[keep]
    if len(times) < 10:
        raise TaskError(f'{args.source}: only {len(times)} usable samples in the window; need at least 10 '
                        f'(times count from {rec.time_base})')
    bias_force = np.median(force, axis=0)
    bias_torque = np.median(torque, axis=0)
    planar = sensor.planar(force - bias_force, torque - bias_torque)
    noise = [axis_noise(times, planar[:, k], args.quantile) for k in range(3)]
    eps = [n.proposal(args.margin) for n in noise]
    for axis, value in zip(AXES, eps):
        reason = validate_value(f'epsilon.{axis}', value)
        if reason:
            raise TaskError(f'{args.source}: the proposed epsilon is not usable ({reason}): is this a '
                            'recording of a resting sensor?')
    for name, bias in (('bias.force', bias_force), ('bias.torque', bias_torque)):
        reason = validate_value(name, bias.tolist())
        if reason:
            raise TaskError(f'{args.source}: the offset is not usable as a bias ({reason})')
    resolution = tuple(float(values[f'epsilon.{a}']) for a in AXES) if all(
        f'epsilon.{a}' in values for a in AXES) else None
    report = [f'{args.source}: {len(times)} samples over {np.ptp(times):.3f} s (times from {rec.time_base}), '
              f'plane {sensor.plane}, reaction sign {sensor.reaction_sign}',
              f'{"axis":5} {"noise q" + format(args.quantile, "g"):>12} {"max dev":>12} {"drift":>12} '
              f'{"epsilon":>12}']
    report += [f'{a:5} {n.noise:12.6g} {n.max_dev:12.6g} {n.drift:12.6g} {e:12.6g}  {u}'
               for a, u, n, e in zip(AXES, UNITS, noise, eps)]
    report.append('bias.force  ' + ', '.join(f'{v:.6g}' for v in bias_force) + ' N (median, sensor frame)')
    report.append('bias.torque ' + ', '.join(f'{v:.6g}' for v in bias_torque) + ' N*m')
    warnings = signal_warnings(noise, resolution)
    report += [f'warning: {w}' for w in warnings]
    if warnings:
        report.append('warning: this does not look like a recording of a resting sensor; the proposal '
                      'would be far too wide. Record with nothing touching the part.')
    print('\n'.join(report), file=sys.stderr)
    params = {'/**': {'ros__parameters': {
        'epsilon': {a: float(e) for a, e in zip(AXES, eps)},
        'bias': {'force': [float(v) for v in bias_force], 'torque': [float(v) for v in bias_torque]},
        'plane': sensor.plane, 'reaction_sign': sensor.reaction_sign}}}
    text = '\n'.join([
        f'# Proposed by contact_state_tune estimate from {args.source}',
        f'# {len(times)} samples over {np.ptp(times):.3f} s; margin {args.margin:g}; noise = the '
        f'{args.quantile:g} quantile of |deviation from the linear trend|;',
        '# epsilon = margin x (noise + |drift|); bias = the median reading (the node subtracts it).',
        *(f'#   {a}: noise {n.noise:.6g}, max dev {n.max_dev:.6g}, drift {n.drift:.6g} {u}'
          for a, u, n in zip(AXES, UNITS, noise)),
        *(f'# warning: {w}' for w in warnings),
        yaml.safe_dump(params, sort_keys=False, default_flow_style=None)])
    return _write_params(text, args.output, out)


def _write_params(text: str, output: str | None, out: TextIO) -> int:
    """A proposed params file to ``output`` (saying so on standard error), else to ``out``; exit code 0."""
    if output:
        write_text(output, text)
        print(f'wrote {output}', file=sys.stderr)
    else:
        out.write(text)
    return 0


@dataclass(frozen=True)
class Interval:
    """One labelled interval of header-stamp time."""

    start: float
    end: float
    situation: str


def read_labels(path: str, names: list[str]) -> list[Interval]:
    """``start,end,situation`` rows (seconds from the bag's first header stamp), sorted and checked."""
    out: list[Interval] = []
    with open_text(path, 'labels') as (handle, source):
        header, records = csv_records(handle, source)
        if any(c not in header for c in ('start', 'end', 'situation')):
            raise TaskError(f'{path}: header must have start,end,situation, got {header}')
        for line, row in records:
            try:
                start, end = float(row['start'] or 'nan'), float(row['end'] or 'nan')
            except (TypeError, ValueError):
                raise TaskError(f'{path}: line {line}: start and end must be numbers, got {dict(row)}') \
                    from None
            if not (math.isfinite(start) and math.isfinite(end)):
                raise TaskError(f'{path}: line {line}: start and end must be finite, got {dict(row)}')
            if not start < end:
                raise TaskError(f'{path}: line {line}: start {start} must be before end {end}')
            if row['situation'] not in names:
                raise TaskError(f'{path}: line {line}: unknown situation {row["situation"]!r}; '
                                f'known: {names}')
            out.append(Interval(start, end, row['situation']))
    if not out:
        raise TaskError(f'{path}: no labelled intervals')
    out.sort(key=lambda i: i.start)
    for a, b in zip(out, out[1:]):
        if b.start < a.end:
            raise TaskError(f'{path}: intervals {a} and {b} overlap')
    return out


@dataclass
class SweepRow:
    """Totals for one epsilon factor."""

    factor: float
    eps: tuple[float, float, float]
    samples: int = 0
    misses: int = 0
    compatible_total: int = 0

    @property
    def miss_rate(self) -> float:
        """Fraction of labelled samples whose true situation was not compatible."""
        return self.misses / self.samples if self.samples else math.nan

    @property
    def ambiguity(self) -> float:
        """Mean number of compatible situations."""
        return self.compatible_total / self.samples if self.samples else math.nan


def sweep_bag(bag: WrenchBag, config: EstimatorConfig, labels: list[Interval],
              factors: Sequence[float]) -> list[SweepRow]:
    """Miss rate and ambiguity of each factor, streaming the bag once."""
    names = config.task.situation_names
    ex, ey, et = config.eps
    estimators = [Estimator(replace(config, eps=(f * ex, f * ey, f * et))) for f in factors]
    rows = [SweepRow(f, est.config.eps) for f, est in zip(factors, estimators)]
    starts = np.array([i.start for i in labels])
    ends = np.array([i.end for i in labels])
    columns = np.array([names.index(i.situation) for i in labels])
    origin: float | None = None
    for chunk in bag.chunks():
        if origin is None:
            origin = float(chunk.stamp[0])
        t = chunk.stamp - origin   # the tools' time base: seconds from the first message's stamp
        k = np.searchsorted(starts, t, side='right') - 1
        inside = (k >= 0) & (t <= ends[np.clip(k, 0, None)])
        for est, row in zip(estimators, rows):
            batch = est.classify(chunk.force, chunk.torque, chunk.frame_ids)
            use = inside & (batch.status == OK)
            truth = columns[k[use]]
            got = batch.compatible[use]
            row.samples += int(use.sum())
            row.misses += int((~got[np.arange(len(truth)), truth]).sum())
            row.compatible_total += int(got.sum())
    return rows


def sweep_figure(rows: list[SweepRow], title: str, recommended: SweepRow | None) -> Any:
    """Miss rate and ambiguity against the factor (log axis, both y axes from zero), as a Figure."""
    import matplotlib  # noqa: PLC0415
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt  # noqa: PLC0415
    import matplotlib.ticker  # noqa: PLC0415

    fig, ax = plt.subplots(figsize=(7, 4))
    factors = [r.factor for r in rows]
    ax.plot(factors, [100 * r.miss_rate for r in rows], 'o-', color='C3', label='miss rate')
    ax.set_xscale('log')
    ax.set_xticks(factors, labels=[f'{f:g}' for f in factors])
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel('epsilon scale factor (log axis)')
    ax.set_ylabel('miss rate, % (true situation not compatible)', color='C3')
    ax.set_ylim(0, max(100 * max(r.miss_rate for r in rows), 1e-9) * 1.1)
    other = ax.twinx()
    other.plot(factors, [r.ambiguity for r in rows], 's--', color='C0', label='ambiguity')
    other.set_ylabel('mean number of compatible situations', color='C0')
    other.set_ylim(0, max(r.ambiguity for r in rows) * 1.1 or 1.0)
    if recommended is not None:
        ax.axvline(recommended.factor, color='k', ls=':', lw=1.2)
        ax.annotate(f'recommended: {recommended.factor:g}', (recommended.factor, ax.get_ylim()[1] * 0.95),
                    xytext=(4, 0), textcoords='offset points', fontsize=8, va='top')
    ax.set_title(title)
    ax.grid(alpha=0.3, which='both')
    fig.tight_layout()
    return fig


def plot_sweep(rows: list[SweepRow], path: str, title: str, recommended: SweepRow | None = None) -> None:
    """Write :func:`sweep_figure` to ``path``."""
    import matplotlib.pyplot as plt  # noqa: PLC0415

    fig = sweep_figure(rows, title, recommended)
    fig.savefig(path, dpi=100)
    plt.close(fig)


#: A lowest miss rate up to this is taken for outliers (samples no resolution box explains).
OUTLIER_RATE = 0.002


def recommend(rows: list[SweepRow]) -> tuple[SweepRow | None, str]:
    """The recommended row and why.

    The smallest factor with no misses; or, when the misses that no factor
    removes are few enough to be outliers, the smallest factor within half
    the outlier rate of the lowest miss rate.
    """
    best = next((r for r in rows if r.misses == 0), None)
    lowest = min(r.miss_rate for r in rows)
    if best is not None:
        return best, (f'factor {best.factor:g} (epsilon {best.eps[0]:.6g} {best.eps[1]:.6g} {best.eps[2]:.6g}), '
                      f'the smallest with zero misses; ambiguity {best.ambiguity:.3f}')
    if lowest <= OUTLIER_RATE:
        knee = next(r for r in rows if r.miss_rate <= lowest + OUTLIER_RATE / 2)
        return knee, (f'factor {knee.factor:g} (epsilon {knee.eps[0]:.6g} {knee.eps[1]:.6g} {knee.eps[2]:.6g}), '
                      f'the smallest within {OUTLIER_RATE / 2:.2%} of the lowest miss rate ({lowest:.4f}: misses '
                      f'that no factor removes are outliers, not resolution); ambiguity {knee.ambiguity:.3f}')
    return None, (f'none of the factors gives zero misses (best miss rate {lowest:.4f}); try larger factors or '
                  'check the model')


def sweep(args: argparse.Namespace, out: TextIO) -> int:
    """The ``sweep`` command."""
    values: dict[str, Any] = checked_params_file(args.params_file) if args.params_file else {}
    if args.task:
        values['task_file'] = args.task
    if not values.get('task_file'):
        raise TaskError('no task: give --task or a params file with task_file')
    config = build_config(values)
    factors = sorted(set(args.factors))
    if any(not math.isfinite(f) or f <= 0 for f in factors):
        raise TaskError(f'--factors must be finite and > 0, got {" ".join(f"{f:g}" for f in args.factors)}')
    for f in factors:   # every epsilon the sweep tries (and may recommend) must be one the node accepts
        for axis, base in zip(('fx', 'fy', 'tau'), config.eps):
            reason = validate_value(f'epsilon.{axis}', f * base)
            if reason:
                raise TaskError(f'--factors: factor {f:g} gives {reason}')
    if args.plot:
        check_picture_path(args.plot, '--plot')
    labels = read_labels(args.labels, config.task.situation_names)
    with WrenchBag(args.bag, args.topic, accept_partial=args.accept_partial) as bag:
        rows = sweep_bag(bag, config, labels, factors)
    print(f'{"factor":>8} {"eps fx":>10} {"eps fy":>10} {"eps tau":>10} {"samples":>8} {"misses":>7} '
          f'{"miss rate":>10} {"ambiguity":>10}', file=out)
    for r in rows:
        print(f'{r.factor:8.3g} {r.eps[0]:10.4g} {r.eps[1]:10.4g} {r.eps[2]:10.4g} {r.samples:8d} '
              f'{r.misses:7d} {r.miss_rate:10.4f} {r.ambiguity:10.3f}', file=out)
    if rows[0].samples == 0:
        raise TaskError(f'{args.labels}: no sample of {args.bag} falls in a labelled interval')
    recommended, text = recommend(rows)
    print(f'recommendation: {text}', file=out)
    if args.plot:
        plot_sweep(rows, args.plot, f'{Path(args.bag).name}: {config.task.name}', recommended)
    return 0


def payload(args: argparse.Namespace, out: TextIO) -> int:
    """The ``payload`` command: the report to standard error, the params file to -o or standard output."""
    values: dict[str, Any] = checked_params_file(args.params_file) if args.params_file else {}
    if args.plane is not None:
        values['plane'] = args.plane
    for name in ('plane', 'sensor_pose', 'gravity', 'pose_timeout'):
        if name in values:
            reason = validate_value(name, values[name])
            if reason:
                raise TaskError(reason)
    model = payload_of({**values, 'payload.mass': 1.0})   # (the frames and gravity; the mass is what is fitted)
    timeout = float(values.get('pose_timeout', 0.1))
    track = read_poses(args.recording, args.pose_topic, args.accept_partial)
    if not len(track):
        raise TaskError(f'{args.recording}: no pose on {args.pose_topic!r}')
    stamps, force, torque, orientation = [], [], [], []
    with WrenchBag(args.recording, args.wrench_topic, accept_partial=args.accept_partial) as bag:
        for chunk in bag.chunks():
            k = np.searchsorted(track.bag_time, chunk.bag_time, side='right') - 1   # the latest pose logged
            has = k >= 0
            near = np.zeros(len(chunk), dtype=bool)
            near[has] = np.abs(chunk.stamp[has] - track.stamp[k[has]]) <= timeout
            stamps.append(chunk.stamp[near])
            force.append(chunk.force[near])
            torque.append(chunk.torque[near])
            orientation.append(track.orientation[k[near]])
        topic = bag.topic
    times = np.concatenate(stamps) if stamps else np.zeros(0)
    start = args.start if args.start is not None else -math.inf
    end = args.end if args.end is not None else math.inf
    first = float(times.min()) if len(times) else 0.0
    window = (times - first >= start) & (times - first <= end)
    gravity = model.gravity_in_sensor(np.vstack(orientation)[window] if orientation else np.zeros((0, 4)))
    fit = fit_payload(np.vstack(force)[window], np.vstack(torque)[window], gravity)
    for name, value in (('payload.mass', fit.mass), ('payload.centre_of_mass', list(fit.centre_of_mass)),
                        ('bias.force', list(fit.bias_force)), ('bias.torque', list(fit.bias_torque))):
        reason = validate_value(name, value)
        if reason:
            raise TaskError(f'{args.recording}: the fit is not usable ({reason})')
    report = [f'{args.recording} {topic} with {args.pose_topic}: {fit.samples + fit.dropped} samples with a pose '
              f'within pose_timeout ({timeout:g} s), plane {model.plane}, sensor yaw {model.sensor_yaw:g} rad, '
              f'gravity {list(model.gravity)} m/s^2', *fit.lines()]
    print('\n'.join(report), file=sys.stderr)
    params = {'/**': {'ros__parameters': {
        'payload': {'mass': fit.mass, 'centre_of_mass': list(fit.centre_of_mass), 'orientation_source': 'pose'},
        'bias': {'force': list(fit.bias_force), 'torque': list(fit.bias_torque)},
        'plane': model.plane, 'gravity': list(model.gravity)}}}
    text = '\n'.join([f'# Fitted by contact_state_tune payload from {args.recording} ({topic}, {args.pose_topic})',
                      *(f'# {line}' for line in fit.lines()),
                      yaml.safe_dump(params, sort_keys=False, default_flow_style=None)])
    return _write_params(text, args.output, out)


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``contact_state_tune``."""
    parser = argparse.ArgumentParser(prog='contact_state_tune', description=describe(__doc__))
    sub = parser.add_subparsers(dest='command', required=True)
    est = sub.add_parser('estimate', help='noise, offset and drift of a no-contact recording')
    est.add_argument('source', help='bag, or CSV with fx,fy,tau (sensor axes, sign applied) or the six raw '
                     'columns force_x..torque_z, and an optional t (seconds)')
    est.add_argument('--topic', help='WrenchStamped topic of the bag')
    est.add_argument('--accept-partial', action='store_true', help=ACCEPT_PARTIAL)
    est.add_argument('--params-file', help='params file giving plane, reaction_sign (and epsilon, checked '
                     'against the spread)')
    est.add_argument('--plane', help='xy, yz or zx (default from the params file, else xy)')
    est.add_argument('--reaction-sign', type=int, help='1 or -1 (default from the params file, else 1)')
    est.add_argument('--start', type=float,
                     help="window start: s from the first message's header stamp (CSV: the smallest t)")
    est.add_argument('--end', type=float, help='window end, s, same time base')
    est.add_argument('--quantile', type=float, default=1.0,
                     help='noise = this quantile of |deviation from the linear trend| (1: the largest)')
    est.add_argument('--margin', type=float, default=1.2, help='epsilon = margin x (noise + |drift|)')
    est.add_argument('-o', '--output', help='write the proposed params YAML here (default: standard output; '
                     'the report always goes to standard error)')
    sw = sub.add_parser('sweep', help='miss rate and ambiguity against epsilon scale factors')
    sw.add_argument('bag', help='bag with the wrenches')
    sw.add_argument('labels', help="CSV start,end,situation: seconds from the first message's header stamp "
                    "(the time axis of contact_state_replay --plot)")
    sw.add_argument('--task', help='task YAML file (overrides task_file from --params-file)')
    sw.add_argument('--params-file', help='ROS params file for the node (epsilon, sensor_pose, ...)')
    sw.add_argument('--topic', help='WrenchStamped topic of the bag')
    sw.add_argument('--accept-partial', action='store_true', help=ACCEPT_PARTIAL)
    sw.add_argument('--factors', type=float, nargs='+',
                    default=[0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 5.0, 8.0], help='epsilon scale factors')
    sw.add_argument('--plot', help='PNG of miss rate and ambiguity against the factor')
    pay = sub.add_parser('payload', help="the payload's mass and centre of mass, and the bias, from readings "
                         'without contact at several orientations')
    pay.add_argument('recording', help='bag with the wrenches and the poses of the moving part')
    pay.add_argument('--wrench-topic', help='WrenchStamped topic (default: the only one)')
    pay.add_argument('--pose-topic', required=True, help='PoseStamped topic: the orientation at each reading')
    pay.add_argument('--accept-partial', action='store_true', help=ACCEPT_PARTIAL)
    pay.add_argument('--params-file', help='params file giving plane, sensor_pose, gravity and pose_timeout')
    pay.add_argument('--plane', help='xy, yz or zx (default from the params file, else xy)')
    pay.add_argument('--start', type=float, help="window start: s from the first paired wrench's header stamp")
    pay.add_argument('--end', type=float, help='window end, s, same time base')
    pay.add_argument('-o', '--output', help='write the params YAML here (default: standard output; the report '
                     'always goes to standard error)')
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; exit code 2 for a bad input."""
    args = build_parser().parse_args(argv)
    command = {'estimate': estimate, 'sweep': sweep, 'payload': payload}[args.command]
    return exit_code(lambda: command(args, sys.stdout))


if __name__ == '__main__':
    sys.exit(main())
