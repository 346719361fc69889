"""Conversions between the library's numbers and ROS messages (imports messages, not rclpy)."""

from __future__ import annotations

from typing import Sequence

from geometry_msgs.msg import WrenchStamped

from contact_state_msgs.msg import ContactSituations, SituationDescription, TaskDescription

from ..estimation.estimator import Classified
from ..tasks.task import Task


def wrench_msg(force: Sequence[float], torque: Sequence[float], frame_id: str = '',
               sec: int = 0, nanosec: int = 0) -> WrenchStamped:
    """A WrenchStamped from plain numbers."""
    msg = WrenchStamped()
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(sec), int(nanosec)
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = (float(v) for v in force)
    msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z = (float(v) for v in torque)
    return msg


def wrench_numbers(msg: WrenchStamped) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(force, torque) of a WrenchStamped."""
    f, t = msg.wrench.force, msg.wrench.torque
    return (f.x, f.y, f.z), (t.x, t.y, t.z)


def situations_msg(batch: Classified, row: int, names: Sequence[str], task: str, sec: int, nanosec: int,
                   frame_id: str, samples: int = 1) -> ContactSituations:
    """The ContactSituations of one classified row."""
    msg = ContactSituations(task=task, compatible=batch.names(row, names),
                            minimal=batch.names(row, names, 'minimal'),
                            uninformative=bool(batch.uninformative[row]), samples=int(samples))
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(sec), int(nanosec)
    msg.header.frame_id = frame_id
    msg.wrench = [float(v) for v in batch.wrench[row]]
    return msg


def task_description_msg(task: Task, sec: int = 0, nanosec: int = 0) -> TaskDescription:
    """The whole task: its contacts and its situations, in task-file order."""
    msg = TaskDescription(task=task.name, source=task.source,
                          basic_contacts=[c.name for c in task.contacts],
                          situations=[SituationDescription(name=s.name, contacts=list(s.contacts))
                                      for s in task.situations])
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(sec), int(nanosec)
    msg.header.frame_id = task.frame_id
    return msg
