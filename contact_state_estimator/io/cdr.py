"""Hand-written CDR for the two messages on the node's hot path.

- :func:`decode_wrenches` reads serialized ``geometry_msgs/msg/WrenchStamped``
  (as rclpy's raw takes return them) without building message objects.
- :class:`SituationsEncoder` writes ``contact_state_msgs/msg/ContactSituations``
  for ``Publisher.publish(bytes)``, with the situation names pre-encoded.

The layout is OMG CDR as ROS 2 serialises it: a 4-byte encapsulation header
(``00 01`` little-endian or ``00 00`` big-endian for XCDR1; ``00 07``/``00
06`` for XCDR2, whose largest alignment is 4), then each field aligned to its
size relative to the start of the payload.  Strings are a uint32 length
counting the terminating NUL, the UTF-8 bytes and the NUL.  Both are tested
against rclpy's own serialiser, including malformed input: anything that does
not parse is a :class:`CdrError`, never another exception.
"""

from __future__ import annotations

from dataclasses import dataclass
import struct
from typing import Iterable, Sequence

import numpy as np

from ..geometry.cones import BoolArray, FloatArray

#: Encapsulation kinds: (byte order, largest alignment).
_ENCAPSULATIONS = {b'\x00\x01': ('<', 8), b'\x00\x00': ('>', 8), b'\x00\x07': ('<', 4), b'\x00\x06': ('>', 4)}
#: The encapsulation this module writes (what Fast DDS uses for ROS 2 messages).
HEADER_LE = b'\x00\x01\x00\x00'
#: Longest frame_id accepted when decoding (a sanity bound against corrupt lengths).
MAX_STRING = 1 << 16


class CdrError(ValueError):
    """A message that is not valid CDR of the expected type."""


@dataclass
class Wrenches:
    """Decoded ``WrenchStamped`` messages as arrays; ``bad`` lists the ones that did not decode."""

    sec: list[int]
    nanosec: list[int]
    frames: list[str]
    force: FloatArray      #: (n, 3)
    torque: FloatArray     #: (n, 3)
    bad: list[tuple[int, str]]   #: (index in the input, reason)


def _pad(position: int, size: int) -> int:
    return (-position) % size


_STRUCTS: dict[str, tuple[struct.Struct, struct.Struct, struct.Struct]] = {
    order: (struct.Struct(order + 'iII'), struct.Struct(order + '6d'), struct.Struct(order + 'I'))
    for order in '<>'}


_LE_HEAD = struct.Struct('<4xiII')
_LE_SIX = struct.Struct('<6d')
_LE_SEVEN = struct.Struct('<7d')
_FRAMES: dict[bytes, str] = {}   #: decoded frame names (a few short ones; bounded)


def decode_wrench(data: bytes) -> tuple[int, int, str, tuple[float, ...]]:
    """(sec, nanosec, frame_id, (fx, fy, fz, tx, ty, tz)) of one serialized WrenchStamped."""
    return _decode_stamped(data, _LE_SIX, 6, 'the wrench')


def decode_pose(data: bytes) -> tuple[int, int, str, tuple[float, ...]]:
    """(sec, nanosec, frame_id, (x, y, z, qx, qy, qz, qw)) of one serialized PoseStamped."""
    return _decode_stamped(data, _LE_SEVEN, 7, 'the pose')


def _decode_stamped(data: bytes, doubles: struct.Struct, count: int, what: str) -> tuple[int, int, str,
                                                                                         tuple[float, ...]]:
    """A std_msgs/Header followed by ``count`` doubles (``doubles``: their little-endian struct)."""
    if data[:4] == HEADER_LE and len(data) >= 16:   # the usual case, in few steps
        sec, nanosec, length = _LE_HEAD.unpack_from(data)
        end = 16 + length
        start = 4 + ((12 + length + 7) & ~7)
        if 0 < length <= MAX_STRING and start + 8 * count <= len(data) and data[end - 1] == 0:
            raw = data[16:end - 1]
            frame = _FRAMES.get(raw)
            if frame is None:
                frame = _decode_frame(raw)
                if len(_FRAMES) < 64 and len(raw) <= 256:
                    _FRAMES[raw] = frame
            return sec, nanosec, frame, doubles.unpack_from(data, start)
    return _decode_checked(data, count, what)


