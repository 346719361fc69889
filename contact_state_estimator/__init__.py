"""Which contact situations are compatible with a measured planar wrench.

The pure library: no ROS imports here.  See README.md for the model.

The names below load on first use (PEP 562), so that importing a submodule
(the node's console script, first of all) costs nothing before it needs it.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .errors import TaskError
    from .geometry.contact import BasicContact
    from .tasks.task import Situation, Task, validate_epsilon
    from .tasks.taskfile import load_task, task_from_dict

__all__ = ['BasicContact', 'Situation', 'Task', 'TaskError', 'load_task', 'task_from_dict',
           'validate_epsilon']
__version__ = '0.1.0'

_WHERE = {'TaskError': '.errors', 'BasicContact': '.geometry.contact', 'Situation': '.tasks.task',
          'Task': '.tasks.task', 'validate_epsilon': '.tasks.task', 'load_task': '.tasks.taskfile',
          'task_from_dict': '.tasks.taskfile'}


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value
