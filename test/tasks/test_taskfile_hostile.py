"""Hostile task files (issue 11): each ends quickly in a one-line TaskError naming file and key."""

from __future__ import annotations

import os
from pathlib import Path
import threading
import time

import pytest
from task_files import GOOD, write

from contact_state_estimator import TaskError, load_task
from contact_state_estimator.tasks.task import MAX_CONES
from contact_state_estimator.tasks.taskfile import MAX_DEPTH, MAX_REGION_POINTS, MAX_SITUATION_CONTACTS
from contact_state_estimator.tasks.validation import ANGLE_MAX, COORDINATE_MAX

ROOT = Path(__file__).resolve().parents[2]
GEOMETRIC = ROOT / 'config' / 'tasks' / 'block_in_corner.yaml'


#: Wall time after which a load counts as hung (s). The bound on the work itself is on CPU time, which a
#: loaded machine does not stretch: a test run beside two busy loops saw a 1000-contact refusal take > 5 s of
#: wall time.
HUNG = 60.0


def load_within(path: str | Path, seconds: float = 5.0) -> BaseException | None:
    """load_task in a thread; fails the test if it uses more than ``seconds`` of CPU, or hangs (HUNG s)."""
    outcome: list[BaseException | None] = []
    used: list[float] = []

    def run() -> None:
        start = time.thread_time()
        try:
            load_task(path)
            outcome.append(None)
        except BaseException as exc:  # noqa: BLE001 - returned to the test
            outcome.append(exc)
        used.append(time.thread_time() - start)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(max(HUNG, seconds))
    assert outcome, f'load_task({path}) still running after {max(HUNG, seconds)} s'
    assert used[0] <= seconds, f'load_task({path}) used {used[0]:.1f} s of CPU (at most {seconds} s)'
    return outcome[0]


def one_line_task_error(path: Path, seconds: float = 5.0) -> str:
    exc = load_within(path, seconds)
    assert isinstance(exc, TaskError), repr(exc)
    text = str(exc)
    assert '\n' not in text and text.startswith(str(path)), text
    return text


def test_a_user_that_does_not_exist_in_a_tilde_path():
    exc = load_within('~nosuchuser_cse/x.yaml')
    assert isinstance(exc, TaskError) and '~nosuchuser_cse/x.yaml' in str(exc)


def test_a_400_digit_integer_is_refused(tmp_path):
    text = one_line_task_error(write(tmp_path, GOOD.replace('normal: 1.5', 'normal: ' + '9' * 400)))
    assert 'basic_contacts.a.normal' in text


def test_yaml_nested_400_deep_is_refused(tmp_path):
    text = one_line_task_error(write(tmp_path, 'task: ' + '[' * 400 + ']' * 400 + '\n'))
    assert f'nested deeper than {MAX_DEPTH} levels' in text
    text = one_line_task_error(write(tmp_path, ''.join(' ' * i + f'k{i}:\n' for i in range(400))))
    assert 'nested deeper' in text


def test_a_fifo_is_refused_without_opening_it(tmp_path):
    fifo = tmp_path / 'task.yaml'
    os.mkfifo(fifo)
    text = one_line_task_error(fifo, 2.0)
    assert 'it is a FIFO, not a regular file' in text


def test_a_directory_and_a_device_are_refused(tmp_path):
    assert 'it is a directory' in one_line_task_error(tmp_path)
    assert 'it is a device' in one_line_task_error(Path('/dev/zero'))


def _many_contacts(n: int) -> str:
    contacts = ''.join(f'  c{i}:\n    region: [[{i * 0.001}, 0]]\n    normal: 1.5\n    friction: 0.1\n'
                       for i in range(n))
    names = ', '.join(f'c{i}' for i in range(n))
    return f'task: t\nbasic_contacts:\n{contacts}situations:\n  all: [{names}]\n'


@pytest.mark.parametrize('n', [MAX_SITUATION_CONTACTS + 1, 100, 1000])
def test_a_situation_with_many_contacts_is_refused_before_any_work(tmp_path, n):
    text = one_line_task_error(write(tmp_path, _many_contacts(n)))   # within 5 s of CPU
    assert f'at most {MAX_SITUATION_CONTACTS} basic contacts' in text and 'situations.all' in text


