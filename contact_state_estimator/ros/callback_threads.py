"""Which of the node's callbacks may run beside which: a set that loads a task never holds up the others.

A set of ``task_file`` (or of anything the configuration depends on) is
validated by building the whole new configuration, so that a set that
cannot take effect is refused with the build's reason.  For a large task
that build takes seconds.  On one executor thread everything else waited
behind it: ``get_parameters``, ``list_parameters``, ``~/classify``,
``~/reset_tracking``, the diagnostics.

So the node's callbacks are split in two mutually exclusive callback groups
run by an executor of two threads (:func:`executor`):

- **setting**: ``set_parameters``, ``set_parameters_atomically`` and
  ``~/tare`` (which waits for its samples, then sets ``bias.*``).  One at a
  time, in the order they come: the configuration is built and swapped in by
  one of them at once.
- **the node's default group**: everything else.  It goes on answering
  while a set builds; it reads the configuration in force until the set
  swaps the new one in.

The wrench and pose inputs are threads of their own (``wrench_input``,
``pose_input``) and use no executor at all.
"""

from __future__ import annotations

import weakref

from rclpy.callback_groups import CallbackGroup, MutuallyExclusiveCallbackGroup
from rclpy.context import Context
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node

#: rclpy's parameter services that change parameters (the others only read them).
SETTING_SERVICES = ('set_parameters', 'set_parameters_atomically')

#: The executor's threads: one for the setting group, one for the rest.
THREADS = 2


def setting_group(node: Node) -> CallbackGroup:
    """A new group holding the node's parameter-setting services (moved out of its default group)."""
    group = MutuallyExclusiveCallbackGroup()
    names = {f'{node.get_name()}/{suffix}' for suffix in SETTING_SERVICES}   # (as rclpy names them)
    moved = 0
    for service in node.services:
        if service.srv_name in names:
            service.callback_group.entities.discard(weakref.ref(service))
            service.callback_group = group
            group.add_entity(service)
            moved += 1
    if moved != len(names):   # (rclpy creates them with the node, unless start_parameter_services=False)
        raise RuntimeError(f'expected the parameter services {sorted(names)}, found {moved} of them')
    return group


def executor(context: Context | None = None) -> MultiThreadedExecutor:
    """The node's executor: :data:`THREADS` threads, so that the two groups can run at once."""
    return MultiThreadedExecutor(num_threads=THREADS, context=context)
