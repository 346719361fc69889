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
import sys
from types import TracebackType
from typing import Any, Iterator

import numpy as np
from rosbags.interfaces import Connection
from rosbags.rosbag1 import Reader as Reader1
from rosbags.rosbag2 import Reader as Reader2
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


#: The first bytes of a ROS 1 bag file (whatever its name says).
ROS1_MAGIC = b'#ROSBAG V2.0'


def _is_ros1(path: Path) -> bool:
    """A ROS 1 bag, told by its content (a file starting with the ROS 1 magic), not its extension."""
    if not path.is_file():
        return False
    with open(path, 'rb') as handle:
        return handle.read(len(ROS1_MAGIC)) == ROS1_MAGIC


def open_reader(path: Path) -> tuple[bool, Any]:
    """(is ROS 1, an unopened rosbags reader) for a bag path, or BagError saying why it is no bag."""
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    if not path.is_dir() and not path.is_file():
        raise BagError(f'{path}: not a bag (neither a file nor a bag folder)')
    try:
        if _is_ros1(path):
            return True, Reader1(path)
        if path.is_file() and path.suffix.lower() not in ('.mcap', '.db3'):
            raise BagError(f'{path}: not a bag: a ROS 1 bag starts with {ROS1_MAGIC.decode()}, and a '
                           'rosbag2 bag is a folder (or a .mcap or .db3 file)')
        return False, Reader2(path)
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - any reader failure is a bad bag
        raise BagError(f'{path}: not a readable bag: {_reason(exc)}') from None


class WrenchBag:
    """A bag opened for one WrenchStamped topic: ``with WrenchBag(path) as bag: ...``."""

    def __init__(self, path: str | Path, topic: str | None = None, accept_partial: bool = False) -> None:
        """Open ``path`` (a rosbag2 folder, .mcap or .db3 file, or a ROS 1 bag of any name).

        ``accept_partial``: warn (on standard error) instead of failing when
        fewer messages can be read than the bag declares.
        """
        self.path = Path(path)
        self.requested = topic
        self.accept_partial = accept_partial
        self.read = 0   #: messages read so far
        self.undecodable = 0   #: messages skipped (with accept_partial) because they do not decode
        self.first_undecodable = ''
        self.ros1, self._reader = open_reader(self.path)
        self.connection: Connection | None = None

    def __enter__(self) -> WrenchBag:
        try:
            self._reader.open()
        except Exception as exc:  # noqa: BLE001 - any reader failure is a bad bag
            raise BagError(f'{self.path}: cannot open bag (corrupt or truncated?): {_reason(exc)}') from None
        self.connection = self._select()
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 trace: TracebackType | None) -> None:
        self._reader.close()

    def topics(self) -> dict[str, str]:
        """Every topic of the bag and its type(s) (a ROS 1 topic may have connections of several types)."""
        types: dict[str, list[str]] = {}
        for c in self._reader.connections:
            types.setdefault(c.topic, [])
            if c.msgtype not in types[c.topic]:
                types[c.topic].append(c.msgtype)
        return {topic: ', '.join(kinds) for topic, kinds in types.items()}

    def _select(self) -> Connection:
        topics = self.topics()
        wrench_topics = sorted({c.topic for c in self._reader.connections if c.msgtype == WRENCH})
        if self.requested is not None:
            if self.requested not in topics:
                raise BagError(f'{self.path}: no topic {self.requested!r}; topics: {sorted(topics)}')
            if self.requested not in wrench_topics:
                raise BagError(f'{self.path}: topic {self.requested!r} is {topics[self.requested]}, '
                               f'not {WRENCH}')
            name = self.requested
        elif not wrench_topics:
            raise BagError(f'{self.path}: no {WRENCH} topic; topics: {topics}')
        elif len(wrench_topics) > 1:
            raise BagError(f'{self.path}: several {WRENCH} topics, choose one with --topic: {wrench_topics}')
        else:
            name = wrench_topics[0]
        connections = [c for c in self._reader.connections if c.topic == name and c.msgtype == WRENCH]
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
        iterator = iter(self._reader.messages(connections=self._connections))
        while True:
            try:
                item = next(iterator)
            except StopIteration:
                break
            except Exception as exc:  # noqa: BLE001 - a reader or decompressor failure mid-bag
                raise BagError(f'{self.path}: read failed after {index} messages (corrupt or truncated?): '
                               f'{_reason(exc)}') from None
            _, timestamp, raw = item
            try:
                if not isinstance(raw, (bytes, bytearray, memoryview)):
                    raise TypeError(f'the payload is {type(raw).__name__}, not bytes')
                msg = self._decode(bytes(raw))
                f, t = msg.wrench.force, msg.wrench.torque
                values = (float(f.x), float(f.y), float(f.z), float(t.x), float(t.y), float(t.z))
                row = (int(timestamp), int(msg.header.stamp.sec), int(msg.header.stamp.nanosec),
                       str(msg.header.frame_id), values)
            except Exception as exc:  # noqa: BLE001 - whatever the payload is, it is not a WrenchStamped
                text = f'message {index} on {self.topic!r} cannot be decoded as {WRENCH}: {_reason(exc)}'
                if not self.accept_partial:
                    raise BagError(f'{self.path}: {text}; pass --accept-partial to skip such messages') from None
                self.undecodable += 1
                self.first_undecodable = self.first_undecodable or text
                index += 1
                continue
            rows.append(row)
            index += 1
            self.read = index
            if len(rows) == size:
                yield _chunk(rows)
                rows = []
        if rows:
            yield _chunk(rows)
        self._check_count(index)

    def _check_count(self, read: int) -> None:
        """Fewer messages than the bag declares is lost data: an error, or a loud warning if accepted."""
        declared = self.count
        if self.undecodable:
            print(f'warning: {self.path}: skipped {self.undecodable} message(s) that do not decode, the '
                  f'first: {self.first_undecodable}', file=sys.stderr)
        if read == declared:
            return
        text = (f'{self.path}: read {read} of the {declared} messages the bag declares on {self.topic!r} '
                '(corrupt or truncated?)')
        if not self.accept_partial:
            raise BagError(text + '; pass --accept-partial to use what could be read')
        print(f'warning: {text}; using what could be read', file=sys.stderr)