def _decode_frame(raw: bytes) -> str:
    try:
        return raw.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise CdrError(f'frame_id is not UTF-8: {exc}') from None


def _decode_checked(data: bytes, count: int = 6, what: str = 'the wrench') -> tuple[int, int, str,
                                                                                    tuple[float, ...]]:
    """:func:`_decode_stamped` for any encapsulation, with a reason for every failure."""
    if len(data) < 4:
        raise CdrError(f'{len(data)} bytes: too short for a CDR encapsulation header')
    kind = _ENCAPSULATIONS.get(bytes(data[:2]))
    if kind is None:
        raise CdrError(f'unknown CDR encapsulation {bytes(data[:2]).hex()}')
    order, align = kind
    head, _, _ = _STRUCTS[order]
    values = struct.Struct(f'{order}{count}d')
    body = memoryview(data)[4:]
    if len(body) < 12:
        raise CdrError(f'{len(data)} bytes: too short for a Header')
    sec, nanosec, length = head.unpack_from(body, 0)
    if length == 0 or length > MAX_STRING:
        raise CdrError(f'frame_id length {length} is not valid')
    end = 12 + length
    if end > len(body):
        raise CdrError(f'frame_id of {length} bytes runs past the end ({len(body)} bytes)')
    if body[end - 1] != 0:
        raise CdrError('frame_id is not NUL-terminated')
    try:
        frame = bytes(body[12:end - 1]).decode('utf-8')
    except UnicodeDecodeError as exc:
        raise CdrError(f'frame_id is not UTF-8: {exc}') from None
    start = end + _pad(end, align)
    if start + 8 * count > len(body):
        raise CdrError(f'{len(data)} bytes: too short for {what}')
    return sec, nanosec, frame, values.unpack_from(body, start)


def decode_wrenches(messages: Sequence[bytes]) -> Wrenches:
    """Decode a batch; a message that fails is listed in ``bad`` and left out of the arrays."""
    sec: list[int] = []
    nanosec: list[int] = []
    frames: list[str] = []
    values: list[tuple[float, ...]] = []
    bad: list[tuple[int, str]] = []
    for i, data in enumerate(messages):
        try:
            s, ns, frame, six = decode_wrench(data)
        except CdrError as exc:
            bad.append((i, str(exc)))
            continue
        except (struct.error, TypeError, ValueError) as exc:   # not bytes at all
            bad.append((i, f'not a serialized message: {exc}'))
            continue
        sec.append(s)
        nanosec.append(ns)
        frames.append(frame)
        values.append(six)
    array = np.array(values, dtype=np.float64).reshape(-1, 6)
    return Wrenches(sec, nanosec, frames, array[:, :3], array[:, 3:], bad)


def encode_wrench(sec: int, nanosec: int, frame_id: str, values: Sequence[float]) -> bytes:
    """A serialized WrenchStamped (little-endian XCDR1), ``values`` = (fx, fy, fz, tx, ty, tz)."""
    frame = _string(frame_id)
    position = 8 + len(frame)
    return b''.join((HEADER_LE, _STAMP.pack(sec, nanosec), frame, b'\x00' * _pad(position, 8),
                     _LE_SIX.pack(*values)))


def encode_pose(sec: int, nanosec: int, frame_id: str, values: Sequence[float]) -> bytes:
    """A serialized PoseStamped (little-endian XCDR1), ``values`` = (x, y, z, qx, qy, qz, qw)."""
    frame = _string(frame_id)
    position = 8 + len(frame)
    return b''.join((HEADER_LE, _STAMP.pack(sec, nanosec), frame, b'\x00' * _pad(position, 8),
                     _LE_SEVEN.pack(*values)))


