"""Message conversion shared by the node's tools and tests (imports ROS messages, not rclpy)."""

from __future__ import annotations

from typing import Sequence

from geometry_msgs.msg import WrenchStamped


def wrench_msg(force: Sequence[float], torque: Sequence[float], frame_id: str = '',
               sec: int = 0, nanosec: int = 0) -> WrenchStamped:
    """A WrenchStamped from plain numbers."""
    msg = WrenchStamped()
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(sec), int(nanosec)
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = (float(v) for v in force)
    msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z = (float(v) for v in torque)
    return msg
