"""Which contact situations are compatible with a measured planar wrench.

The pure library: no ROS imports here.  See README.md for the model.
"""

from .errors import TaskError
from .geometry.contact import BasicContact
from .tasks.task import Situation, Task, validate_epsilon
from .tasks.taskfile import load_task, task_from_dict

__all__ = ['BasicContact', 'Situation', 'Task', 'TaskError', 'load_task', 'task_from_dict',
           'validate_epsilon']
__version__ = '0.1.0'