def _string(text: str) -> bytes:
    raw = text.encode('utf-8')
    return struct.pack('<I', len(raw) + 1) + raw + b'\x00'


class SituationsEncoder:
    """Serialises ``ContactSituations`` for one task, little-endian XCDR1.

    A message is the stamp, the frame_id, then a part that depends only on the
    sets and on where the frame_id ends (modulo 8, which fixes every padding
    after it), then the wrench.  Both the frame_id's bytes and that middle
    part are cached, apart: the middle of a set serves every frame.
    """

    #: Bound on the bytes held by the cache of encoded middles.
    CACHE_BYTES = 1 << 20

    def __init__(self, task: str, names: Sequence[str]) -> None:
        self._task = _string(task)
        self._names = [_string(n) for n in names]
        self._frames: dict[str, tuple[bytes, int]] = {}
        #: (where the frame_id's padded bytes end, modulo 8; compatible flags' bytes; uninformative) -> middle
        self._middles: dict[tuple[int, bytes, bool], bytes] = {}
        self._cached_bytes = 0

    def same_layout(self, other: SituationsEncoder) -> bool:
        """True when ``other`` encodes the same task and situation names (so its cached bytes hold here)."""
        return self._task == other._task and self._names == other._names

    def warm_from(self, other: SituationsEncoder) -> None:
        """Start from a copy of ``other``'s caches, when it encodes the same task and names; else do nothing.

        The cached bytes hold each set's minimal set too, so ``other`` must
        have served the same task (the caller checks: same names are not
        enough when a task file changed).  A parameter set that keeps the task
        builds a new encoder: with this, the sets already seen are not encoded
        again.  Safe while ``other`` is in use by another thread (each dict is
        copied in one step).
        """
        if not self.same_layout(other):
            return
        self._frames = dict(other._frames)
        self._middles = dict(other._middles)
        self._cached_bytes = sum(len(middle) + len(key[1]) for key, middle in self._middles.items())

    def framed(self, frame_id: str) -> tuple[bytes, int]:
        """The frame_id's bytes padded to 4, and where they end (after the stamp) modulo 8: 0 or 4."""
        cached = self._frames.get(frame_id)
        if cached is None:
            chunk = _string(frame_id)
            end = 8 + len(chunk)   # the frame_id starts after the stamp
            pad = _pad(end, 4)
            cached = (chunk + b'\x00' * pad, (end + pad) % 8)
            if len(self._frames) < 16 and len(chunk) <= 256:   # a few short frames, bounded
                self._frames[frame_id] = cached
        return cached

    def _middle(self, position: int, compatible: Sequence[int], minimal: Sequence[int],
                uninformative: bool) -> bytes:
        """From the task string (at ``position``, 0 or 4 modulo 8) to the padding before the wrench."""
        parts = [self._task]
        position += len(self._task)
        for indices in (compatible, minimal):
            pad = _pad(position, 4)
            parts.append(b'\x00' * pad + _UINT32.pack(len(indices)))
            position += pad + 4
            for index in indices:
                chunk = self._names[index]
                pad = _pad(position, 4)
                parts.append(b'\x00' * pad + chunk if pad else chunk)
                position += pad + len(chunk)
        parts.append(b'\x01' if uninformative else b'\x00')
        parts.append(b'\x00' * _pad(position + 1, 8))
        return b''.join(parts)

    def encode(self, sec: int, nanosec: int, frame_id: str, compatible: Sequence[int],
               minimal: Sequence[int], uninformative: bool, wrench: Sequence[float], samples: int) -> bytes:
        """The serialized message; ``compatible`` and ``minimal`` are situation indices."""
        return self.encode_prefix(sec, nanosec, frame_id, compatible, minimal, uninformative, wrench) + \
            with_samples(samples)

    def encode_flags(self, sec: int, nanosec: int, frame_id: str, compatible: BoolArray, minimal: BoolArray,
                     uninformative: bool, wrench: Sequence[float]) -> bytes:
        """:meth:`encode_prefix` from flag rows; ``minimal`` must be the task's minimal set of ``compatible``.

        The middle of the message depends only on the sets and on the frame_id's
        length modulo 8, so it is cached (bounded in bytes).
        """
        framed = self._frames.get(frame_id)   # (framed() inlined for the usual case: a known frame)
        frame, position = framed if framed is not None else self.framed(frame_id)
        key = (position, compatible.tobytes(), uninformative)
        middle = self._middles.get(key)
        if middle is None:
            middle = self.cache_middle(position, compatible, minimal, uninformative)
        return b''.join((HEADER_LE, _STAMP.pack(sec, nanosec), frame, middle, _WRENCH.pack(*wrench)))

    def cache_middle(self, position: int, compatible: BoolArray, minimal: BoolArray, uninformative: bool) -> bytes:
        """Encode and cache the middle of one set (``position``: 0 or 4, see :meth:`framed`); return it."""
        middle = self._middle(position, np.flatnonzero(compatible).tolist(), np.flatnonzero(minimal).tolist(),
                              uninformative)
        key = (position, compatible.tobytes(), uninformative)
        if self._cached_bytes + len(middle) + len(key[1]) > self.CACHE_BYTES:
            self._middles.clear()
            self._cached_bytes = 0
        self._middles[key] = middle
        self._cached_bytes += len(middle) + len(key[1])
        return middle

    def prepare(self, sets: Iterable[tuple[BoolArray, BoolArray, bool]]) -> None:
        """Encode ahead the middles of (compatible, minimal, uninformative) sets, for any frame_id."""
        for compatible, minimal, uninformative in sets:
            for position in (0, 4):
                if (position, compatible.tobytes(), uninformative) not in self._middles:
                    self.cache_middle(position, compatible, minimal, uninformative)

    def encode_prefix(self, sec: int, nanosec: int, frame_id: str, compatible: Sequence[int],
                      minimal: Sequence[int], uninformative: bool, wrench: Sequence[float]) -> bytes:
        """The message without its last field, ``samples`` (append :func:`with_samples`)."""
        frame, position = self.framed(frame_id)
        # samples follows: a uint32 at a 4-aligned position (it is, after 24 bytes of doubles)
        return b''.join((HEADER_LE, _STAMP.pack(sec, nanosec), frame,
                         self._middle(position, compatible, minimal, uninformative), _WRENCH.pack(*wrench)))


