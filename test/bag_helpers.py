"""Tiny bags written with rosbags, for the bag, replay and tune tests."""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, Sequence

from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

JAZZY = get_typestore(Stores.ROS2_JAZZY)
NOETIC = get_typestore(Stores.ROS1_NOETIC)
WRENCH = 'geometry_msgs/msg/WrenchStamped'

Sample = tuple[int, str, Sequence[float], Sequence[float]]   # (time ns, frame, force, torque)


def make_wrench(store, t_ns: int, frame: str, force, torque):
    t = store.types
    Time, Vector3 = t['builtin_interfaces/msg/Time'], t['geometry_msgs/msg/Vector3']
    stamp = Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9)
    header = (t['std_msgs/msg/Header'](seq=0, stamp=stamp, frame_id=frame) if store is NOETIC
              else t['std_msgs/msg/Header'](stamp=stamp, frame_id=frame))
    wrench = t['geometry_msgs/msg/Wrench'](force=Vector3(*map(float, force)), torque=Vector3(*map(float, torque)))
    return t[WRENCH](header=header, wrench=wrench)


def write_bag(path: Path, fmt: str, samples: Iterable[Sample], topic: str = '/wrench',
              others: dict[str, Iterable[Sample]] | None = None, string_topic: str | None = None) -> Path:
    """fmt: 'sqlite3', 'mcap' or 'ros1'.  ``others``: more WrenchStamped topics."""
    topics = {topic: list(samples), **{k: list(v) for k, v in (others or {}).items()}}
    if fmt == 'ros1':
        path = path.with_suffix('.bag')
        store, serialize, writer_cm = NOETIC, NOETIC.serialize_ros1, Writer1(path)
    else:
        plugin = StoragePlugin.MCAP if fmt == 'mcap' else StoragePlugin.SQLITE3
        store, serialize, writer_cm = JAZZY, JAZZY.serialize_cdr, Writer2(path, version=9, storage_plugin=plugin)
    with writer_cm as writer:
        conns = {name: writer.add_connection(name, WRENCH, typestore=store) for name in topics}
        if string_topic:
            sconn = writer.add_connection(string_topic, 'std_msgs/msg/String', typestore=store)
            writer.write(sconn, 1, serialize(store.types['std_msgs/msg/String'](data='x'), 'std_msgs/msg/String'))
        for name, rows in topics.items():
            for t_ns, frame, force, torque in rows:
                writer.write(conns[name], t_ns, serialize(make_wrench(store, t_ns, frame, force, torque), WRENCH))
    return path
