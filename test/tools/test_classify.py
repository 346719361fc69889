"""``contact_state_classify`` through ``main(argv)``."""

import io
import json
from pathlib import Path

import pytest

from contact_state_estimator import load_task
from contact_state_estimator.tools.classify import main

ROOT = Path(__file__).resolve().parents[2]
TASK = str(ROOT / 'config' / 'tasks' / 'block_in_corner.yaml')
EXAMPLE = ROOT / 'config' / 'examples' / 'block_in_corner_wrenches.csv'
EPS = ['0.0625', '0.0625', '0.0007']


def run(argv, capsys, stdin=None, monkeypatch=None):
    if stdin is not None:
        monkeypatch.setattr('sys.stdin', io.StringIO(stdin))
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_classifies_the_example_like_the_library(capsys):
    code, out, err = run([TASK, '--epsilon', *EPS, '--input', str(EXAMPLE), '--summary'], capsys)
    assert code == 0
    lines = [json.loads(line) for line in out.splitlines()]
    task = load_task(TASK)
    rows = EXAMPLE.read_text().splitlines()[1:]
    n = 3 * len(task.situations)   # three samples per situation
    assert len(lines) == len(rows) == n
    eps = [float(e) for e in EPS]
    for row, got in zip(rows, lines):
        _, fx, fy, tau, label = row.split(',')
        expected = task.classify((float(fx), float(fy), float(tau)), eps)
        assert got['compatible'] == expected
        assert got['minimal'] == task.minimal(expected)
        assert got['uninformative'] is all(abs(float(v)) <= e for v, e in zip((fx, fy, tau), eps))
        assert label in got['compatible']
    assert f'{n} rows, {n} classified, 0 skipped' in err
    assert f'label among the compatible situations: {n}/{n}' in err


def test_reads_stdin_and_writes_a_file_with_nulls_for_bad_rows(capsys, monkeypatch, tmp_path):
    out_file = tmp_path / 'out.jsonl'
    data = 'tau,fy,fx,extra\n0,1,0,a\n,1,0,b\nnan,1,0,c\n0,abc,0,d\n0,0,0,e\n'
    code, out, err = run([TASK, '--epsilon', *EPS, '--output', str(out_file)], capsys, data, monkeypatch)
    assert code == 0 and out == ''
    results = [json.loads(line) for line in out_file.read_text().splitlines()]
    assert len(results) == 5
    assert results[1] is None and results[2] is None and results[3] is None
    assert results[4] == {'compatible': load_task(TASK).situation_names, 'minimal': ['free'],
                          'uninformative': True}   # zero wrench: every situation
    assert 'row 2 (line 3): missing tau' in err
    assert "row 3 (line 4): tau is not finite ('nan')" in err
    assert "row 4 (line 5): fy is not a number ('abc')" in err


def test_bad_task_file_exits_2_with_the_message(capsys, tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('task: t\n')
    code, _, err = run([str(bad), '--epsilon', *EPS], capsys)
    assert code == 2
    assert f'{bad}: basic_contacts: missing required key' in err


@pytest.mark.parametrize(('eps', 'message'), [
    (['-1', '0.1', '0.1'], '--epsilon: ex must be finite and >= 0'),
    (['0.1', 'nan', '0.1'], '--epsilon: ey must be finite and >= 0'),
    (['0.1', '0.1', 'inf'], '--epsilon: et must be finite and >= 0'),
])
def test_bad_epsilon_exits_2(capsys, eps, message):
    code, _, err = run([TASK, '--epsilon', *eps], capsys)
    assert code == 2 and message in err


def test_non_number_epsilon_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as info:
        main([TASK, '--epsilon', 'a', '1', '1'])
    assert info.value.code == 2
    assert 'invalid float value' in capsys.readouterr().err


def test_missing_columns_and_missing_input_exit_2(capsys, monkeypatch, tmp_path):
    code, _, err = run([TASK, '--epsilon', *EPS], capsys, 'fx,fy\n1,2\n', monkeypatch)
    assert code == 2 and "lacks column(s) ['tau']" in err
    code, _, err = run([TASK, '--epsilon', *EPS, '--input', str(tmp_path / 'none.csv')], capsys)
    assert code == 2 and 'none.csv' in err
