"""``contact_state_tune``: choose epsilon for a sensor from recordings.

- ``estimate``: from a no-contact recording (bag or CSV), the offset, noise
  and drift of each planar axis, and a proposed epsilon written as a params
  file the node accepts.
- ``sweep``: from a bag and labelled intervals, the miss rate and the
  ambiguity for a range of epsilon scale factors; it recommends the smallest
  factor with no misses.
"""

from __future__ import annotations

import argparse
import csv
from dataclasses import dataclass, replace
import math
from pathlib import Path
import sys
from typing import Any, Sequence, TextIO

import numpy as np

from ..errors import TaskError
from ..estimation.estimator import OK, Estimator, EstimatorConfig, build_config
from ..estimation.sensor import PLANES, SensorModel
from ..geometry.cones import FloatArray
from ..io.bags import WrenchBag
from ..io.paramsfile import load_params_file
from . import exit_code

AXES = ('fx', 'fy', 'tau')
UNITS = ('N', 'N', 'N*m')


@dataclass(frozen=True)
class AxisNoise:
    """What a no-contact recording says about one axis."""

    offset: float       #: median reading (the bias the node does not remove)
    max_dev: float      #: largest deviation from the offset
    quantile_dev: float  #: the chosen quantile of |deviation|
    drift: float        #: change of the linear trend over the window

    def proposal(self, margin: float, include_offset: bool) -> float:
        """Proposed epsilon: margin x (noise + |drift|), plus |offset| unless removed."""
        value = margin * (self.max_dev + abs(self.drift)) + (abs(self.offset) if include_offset else 0.0)
        return max(value, 1e-12)


def axis_noise(times: FloatArray, values: FloatArray, quantile: float) -> AxisNoise:
    """Offset, noise and drift of one axis."""
    offset = float(np.median(values))
    dev = np.abs(values - offset)
    drift = 0.0
    if len(values) > 2 and np.ptp(times) > 0:
        slope = np.polyfit(times - times[0], values, 1)[0]
        drift = float(slope * np.ptp(times))
    return AxisNoise(offset, float(dev.max()), float(np.quantile(dev, quantile)), drift)


def read_planar(source: str, topic: str | None, sensor: SensorModel) -> tuple[FloatArray, FloatArray]:
    """(times s, planar wrenches (n, 3) in sensor axes) from a bag or a CSV (fx,fy,tau[,t])."""
    path = Path(source)
    if path.suffix == '.csv':
        with open(path, newline='', encoding='utf-8') as handle:
            reader = csv.DictReader(handle)
            header = reader.fieldnames or []
            if any(c not in header for c in AXES):
                raise TaskError(f'{source}: header {header} needs columns fx,fy,tau (and optionally t)')
            rows = []
            for line, row in enumerate(reader, start=2):
                try:
                    rows.append([float(row['t']) if 't' in header else float(line - 2),
                                 *(float(row[c]) for c in AXES)])
                except (TypeError, ValueError):
                    raise TaskError(f'{source}: line {line}: not a number in {row}') from None
        data = np.array(rows, dtype=np.float64).reshape(-1, 4)
        return data[:, 0], data[:, 1:]
    times, planar = [], []
    with WrenchBag(path, topic) as bag:
        for chunk in bag.chunks():
            times.append(chunk.stamp)
            planar.append(sensor.planar(chunk.force, chunk.torque))
    if not times:
        return np.zeros(0), np.zeros((0, 3))
    return np.concatenate(times), np.vstack(planar)