def test_a_5000_vertex_region_is_refused_before_any_work(tmp_path):
    import math
    points = ', '.join(f'[{math.cos(2 * math.pi * k / 5000):.9f}, {math.sin(2 * math.pi * k / 5000):.9f}]'
                       for k in range(5000))
    text = one_line_task_error(write(tmp_path, GOOD.replace('[[0, 0], [1, 0], [1, 1]]', f'[{points}]')))
    assert f'at most {MAX_REGION_POINTS} points' in text and 'basic_contacts.a.region' in text


def test_the_total_work_of_a_task_is_bounded(tmp_path):
    """Within each limit, but too much together: refused before the work, saying how much."""
    import math
    polygon = '[' + ', '.join(f'[{0.01 * math.cos(k * math.pi / 6):.6f}, {0.01 * math.sin(k * math.pi / 6):.6f}]'
                              for k in range(12)) + ']'
    contacts = ''.join(f'  c{i}:\n    region: {polygon}\n    normal: {0.3 * i}\n    friction: 1.5\n'
                       for i in range(MAX_SITUATION_CONTACTS))
    names = ', '.join(f'c{i}' for i in range(MAX_SITUATION_CONTACTS))
    text = one_line_task_error(write(tmp_path, f'task: t\nbasic_contacts:\n{contacts}situations:\n'
                                                f'  all: [{names}]\n'))   # within 5 s of CPU
    assert f'more than {MAX_CONES} convex cones' in text, text


@pytest.mark.parametrize(('old', 'new', 'key'), [
    ('[[2, 0]]', '[[1e300, 0]]', 'basic_contacts.b.region[0][0]'),
    ('[[2, 0]]', '[[1.0e+300, 0]]', 'basic_contacts.b.region[0][0]'),
    ('[[2, 0]]', f'[[{COORDINATE_MAX * 2}, 0]]', 'basic_contacts.b.region[0][0]'),
    ('normal: 1.5', 'normal: 1e17', 'basic_contacts.a.normal'),
    ('normal: 1.5', 'normal: 90', 'basic_contacts.a.normal'),
    ('friction: 0.2', 'friction: 1e300', 'basic_contacts.a: force cone'),
])
def test_magnitudes_outside_the_physical_range_are_refused(tmp_path, old, new, key):
    text = one_line_task_error(write(tmp_path, GOOD.replace(old, new)))
    assert key in text, text
    assert 'must be' in text


def test_angles_within_four_pi_are_accepted(tmp_path):
    task = load_task(write(tmp_path, GOOD.replace('normal: 1.5', f'normal: {ANGLE_MAX - 0.01}')))
    assert task.contacts[0].name == 'a'


@pytest.mark.parametrize(('text', 'message'), [
    (GOOD.replace('task: t', 'task: t\ntask: u'), "duplicate key 'task'"),
    (GOOD.replace('task: t', 'task: !!python/object:os.system t'), 'python/object'),
    (GOOD.replace('task: t', 'task: !custom t'), '!custom'),
    ('base: &b {normal: 1}\n' + GOOD.replace('normal: 0\n', '<<: *b\n'), 'aliases are not allowed'),
    (GOOD.replace('  b:\n', '  ? [x, y]\n  : 1\n  b:\n'), 'unhashable key'),
    ('task: "unclosed\n', 'invalid YAML'),
    ('task: t\n  bad indent: 1\n', 'invalid YAML'),
    ('\t- tab\n', 'invalid YAML'),
])
def test_yaml_errors_are_one_line_with_the_file_and_line(tmp_path, text, message):
    path = write(tmp_path, text)
    out = one_line_task_error(path)
    assert message in out, out
    assert '<unicode string>' not in out
    assert 'line ' in out, out


def test_a_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / 'bom.yaml'
    path.write_bytes(b'\xef\xbb\xbf' + GOOD.encode())
    assert load_task(path).name == 't'


def test_the_geometric_example_within_the_bounds(tmp_path):
    """Huge coordinates in the geometric form are refused too, naming the key."""
    text = GEOMETRIC.read_text().replace('[-0.04, -0.1]', '[-1e300, -0.1]', 1)
    assert text != GEOMETRIC.read_text()
    out = one_line_task_error(write(tmp_path, text), 30.0)
    assert 'must be' in out, out