_UINT32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
_WRENCH = struct.Struct('<3d')


def with_samples(samples: int) -> bytes:
    """The last field of a ContactSituations: ``samples``."""
    return _UINT32.pack(samples)


class EstimateEncoder:
    """Serialises ``ContactEstimate`` for one task, little-endian XCDR1.

    :meth:`encode_prefix` gives the message up to its last field; :meth:`finish` appends
    ``samples`` (padded: the field before it is a string of any length).
    """

    def __init__(self, task: str, names: Sequence[str]) -> None:
        self._task = _string(task)
        self._names = [_string(n) for n in names]
        self._none = _string('')   #: the estimate's string when there is none (index -1)
        self._frames = SituationsEncoder(task, names)   # its bounded frame cache
        self._heads: dict[tuple[int, int], bytes] = {}   #: (frame_id's end modulo 8, estimate) -> bytes after it
        self._fused: dict[bytes, bytes] = {}             #: fused mask -> its string sequence

    def warm_from(self, other: EstimateEncoder) -> None:
        """Start from a copy of ``other``'s caches, when it encodes the same task and names; else do nothing."""
        if not self._frames.same_layout(other._frames):
            return
        self._frames.warm_from(other._frames)
        self._heads = dict(other._heads)
        self._fused = dict(other._fused)

    def prepare(self, fused_sets: Iterable[BoolArray]) -> None:
        """Encode ahead every estimate's strings (for any frame_id) and these fused masks."""
        for position in (0, 4):
            for estimate in range(-1, len(self._names)):
                self._head(position, estimate)
        for fused in fused_sets:
            self._fused_strings(fused)

    def _head(self, position: int, estimate: int) -> bytes:
        """The task and estimate strings, and the padding before ``probability`` (8-aligned).

        They follow the frame_id, whose end ``position`` (0 or 4, see
        :meth:`SituationsEncoder.framed`) fixes the padding.
        """
        key = (position, estimate)
        cached = self._heads.get(key)
        if cached is None:
            parts = []
            for chunk in (self._task, self._names[estimate] if estimate >= 0 else self._none):
                pad = _pad(position, 4)
                parts.append(b'\x00' * pad + chunk)
                position += pad + len(chunk)
            parts.append(b'\x00' * _pad(position, 8))
            cached = b''.join(parts)
            if len(self._heads) < CACHE_ENTRIES:
                self._heads[key] = cached
        return cached

    def _fused_strings(self, fused: Sequence[int] | np.ndarray) -> bytes:
        """``fused`` as a string sequence; it starts 8-aligned (after a double), so its bytes never vary."""
        mask = fused.tobytes() if isinstance(fused, np.ndarray) and fused.dtype == np.bool_ else None
        if mask is not None:
            cached = self._fused.get(mask)
            if cached is not None:
                return cached
            indices: list[int] = np.flatnonzero(fused).tolist()
        else:
            indices = [int(i) for i in fused]
        parts, position = [_UINT32.pack(len(indices))], 4
        for index in indices:
            chunk = self._names[index]
            pad = _pad(position, 4)
            parts.append(b'\x00' * pad + chunk)
            position += pad + len(chunk)
        out = b''.join(parts)
        if mask is not None and len(self._fused) < CACHE_ENTRIES:
            self._fused[mask] = out
        return out

    def encode_prefix(self, sec: int, nanosec: int, frame_id: str, estimate: int, probability: float,
                      posterior: Sequence[float] | np.ndarray, time_in_estimate: float,
                      fused: Sequence[int] | np.ndarray, configuration_used: bool, note: str) -> bytes:
        """Everything but ``samples``.

        ``estimate`` is a situation index; ``fused`` is a list of indices or a
        boolean mask over the situations; ``posterior`` a sequence or an array.
        """
        values = np.asarray(posterior, dtype='<f8')
        tail = self._fused_strings(fused)
        note_bytes = _string(note) if note else _EMPTY_STRING
        framed = self._frames._frames.get(frame_id)
        frame, position = framed if framed is not None else self._frames.framed(frame_id)
        pad = _pad(len(tail) + 1, 4)   # the tail starts at a multiple of 8; the flag is one byte
        # probability (8-aligned), the posterior's length, 4 bytes of padding (the doubles are 8-aligned
        # whether or not there are any), the posterior, time_in_estimate (8-aligned after doubles).
        return b''.join((HEADER_LE, _STAMP.pack(sec, nanosec), frame, self._head(position, estimate),
                         _PROBABILITY.pack(probability, len(values)), values.tobytes(),
                         _DOUBLE.pack(time_in_estimate), tail, b'\x01' if configuration_used else b'\x00',
                         b'\x00' * pad, note_bytes))

    @staticmethod
    def finish(prefix: bytes, samples: int) -> bytes:
        """The whole message: ``prefix`` and the ``samples`` field, aligned."""
        return prefix + b'\x00' * _pad(len(prefix) - 4, 4) + _UINT32.pack(samples)


_DOUBLE = struct.Struct('<d')
_PROBABILITY = struct.Struct('<dI4x')
_EMPTY_STRING = _string('')
#: Bound of each per-encoder cache (entries; keys are short): beyond it, values are encoded afresh.
CACHE_ENTRIES = 256
