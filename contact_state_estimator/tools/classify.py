"""``contact_state_classify``: classify wrenches from a CSV file into JSON Lines."""

from __future__ import annotations

import argparse
from collections import Counter
from dataclasses import dataclass, field
import json
import math
import sys
from typing import Iterator, Sequence, TextIO

import numpy as np

from ..errors import TaskError
from ..estimation.estimator import Estimator, build_config
from ..io.textfiles import csv_records, open_output, open_text
from ..tasks.task import Task, validate_epsilon
from ..tasks.taskfile import load_task
from . import checked_params_file, exit_code

COLUMNS = ('fx', 'fy', 'tau')
#: With --params-file: the raw reading (sensor frame), and optionally the pose's orientation for the payload.
RAW_COLUMNS = ('force_x', 'force_y', 'force_z', 'torque_x', 'torque_y', 'torque_z')
ORIENTATION_COLUMNS = ('qx', 'qy', 'qz', 'qw')
CHUNK = 4096
Row = dict[str, str | None]


@dataclass
class Summary:
    """Counts of one run."""

    rows: int = 0
    skipped: int = 0
    empty: int = 0
    per_situation: Counter[str] = field(default_factory=Counter)
    labelled: int = 0
    label_compatible: int = 0
    label_minimal: int = 0           #: the label is among the minimal situations
    label_single: int = 0            #: the minimal set is exactly the label
    compatible_size: int = 0         #: over labelled rows
    minimal_size: int = 0
    unknown_labels: Counter[str] = field(default_factory=Counter)

    def add_label(self, label: str, compatible: list[str], minimal: list[str], names: list[str]) -> None:
        """Score one labelled row (a label that names no situation is counted apart)."""
        if label not in names:
            self.unknown_labels[label] += 1
            return
        self.labelled += 1
        self.label_compatible += label in compatible
        self.label_minimal += label in minimal
        self.label_single += minimal == [label]
        self.compatible_size += len(compatible)
        self.minimal_size += len(minimal)

    def lines(self, task: Task) -> list[str]:
        """Human-readable summary lines."""
        out = [f'{self.rows} rows, {self.rows - self.skipped} classified, {self.skipped} skipped, '
               f'{self.empty} with no compatible situation']
        if self.labelled:
            n = self.labelled
            out.append(f'label among the compatible situations: {self.label_compatible}/{n} (supersets are '
                       'always compatible: this proves little)')
            out.append(f'label among the minimal situations: {self.label_minimal}/{n}; the only minimal one: '
                       f'{self.label_single}/{n}')
            out.append(f'mean number of situations: compatible {self.compatible_size / n:.2f}, minimal '
                       f'{self.minimal_size / n:.2f}')
        if self.unknown_labels:
            shown = ', '.join(f'{k!r} ({v})' for k, v in sorted(self.unknown_labels.items()))
            out.append(f'warning: labels that name no situation of the task were not scored: {shown}')
        width = max(len(name) for name in task.situation_names)
        out += [f'  {name:<{width}}  {self.per_situation[name]}' for name in task.situation_names]
        return out


def _parse_row(row: Row, columns: Sequence[str] = COLUMNS) -> tuple[list[float] | None, str]:
    values = []
    for column in columns:
        text = row.get(column)
        if text is None or not text.strip():
            return None, f'missing {column}'
        try:
            value = float(text)
        except ValueError:
            return None, f'{column} is not a number ({text!r})'
        if not math.isfinite(value):
            return None, f'{column} is not finite ({text!r})'
        values.append(value)
    return values, ''


def _chunks(records: Iterator[tuple[int, Row]], size: int) -> Iterator[list[tuple[int, Row]]]:
    """Rows with the line number each ends on, ``size`` at a time."""
    chunk: list[tuple[int, Row]] = []
    for line, row in records:
        chunk.append((line, row))
        if len(chunk) == size:
            yield chunk
            chunk = []
    if chunk:
        yield chunk


