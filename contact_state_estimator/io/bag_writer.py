"""Write wrenches (and poses) as a rosbag2 file with rosbags: made-up recordings the tools read back."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_typestore

from ..geometry.cones import FloatArray

WRENCH = 'geometry_msgs/msg/WrenchStamped'
POSE = 'geometry_msgs/msg/PoseStamped'


def write_recording(path: str | Path, times: FloatArray, force: FloatArray, torque: FloatArray,
                    orientation: FloatArray | None = None, position: FloatArray | None = None,
                    wrench_topic: str = '/wrench', pose_topic: str = '/pose', frame_id: str = 'sensor',
                    pose_frame: str = 'world', start: float = 1000.0, mcap: bool = False,
                    compress: bool = False) -> Path:
    """A bag of ``WrenchStamped`` at ``times``, and a ``PoseStamped`` beside each one with ``orientation``.

    Times are seconds from ``start``, for the header stamps and the log times alike; ``orientation`` is
    (N, 4) quaternions (x, y, z, w), ``position`` (N, 3), default 0. ``compress``: zstd, message by message
    in the storage (mcap).
    """
    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    time_type, vector, header_type = t['builtin_interfaces/msg/Time'], t['geometry_msgs/msg/Vector3'], \
        t['std_msgs/msg/Header']
    stamps = np.round((start + np.asarray(times, dtype=np.float64)) * 1e9).astype(np.int64)
    plugin = StoragePlugin.MCAP if mcap else StoragePlugin.SQLITE3
    out = Path(path)
    writer_cm = Writer(out, version=9, storage_plugin=plugin)
    if compress:
        writer_cm.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer_cm as writer:
        wrenches = writer.add_connection(wrench_topic, WRENCH, typestore=store)
        poses = writer.add_connection(pose_topic, POSE, typestore=store) if orientation is not None else None
        for k, ns in enumerate(stamps.tolist()):
            stamp = time_type(sec=ns // 10**9, nanosec=ns % 10**9)
            if poses is not None and orientation is not None:
                p = position[k] if position is not None else (0.0, 0.0, 0.0)
                q = orientation[k]
                pose = t['geometry_msgs/msg/Pose'](
                    position=t['geometry_msgs/msg/Point'](x=float(p[0]), y=float(p[1]), z=float(p[2])),
                    orientation=t['geometry_msgs/msg/Quaternion'](x=float(q[0]), y=float(q[1]), z=float(q[2]),
                                                                  w=float(q[3])))
                message = t[POSE](header=header_type(stamp=stamp, frame_id=pose_frame), pose=pose)
                writer.write(poses, ns, store.serialize_cdr(message, POSE))
            wrench = t['geometry_msgs/msg/Wrench'](force=vector(*map(float, force[k])),
                                                   torque=vector(*map(float, torque[k])))
            message = t[WRENCH](header=header_type(stamp=stamp, frame_id=frame_id), wrench=wrench)
            writer.write(wrenches, ns, store.serialize_cdr(message, WRENCH))
    return out
