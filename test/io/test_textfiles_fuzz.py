"""Fuzzing the CSV readers: any bytes end in rows (a null row per bad one) or a one-line error, quickly."""

from __future__ import annotations

import io
import json
from pathlib import Path
import tempfile

from fuzzing import Outcomes, fuzz_settings
from hypothesis import given
from hypothesis import strategies as st
import pytest

from contact_state_estimator import TaskError, load_task
from contact_state_estimator.errors import InputError
from contact_state_estimator.estimation.sensor import SensorModel
from contact_state_estimator.io.textfiles import open_text
from contact_state_estimator.tools.classify import classify_csv
from contact_state_estimator.tools.tune import read_csv_recording, read_labels

ROOT = Path(__file__).resolve().parents[2]
TASK = load_task(ROOT / 'config' / 'tasks' / 'block_in_corner_explicit.yaml')
EPS = [0.0625, 0.0625, 0.0007]
CELLS = ['0', '1.5', '-2e-3', 'nan', 'inf', '', ' ', 'x', '"', '""', '"a,b"', '1e400', '\ufeff', '\xe9', ';']


@st.composite
def csv_bytes(draw):
    """Mostly CSV-shaped bytes (a header from the known columns, rows of odd cells), sometimes raw bytes."""
    if draw(st.integers(0, 4)) == 0:
        return draw(st.binary(max_size=400))
    columns = draw(st.sampled_from([['fx', 'fy', 'tau'], ['t', 'fx', 'fy', 'tau', 'label'],
                                    ['start', 'end', 'situation']])
                   | st.lists(st.sampled_from(['t', 'fx', 'fy', 'tau', 'label', 'start', 'end', 'situation',
                                               'force.x', 'torque.z', 'x']), min_size=1, max_size=6))
    lines = [','.join(columns)]
    for _ in range(draw(st.integers(0, 8))):
        cells = draw(st.lists(st.sampled_from(CELLS) | st.text(max_size=4) | st.floats().map(str),
                              min_size=len(columns) - 1, max_size=len(columns) + 1))
        lines.append(','.join(cells))
    text = draw(st.sampled_from(['\n', '\r\n', '\r'])).join(lines)
    data = text.encode('utf-8')
    if draw(st.booleans()):
        i = draw(st.integers(0, len(data)))
        data = data[:i] + draw(st.binary(max_size=4)) + data[i:]
    return data


@pytest.fixture(scope='module')
def outcomes():
    counted = Outcomes('CSV readers (classify, tune estimate, tune sweep labels)')
    yield counted
    counted.report()


def _file(data: bytes) -> str:
    with tempfile.NamedTemporaryFile('wb', suffix='.csv', delete=False) as handle:
        handle.write(data)
    return handle.name


def _classify(path: str) -> int:
    sink = io.StringIO()
    with open_text(path, 'input CSV') as (source, name):
        summary = classify_csv(TASK, EPS, source, sink, io.StringIO(), name)
    lines = sink.getvalue().splitlines()
    assert len(lines) == summary.rows
    for line in lines:   # every row is an object or null: nothing is dropped
        value = json.loads(line)
        assert value is None or set(value) == {'compatible', 'minimal', 'uninformative'}
    return summary.rows


def _one_line(exc: BaseException, path: str) -> None:
    assert '\n' not in str(exc) and path in str(exc), str(exc)


@pytest.mark.heavy(9)
@fuzz_settings(800)
@given(csv_bytes())
def test_any_bytes_end_in_rows_or_a_one_line_error(outcomes, data):
    path = _file(data)
    try:
        for reader in (lambda: _classify(path),
                       lambda: read_csv_recording(path, SensorModel()),
                       lambda: read_labels(path, TASK.situation_names)):
            def action(reader=reader):
                try:
                    return reader()
                except (InputError, TaskError) as exc:
                    _one_line(exc, path)
                    raise
            outcomes.run(action, (InputError, TaskError))
    finally:
        Path(path).unlink()