def classify_csv(task: Task, eps: Sequence[float], source: TextIO, sink: TextIO, err: TextIO,
                 source_name: str = 'input CSV', estimator: Estimator | None = None) -> Summary:
    """Stream ``source`` (CSV with fx,fy,tau) to ``sink`` (JSON Lines), in row order.

    With ``estimator`` (the node's configuration, from a params file) the
    rows are raw readings instead, ``force_x..torque_z`` in the sensor frame,
    and go through the node's pipeline: the payload (for the row's
    orientation ``qx,qy,qz,qw`` if the file has those columns), the bias, the
    plane, the sign and the sensor pose.
    A row with a missing or non-finite value gives ``null`` and a warning on
    ``err``.  Raises TaskError when the header lacks a required column, and
    InputError for input that is not UTF-8 CSV (naming the line).
    """
    header, records = csv_records(source, source_name)
    columns: tuple[str, ...] = COLUMNS if estimator is None else RAW_COLUMNS
    with_orientation = estimator is not None and any(c in header for c in ORIENTATION_COLUMNS)
    if with_orientation:
        columns += ORIENTATION_COLUMNS
    missing = [c for c in columns if c not in header]
    if missing:
        raise TaskError(f'{source_name}: header {header} lacks column(s) {missing}')
    names = task.situation_names
    summary = Summary()
    for chunk in _chunks(records, CHUNK):
        parsed = [_parse_row(row, columns) for _, row in chunk]
        good = [values for values, _ in parsed if values is not None]
        if estimator is None:
            rows = np.array(good).reshape(-1, 3)
            flags = task.classify_batch(rows, eps)
            minimal = task.minimal_flags(flags)
            uninformative = np.all(np.abs(rows) <= np.asarray(eps), axis=1)
        else:
            raw = np.array(good).reshape(-1, len(columns))
            payload = estimator.payload_rows(raw[:, 6:10]) if with_orientation else None
            batch = estimator.classify(raw[:, :3], raw[:, 3:6], payload=payload)
            flags, minimal, uninformative = batch.compatible, batch.minimal, batch.uninformative
            rows = raw
        next_good = iter(range(len(rows)))
        for (line, row), (values, reason) in zip(chunk, parsed):
            summary.rows += 1
            if values is None:
                summary.skipped += 1
                err.write(f'warning: row {summary.rows} (line {line}): {reason}; output null\n')
                sink.write('null\n')
                continue
            k = next(next_good)
            compatible = [name for name, ok in zip(names, flags[k]) if ok]
            summary.empty += not compatible
            summary.per_situation.update(compatible)
            label = row.get('label')
            if label:
                summary.add_label(label, compatible, [n for n, ok in zip(names, minimal[k]) if ok], names)
            sink.write(json.dumps({'compatible': compatible,
                                   'minimal': [name for name, ok in zip(names, minimal[k]) if ok],
                                   'uninformative': bool(uninformative[k])}) + '\n')
    return summary


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``contact_state_classify``."""
    parser = argparse.ArgumentParser(
        prog='contact_state_classify',
        description='Classify planar wrenches (CSV columns fx,fy,tau, in the task frame, torque about '
                    'its origin) into the contact situations of a task; writes one JSON object per row: '
                    '{"compatible": [...], "minimal": [...], "uninformative": false} (null for a bad row).')
    parser.add_argument('task', help='task YAML file')
    parser.add_argument('--epsilon', nargs=3, type=float, metavar=('EX', 'EY', 'ET'),
                        help='sensor resolution half-widths: fx and fy in N, tau in N*m (required without '
                             '--params-file; with it, overrides its epsilon)')
    parser.add_argument('--params-file', help="the node's params file: the rows are then raw readings "
                        '(force_x..torque_z, sensor frame, and qx,qy,qz,qw for the payload if given) that go '
                        "through the node's bias, payload, plane, sign and sensor pose")
    parser.add_argument('--input', help='input CSV (default: standard input)')
    parser.add_argument('--output', help='output JSON Lines file (default: standard output)')
    parser.add_argument('--summary', action='store_true',
                        help='print counts per situation to standard error at the end')
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (2 for a bad task, epsilon or input)."""
    args = build_parser().parse_args(argv)
    return exit_code(lambda: run(args))


def run(args: argparse.Namespace) -> int:
    """The tool, from parsed arguments; raises TaskError or OSError."""
    estimator = None
    if args.params_file:
        values = checked_params_file(args.params_file)
        values['task_file'] = args.task
        if args.epsilon is not None:
            values.update(zip(('epsilon.fx', 'epsilon.fy', 'epsilon.tau'), args.epsilon))
        estimator = Estimator(build_config(values))
        task, eps = estimator.task, estimator.eps
    elif args.epsilon is None:
        raise TaskError('--epsilon is required (or --params-file, whose epsilon is then used)')
    else:
        task = load_task(args.task)
        eps = validate_epsilon(args.epsilon, '--epsilon')
    with open_text(args.input, 'input CSV') as (source, name), open_output(args.output, 'JSON Lines') as sink:
        summary = classify_csv(task, list(eps), source, sink, sys.stderr, name, estimator)
    if args.summary:
        print('\n'.join(summary.lines(task)), file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
