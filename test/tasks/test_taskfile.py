"""Every way a task file can be wrong gives a TaskError naming file, key and value."""

import pytest
from task_files import GOOD, write

from contact_state_estimator import TaskError, load_task
from contact_state_estimator.tasks.taskfile import MAX_FILE_BYTES


def test_good_file_loads(tmp_path):
    task = load_task(write(tmp_path, GOOD))
    assert task.name == 't' and task.frame_id == 'block'
    assert task.situation_names == ['free', 'one', 'two']
    assert task.contacts[1].friction == 0.0 and task.contacts[1].normal_uncertainty == 0.0


def test_clockwise_polygon_is_accepted_and_collinear_points_dropped(tmp_path):
    text = GOOD.replace('[[0, 0], [1, 0], [1, 1]]', '[[0, 0], [0, 1], [1, 1], [1, 0.5], [1, 0]]')
    task = load_task(write(tmp_path, text))
    assert len(task.contacts[0].region) == 4


def test_empty_situation_may_be_written_as_null(tmp_path):
    task = load_task(write(tmp_path, GOOD.replace('free: []', 'free:')))
    assert task.situations[0].contacts == ()


CASES = [
    ('task: t\n', "missing required key"),
    (GOOD.replace('frame_id: block', 'frame_id: block\ncolour: red'), r"colour: unknown key.*\(got 'colour'\)"),
    (GOOD.replace('friction: 0.2', 'friction: 0.2\n    fricton: 1'), r'basic_contacts\.a\.fricton: unknown key'),
    (GOOD.replace('    normal: 0\n', ''), r'basic_contacts\.b\.normal: missing required key'),
    (GOOD.replace('normal: 1.5', 'normal: up'), r"basic_contacts\.a\.normal: expected a number \(got 'up'\)"),
    (GOOD.replace('normal: 1.5', 'normal: true'), r'basic_contacts\.a\.normal: expected a number \(got True\)'),
    (GOOD.replace('friction: 0.2', 'friction: .nan'), r'basic_contacts\.a\.friction: expected a finite number'),
    (GOOD.replace('normal: 1.5', 'normal: .inf'), r'basic_contacts\.a\.normal: expected a finite number'),
    (GOOD.replace('friction: 0.2', 'friction: -0.2'), r'basic_contacts\.a\.friction: must be >= 0 \(got -0.2\)'),
    (GOOD.replace('normal_uncertainty: 0.01', 'normal_uncertainty: -1'),
     r'basic_contacts\.a\.normal_uncertainty: must be >= 0'),
    (GOOD.replace('friction: 0.2', 'friction: 100').replace('0.01', '0.6'),
     r'basic_contacts\.a: force cone .* must be < pi'),
    (GOOD.replace('[[0, 0], [1, 0], [1, 1]]', '[[0, 0], [2, 0], [1, 0.2], [1, 2]]'),
     r'basic_contacts\.a\.region: polygon is not convex'),
    (GOOD.replace('[[0, 0], [1, 0], [1, 1]]', '[[0, 0], [1, 1], [1, 0], [0, 1]]'),
     r'basic_contacts\.a\.region: polygon is self-intersecting'),
    (GOOD.replace('[[0, 0], [1, 0], [1, 1]]', '[[0, 0], [1, 0], [2, 0]]'),
     r'basic_contacts\.a\.region: polygon has zero area'),
    (GOOD.replace('[[0, 0], [1, 0], [1, 1]]', '[[0, 0], [1, 0], [0, 0]]'),
     r'basic_contacts\.a\.region\[2\]: repeats point 0'),
    (GOOD.replace('[[0, 0], [1, 0], [1, 1]]', '[[0, 0], [1, 0, 3]]'),
     r'basic_contacts\.a\.region\[1\]: expected a point \[x, y\]'),
    (GOOD.replace('[[0, 0], [1, 0], [1, 1]]', '[]'), r'basic_contacts\.a\.region: expected a list'),
    (GOOD.replace('[[0, 0], [1, 0], [1, 1]]', '[[0, 0], [x, 0]]'),
     r"basic_contacts\.a\.region\[1\]\[0\]: expected a number \(got 'x'\)"),
    (GOOD.replace('two: [a, b]', 'two: [a, c]'), r"situations\.two\[1\]: unknown basic contact.*\(got 'c'\)"),
    (GOOD.replace('two: [a, b]', 'two: [a, a]'), r"situations\.two\[1\]: basic contact listed twice"),
    (GOOD.replace('two: [a, b]', 'two: a'), r"situations\.two: expected a list"),
    (GOOD.replace('one: [a]', 'one: [a]\n  one: [b]'), r"duplicate key 'one'"),
    (GOOD.replace('  b:\n', '  a:\n'), r"duplicate key 'a'"),
    (GOOD.replace('task: t', 'task: 3'), r'task: expected a non-empty name \(got 3\)'),
    (GOOD.replace('frame_id: block', 'frame_id: [1]'), r'frame_id: expected a string'),
    (GOOD.replace('  one: [a]', '  7: [a]'), r'situations\.7: expected a non-empty name \(got 7\)'),
    ('- just\n- a list\n', r'\(top level\): expected a mapping'),
    ('task: [unclosed\n', 'invalid YAML'),
    (GOOD.split('situations:')[0] + 'situations: {}\n', 'situations: expected at least one situation'),
    (GOOD.replace('    region: [[2, 0]]', '    region: &r [[2, 0]]').replace('two: [a, b]', 'two: *r'),
     'YAML aliases are not allowed'),
]


@pytest.mark.parametrize(('text', 'message'), CASES)
def test_invalid_files_raise_task_error_naming_file_and_key(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(TaskError, match=message) as info:
        load_task(path)
    assert str(info.value).startswith(str(path))
    assert isinstance(info.value, ValueError)


def test_alias_bomb_is_refused_quickly(tmp_path):
    bomb = 'a: &a ["x","x","x","x","x","x","x","x","x"]\n'
    for i in range(1, 9):
        prev, cur = chr(96 + i), chr(97 + i)
        bomb += f'{cur}: &{cur} [*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev}]\n'
    with pytest.raises(TaskError, match='aliases are not allowed'):
        load_task(write(tmp_path, bomb))


def test_oversized_file_is_refused(tmp_path):
    with pytest.raises(TaskError, match=f'larger than {MAX_FILE_BYTES} bytes'):
        load_task(write(tmp_path, GOOD + '#' * MAX_FILE_BYTES))


def test_missing_file_and_non_utf8(tmp_path):
    with pytest.raises(TaskError, match='cannot read task file'):
        load_task(tmp_path / 'nope.yaml')
    path = tmp_path / 'bin.yaml'
    path.write_bytes(b'task: \xff\xfe\n')
    with pytest.raises(TaskError, match='not UTF-8'):
        load_task(path)