def estimate(args: argparse.Namespace, out: TextIO) -> int:
    """The ``estimate`` command."""
    values = load_params_file(args.params_file) if args.params_file else {}
    plane = args.plane or values.get('plane', 'xy')
    sign = args.reaction_sign if args.reaction_sign is not None else int(values.get('reaction_sign', 1))
    if plane not in PLANES or sign not in (1, -1):
        raise TaskError(f'plane must be one of {sorted(PLANES)} and reaction sign 1 or -1, '
                        f'got {plane}, {sign}')
    if not 0 < args.quantile <= 1 or args.margin <= 0:
        raise TaskError('--quantile must be in (0, 1] and --margin > 0')
    times, planar = read_planar(args.source, args.topic, SensorModel(plane=plane, reaction_sign=sign))
    finite = np.all(np.isfinite(planar), axis=1)
    times, planar = times[finite], planar[finite]
    if len(times):
        rel = times - times[0]
        keep = (rel >= (args.start or 0.0)) & (rel <= (args.end if args.end is not None else math.inf))
        times, planar = times[keep], planar[keep]
    if len(times) < 10:
        raise TaskError(f'{args.source}: only {len(times)} usable samples in the window; need at least 10')
    noise = [axis_noise(times, planar[:, k], args.quantile) for k in range(3)]
    eps = [n.proposal(args.margin, not args.exclude_offset) for n in noise]
    print(f'{args.source}: {len(times)} samples over {np.ptp(times):.3f} s, plane {plane}, '
          f'reaction sign {sign}', file=out)
    print(f'{"axis":5} {"offset":>12} {"max dev":>12} {"q" + str(args.quantile):>12} {"drift":>12} '
          f'{"epsilon":>12}', file=out)
    for axis, unit, n, e in zip(AXES, UNITS, noise, eps):
        print(f'{axis:5} {n.offset:12.6g} {n.max_dev:12.6g} {n.quantile_dev:12.6g} {n.drift:12.6g} '
              f'{e:12.6g}  {unit}', file=out)
        if not args.exclude_offset and abs(n.offset) > 10 * max(n.max_dev, 1e-12):
            print(f'warning: {axis} offset {n.offset:.4g} {unit} is over 10x its noise; epsilon includes it. '
                  'Zero (tare) the sensor before the task and pass --exclude-offset.', file=out)
    lines = [
        f'# Proposed by contact_state_tune estimate from {args.source}',
        f'# {len(times)} samples over {np.ptp(times):.3f} s; margin {args.margin}, quantile {args.quantile};',
        f'# offset {"excluded (sensor tared)" if args.exclude_offset else "included"}.',
        *(f'#   {a}: offset {n.offset:.6g}, max dev {n.max_dev:.6g}, q {n.quantile_dev:.6g}, '
          f'drift {n.drift:.6g} {u}' for a, u, n in zip(AXES, UNITS, noise)),
        '/**:', '  ros__parameters:', '    epsilon:',
        *(f'      {a}: {e!r}' for a, e in zip(AXES, eps)),
        f'    plane: {plane}', f'    reaction_sign: {sign}', '']
    if args.output:
        Path(args.output).write_text('\n'.join(lines), encoding='utf-8')
        print(f'wrote {args.output}', file=out)
    else:
        print('\n'.join(lines), file=out)
    return 0


@dataclass(frozen=True)
class Interval:
    """One labelled interval of header-stamp time."""

    start: float
    end: float
    situation: str


def read_labels(path: str, names: list[str]) -> list[Interval]:
    """``start,end,situation`` rows (seconds, header stamps), sorted and checked."""
    out: list[Interval] = []
    with open(path, newline='', encoding='utf-8') as handle:
        reader = csv.DictReader(handle)
        header = reader.fieldnames or []
        if any(c not in header for c in ('start', 'end', 'situation')):
            raise TaskError(f'{path}: header must have start,end,situation, got {reader.fieldnames}')
        for line, row in enumerate(reader, start=2):
            try:
                start, end = float(row['start']), float(row['end'])
            except (TypeError, ValueError):
                raise TaskError(f'{path}: line {line}: start and end must be numbers, got {row}') from None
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
    for chunk in bag.chunks():
        t = chunk.stamp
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