def _reason(exc: BaseException) -> str:
    """An exception as one short line, with its kind when its text alone says little."""
    text = str(exc).splitlines()[0].rstrip('.') if str(exc) else ''
    return f'{type(exc).__name__}: {text}' if text else type(exc).__name__


def _chunk(rows: list[tuple[int, int, int, str, tuple[float, ...]]]) -> WrenchChunk:
    values = np.array([r[4] for r in rows], dtype=np.float64)
    return WrenchChunk(
        np.array([r[0] for r in rows], dtype=np.int64), np.array([r[1] for r in rows], dtype=np.int64),
        np.array([r[2] for r in rows], dtype=np.int64), [r[3] for r in rows], values[:, :3], values[:, 3:])


POSE = 'geometry_msgs/msg/PoseStamped'


@dataclass
class PoseTrack:
    """The PoseStamped messages of one topic, in log-time order, as arrays."""

    bag_time: np.ndarray     #: (M,) log time, ns (int64)
    stamp: FloatArray        #: (M,) header stamps, s
    position: FloatArray     #: (M, 3)
    orientation: FloatArray  #: (M, 4) quaternion x, y, z, w

    def __len__(self) -> int:
        return len(self.bag_time)


def read_poses(path: str | Path, topic: str, accept_partial: bool = False) -> PoseTrack:
    """Every ``PoseStamped`` of ``topic`` (poses are few next to wrenches: read at once)."""
    bag = WrenchBag(path, None, accept_partial)   # the same opening and checks, for another type
    try:
        bag._reader.open()
    except Exception as exc:  # noqa: BLE001 - any reader failure is a bad bag
        raise BagError(f'{bag.path}: cannot open bag (corrupt or truncated?): {_reason(exc)}') from None
    try:
        topics = bag.topics()
        if topic not in topics:
            raise BagError(f'{bag.path}: no pose topic {topic!r}; topics: {sorted(topics)}')
        connections = [c for c in bag._reader.connections if c.topic == topic and c.msgtype == POSE]
        if not connections:
            raise BagError(f'{bag.path}: topic {topic!r} is {topics[topic]}, not {POSE}')
        rows: list[tuple[int, float, tuple[float, ...]]] = []
        declared = sum(c.msgcount for c in connections)
        skipped = 0
        try:
            for _, timestamp, raw in bag._reader.messages(connections=connections):
                try:
                    msg: Any = (NOETIC.deserialize_ros1(bytes(raw), POSE) if bag.ros1 else
                           JAZZY.deserialize_cdr(bytes(raw), POSE))
                    p, q = msg.pose.position, msg.pose.orientation
                    rows.append((int(timestamp), msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
                                 (float(p.x), float(p.y), float(p.z), float(q.x), float(q.y), float(q.z),
                                  float(q.w))))
                except Exception as exc:  # noqa: BLE001 - not a PoseStamped, whatever the bytes are
                    if not accept_partial:
                        raise BagError(f'{bag.path}: pose message {len(rows) + skipped} on {topic!r} cannot be '
                                       f'decoded as {POSE}: {_reason(exc)}; pass --accept-partial to skip '
                                       'such messages') from None
                    skipped += 1
        except BagError:
            raise
        except Exception as exc:  # noqa: BLE001 - a reader or decompressor failure mid-bag
            raise BagError(f'{bag.path}: pose read failed after {len(rows)} messages: {_reason(exc)}') from None
        if len(rows) + skipped != declared:
            text = f'{bag.path}: read {len(rows) + skipped} of the {declared} pose messages on {topic!r}'
            if not accept_partial:
                raise BagError(text + '; pass --accept-partial to use what could be read')
            print(f'warning: {text}; using what could be read', file=sys.stderr)
        if skipped:
            print(f'warning: {bag.path}: skipped {skipped} pose message(s) that do not decode', file=sys.stderr)
    finally:
        bag._reader.close()
    values = np.array([r[2] for r in rows], dtype=np.float64).reshape(-1, 7)
    return PoseTrack(np.array([r[0] for r in rows], dtype=np.int64), np.array([r[1] for r in rows]),
                     values[:, :3], values[:, 3:])
