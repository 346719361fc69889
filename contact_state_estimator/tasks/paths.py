"""Where a relative ``task_file`` is looked for."""

from __future__ import annotations

import os
from pathlib import Path
import sys

from ..errors import TaskError

PACKAGE = 'contact_state_estimator'


def task_search_dirs() -> list[Path]:
    """Installed ``config/tasks`` folders: ament prefixes, this Python's prefix, the source tree."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    dirs = [Path(p) / 'share' / PACKAGE / 'config' / 'tasks' for p in prefixes]
    dirs.append(Path(__file__).resolve().parents[2] / 'config' / 'tasks')  # editable / source use
    unique: list[Path] = []
    for d in dirs:
        if d not in unique:
            unique.append(d)
    return unique


def resolve_task_file(name: str) -> Path:
    """An absolute path, or one relative to the working directory, or to an installed config/tasks."""
    if not name:
        raise TaskError('task_file: no task file given (set the task_file parameter)')
    try:
        path = Path(name).expanduser()
    except RuntimeError:   # '~someone' for a user that does not exist, or no home directory
        raise TaskError(f'task_file: {name!r}: cannot expand ~ (no such user or no home directory)') from None
    if path.is_absolute() or path.exists():
        return path
    for folder in task_search_dirs():
        candidate = folder / path
        if candidate.exists():
            return candidate
    looked = ', '.join(str(d) for d in [Path.cwd(), *task_search_dirs()])
    raise TaskError(f'task_file: {name!r} not found (looked in {looked})')