def plot_sweep(rows: list[SweepRow], path: str, title: str) -> None:
    """Miss rate and ambiguity against the factor."""
    import matplotlib  # noqa: PLC0415
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt  # noqa: PLC0415

    fig, ax = plt.subplots(figsize=(7, 4))
    factors = [r.factor for r in rows]
    ax.plot(factors, [r.miss_rate for r in rows], 'o-', color='C3', label='miss rate')
    ax.set_xlabel('epsilon scale factor')
    ax.set_ylabel('miss rate (true situation not compatible)', color='C3')
    other = ax.twinx()
    other.plot(factors, [r.ambiguity for r in rows], 's--', color='C0', label='ambiguity')
    other.set_ylabel('mean number of compatible situations', color='C0')
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def sweep(args: argparse.Namespace, out: TextIO) -> int:
    """The ``sweep`` command."""
    values: dict[str, Any] = load_params_file(args.params_file) if args.params_file else {}
    if args.task:
        values['task_file'] = args.task
    if not values.get('task_file'):
        raise TaskError('no task: give --task or a params file with task_file')
    config = build_config(values)
    factors = sorted(set(args.factors))
    if any(not math.isfinite(f) or f <= 0 for f in factors):
        raise TaskError(f'--factors must be finite and > 0, got {args.factors}')
    labels = read_labels(args.labels, config.task.situation_names)
    with WrenchBag(args.bag, args.topic) as bag:
        rows = sweep_bag(bag, config, labels, factors)
    print(f'{"factor":>8} {"eps fx":>10} {"eps fy":>10} {"eps tau":>10} {"samples":>8} {"misses":>7} '
          f'{"miss rate":>10} {"ambiguity":>10}', file=out)
    for r in rows:
        print(f'{r.factor:8.3g} {r.eps[0]:10.4g} {r.eps[1]:10.4g} {r.eps[2]:10.4g} {r.samples:8d} '
              f'{r.misses:7d} {r.miss_rate:10.4f} {r.ambiguity:10.3f}', file=out)
    if rows[0].samples == 0:
        raise TaskError(f'{args.labels}: no sample of {args.bag} falls in a labelled interval')
    best = next((r for r in rows if r.misses == 0), None)
    if best is None:
        print(f'recommendation: none of the factors gives zero misses (best miss rate '
              f'{min(r.miss_rate for r in rows):.4f}); try larger factors or check the model', file=out)
    else:
        print(f'recommendation: factor {best.factor:g} (epsilon {best.eps[0]:.6g} {best.eps[1]:.6g} '
              f'{best.eps[2]:.6g}), the smallest with zero misses; ambiguity {best.ambiguity:.3f}', file=out)
    if args.plot:
        plot_sweep(rows, args.plot, f'{Path(args.bag).name}: {config.task.name}')
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``contact_state_tune``."""
    parser = argparse.ArgumentParser(prog='contact_state_tune', description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='command', required=True)
    est = sub.add_parser('estimate', help='noise, offset and drift of a no-contact recording')
    est.add_argument('source', help='bag, or CSV with fx,fy,tau (and optional t, seconds)')
    est.add_argument('--topic', help='WrenchStamped topic of the bag')
    est.add_argument('--params-file', help='params file giving plane and reaction_sign')
    est.add_argument('--plane', help='xy, yz or zx (default from the params file, else xy)')
    est.add_argument('--reaction-sign', type=int, help='1 or -1 (default from the params file, else 1)')
    est.add_argument('--start', type=float, help='window start, s from the first sample')
    est.add_argument('--end', type=float, help='window end, s from the first sample')
    est.add_argument('--quantile', type=float, default=0.999, help='quantile of |deviation| to report')
    est.add_argument('--margin', type=float, default=1.2, help='safety factor on noise plus drift')
    est.add_argument('--exclude-offset', action='store_true',
                     help='the sensor is tared before each task: leave the offset out of epsilon')
    est.add_argument('-o', '--output', help='write the proposed params YAML here (default: print it)')
    sw = sub.add_parser('sweep', help='miss rate and ambiguity against epsilon scale factors')
    sw.add_argument('bag', help='bag with the wrenches')
    sw.add_argument('labels', help='CSV start,end,situation (seconds, header stamp time)')
    sw.add_argument('--task', help='task YAML file (overrides task_file from --params-file)')
    sw.add_argument('--params-file', help='ROS params file for the node (epsilon, sensor_pose, ...)')
    sw.add_argument('--topic', help='WrenchStamped topic of the bag')
    sw.add_argument('--factors', type=float, nargs='+',
                    default=[0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 5.0, 8.0], help='epsilon scale factors')
    sw.add_argument('--plot', help='PNG of miss rate and ambiguity against the factor')
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; exit code 2 for a bad input."""
    args = build_parser().parse_args(argv)
    command = estimate if args.command == 'estimate' else sweep
    return exit_code(lambda: command(args, sys.stdout))


if __name__ == '__main__':
    sys.exit(main())
