"""Streaming ``WrenchStamped`` samples out of rosbag2 (sqlite3, mcap) and ROS 1 bags.

Messages are decoded with the standard definitions, never with the text a
bag carries: Jazzy's ``geometry_msgs/msg/WrenchStamped`` for rosbag2, and
its ROS 1 form (Noetic, whose Header also has ``seq``) for ROS 1 bags.  A
ROS 1 connection whose md5 differs from the standard one is refused, since
its bytes would not mean what the standard type says.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, Iterator

import numpy as np
from rosbags.interfaces import Connection
from rosbags.rosbag1 import Reader as Reader1
from rosbags.rosbag1 import ReaderError as Reader1Error
from rosbags.rosbag2 import Reader as Reader2
from rosbags.rosbag2 import ReaderError as Reader2Error
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore

from ..errors import BagError
from ..geometry.cones import FloatArray

__all__ = ['BagError', 'WrenchBag', 'WrenchChunk']

WRENCH = 'geometry_msgs/msg/WrenchStamped'
JAZZY = get_typestore(Stores.ROS2_JAZZY)
NOETIC = get_typestore(Stores.ROS1_NOETIC)
ROS1_WRENCH_MD5 = NOETIC.generate_msgdef(WRENCH)[1]


@dataclass
class WrenchChunk:
    """Consecutive samples of one topic, as arrays."""

    bag_time: np.ndarray        #: log time, ns (int64)
    sec: np.ndarray             #: header stamp seconds (int64)
    nanosec: np.ndarray         #: header stamp nanoseconds (int64)
    frame_ids: list[str]
    force: FloatArray           #: (n, 3)
    torque: FloatArray          #: (n, 3)

    def __len__(self) -> int:
        return len(self.frame_ids)

    @property
    def stamp(self) -> FloatArray:
        """Header stamps in seconds."""
        return np.asarray(self.sec + self.nanosec * 1e-9, dtype=np.float64)


def _is_ros1(path: Path) -> bool:
    return path.is_file() and path.suffix == '.bag'


class WrenchBag:
    """A bag opened for one WrenchStamped topic: ``with WrenchBag(path) as bag: ...``."""

    def __init__(self, path: str | Path, topic: str | None = None) -> None:
        self.path = Path(path)
        self.requested = topic
        if not self.path.exists():
            raise BagError(f'{self.path}: no such bag')
        self.ros1 = _is_ros1(self.path)
        try:
            self._reader: Any = Reader1(self.path) if self.ros1 else Reader2(self.path)
        except (Reader1Error, Reader2Error, OSError, ValueError) as exc:
            raise BagError(f'{self.path}: not a readable bag: {exc}') from None
        self.connection: Connection | None = None

    def __enter__(self) -> WrenchBag:
        try:
            self._reader.open()
        except (Reader1Error, Reader2Error, OSError, ValueError, KeyError) as exc:
            raise BagError(f'{self.path}: cannot open bag (corrupt or truncated?): {exc}') from None
        self.connection = self._select()
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 trace: TracebackType | None) -> None:
        self._reader.close()

    def topics(self) -> dict[str, str]:
        """Every topic of the bag and its type."""
        return {c.topic: c.msgtype for c in self._reader.connections}

    def _select(self) -> Connection:
        topics = self.topics()
        wrench_topics = sorted(t for t, kind in topics.items() if kind == WRENCH)
        if self.requested is not None:
            if self.requested not in topics:
                raise BagError(f'{self.path}: no topic {self.requested!r}; topics: {sorted(topics)}')
            if topics[self.requested] != WRENCH:
                raise BagError(f'{self.path}: topic {self.requested!r} is {topics[self.requested]}, '
                               f'not {WRENCH}')
            name = self.requested
        elif not wrench_topics:
            raise BagError(f'{self.path}: no {WRENCH} topic; topics: {topics}')
        elif len(wrench_topics) > 1:
            raise BagError(f'{self.path}: several {WRENCH} topics, choose one with --topic: {wrench_topics}')
        else:
            name = wrench_topics[0]
        connections = [c for c in self._reader.connections if c.topic == name]
        if self.ros1:
            for c in connections:
                if c.digest != ROS1_WRENCH_MD5:
                    raise BagError(f'{self.path}: topic {name!r} declares {WRENCH} with a non-standard '
                                   f'definition (md5 {c.digest}, expected {ROS1_WRENCH_MD5})')
        self._connections = connections
        first: Connection = connections[0]
        return first

    @property
    def topic(self) -> str:
        """The selected topic."""
        assert self.connection is not None, 'open the bag first'
        return self.connection.topic

    @property
    def count(self) -> int:
        """Number of messages on the selected topic."""
        return sum(c.msgcount for c in self._connections)

    def _decode(self, raw: bytes) -> Any:
        if self.ros1:
            return NOETIC.deserialize_ros1(raw, WRENCH)
        return JAZZY.deserialize_cdr(raw, WRENCH)

    def chunks(self, size: int = 4096) -> Iterator[WrenchChunk]:
        """The selected topic's samples in log-time order, ``size`` at a time."""
        rows: list[tuple[int, int, int, str, tuple[float, ...]]] = []
        index = 0
        try:
            for _, timestamp, raw in self._reader.messages(connections=self._connections):
                try:
                    msg = self._decode(raw)
                except (SerdeError, ValueError, IndexError, KeyError) as exc:
                    raise BagError(f'{self.path}: message {index} on {self.topic!r} cannot be decoded as '
                                   f'{WRENCH}: {exc}') from None
                f, t = msg.wrench.force, msg.wrench.torque
                rows.append((timestamp, msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id,
                             (f.x, f.y, f.z, t.x, t.y, t.z)))
                index += 1
                if len(rows) == size:
                    yield _chunk(rows)
                    rows = []
        except (Reader1Error, Reader2Error, OSError, EOFError) as exc:
            raise BagError(f'{self.path}: read failed after {index} messages (corrupt or truncated?): '
                           f'{exc}') from None
        if rows:
            yield _chunk(rows)


def _chunk(rows: list[tuple[int, int, int, str, tuple[float, ...]]]) -> WrenchChunk:
    values = np.array([r[4] for r in rows], dtype=np.float64)
    return WrenchChunk(
        np.array([r[0] for r in rows], dtype=np.int64), np.array([r[1] for r in rows], dtype=np.int64),
        np.array([r[2] for r in rows], dtype=np.int64), [r[3] for r in rows], values[:, :3], values[:, 3:])
