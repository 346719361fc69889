"""A small valid explicit task file, and writing task texts for the task-file tests."""

from pathlib import Path
import textwrap

GOOD = textwrap.dedent('''\
    task: t
    frame_id: block
    basic_contacts:
      a:
        region: [[0, 0], [1, 0], [1, 1]]
        normal: 1.5
        friction: 0.2
        normal_uncertainty: 0.01
      b:
        region: [[2, 0]]
        normal: 0
    situations:
      free: []
      one: [a]
      two: [a, b]
    ''')


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / 'task.yaml'
    path.write_text(text)
    return path
