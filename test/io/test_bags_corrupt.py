"""Corrupt and odd bags (issue 11): a one-line BagError, or a loud warning when partial reads are accepted."""

from __future__ import annotations

import sqlite3

from bag_helpers import JAZZY, NOETIC, WRENCH, make_wrench, write_bag
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

from contact_state_estimator.io.bags import BagError, WrenchBag


def samples(n: int) -> list:
    return [(10**9 + i * 10**6, 'block', (0.1 * i, 1.0, 0.0), (0.0, 0.0, 0.01)) for i in range(n)]


def read_all(path, **kwargs) -> int:
    with WrenchBag(path, **kwargs) as bag:
        return sum(len(chunk) for chunk in bag.chunks())


def one_line(info: pytest.ExceptionInfo[BagError]) -> str:
    text = str(info.value)
    assert '\n' not in text
    return text


def _mcap(tmp_path, n: int, compressed: bool):
    path = tmp_path / ('zstd' if compressed else 'plain')
    writer = Writer2(path, version=9, storage_plugin=StoragePlugin.MCAP)
    if compressed:
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer:
        conn = writer.add_connection('/wrench', WRENCH, typestore=JAZZY)
        for t, frame, force, torque in samples(n):
            writer.write(conn, t, JAZZY.serialize_cdr(make_wrench(JAZZY, t, frame, force, torque), WRENCH))
    return path, next(path.glob('*.mcap'))


def _flip(file, start_fraction: float, count: int = 64) -> None:
    data = bytearray(file.read_bytes())
    start = int(len(data) * start_fraction)
    for i in range(start, min(start + count, len(data))):
        data[i] ^= 0xFF
    file.write_bytes(bytes(data))


def test_a_zstd_mcap_with_flipped_bytes(tmp_path):
    path, file = _mcap(tmp_path, 3000, compressed=True)
    _flip(file, 0.3)
    with pytest.raises(BagError) as info:
        read_all(path)
    assert str(path) in one_line(info)


def test_an_uncompressed_mcap_read_partially_is_an_error_unless_accepted(tmp_path, capsys):
    path, file = _mcap(tmp_path, 3000, compressed=False)
    _flip(file, 0.5, 16)
    with pytest.raises(BagError) as info:
        read_all(path)
    text = one_line(info)
    assert 'of the 3000 messages the bag declares' in text or 'read failed' in text, text
    try:
        got = read_all(path, accept_partial=True)
    except BagError as exc:   # corrupted where it cannot be skipped: still an error, never silence
        assert 'read failed' in str(exc)
    else:
        assert got < 3000
        assert f'read {got} of the 3000 messages' in capsys.readouterr().err


@pytest.mark.parametrize('value', ["'text'", '42'])
def test_a_sqlite_data_column_of_the_wrong_type(tmp_path, value):
    path = write_bag(tmp_path / 'b', 'sqlite3', samples(5))
    db = next(path.glob('*.db3'))
    with sqlite3.connect(db) as con:
        con.execute(f'UPDATE messages SET data = {value} WHERE id = 3')
    with pytest.raises(BagError) as info:
        read_all(path)
    assert 'cannot be decoded' in one_line(info) and '--accept-partial' in str(info.value)


def test_accepted_undecodable_messages_are_skipped_and_counted_loudly(tmp_path, capsys):
    path = write_bag(tmp_path / 'b', 'sqlite3', samples(5))
    with sqlite3.connect(next(path.glob('*.db3'))) as con:
        con.execute("UPDATE messages SET data = X'00010000DEAD' WHERE id = 2")
    assert read_all(path, accept_partial=True) == 4
    assert 'skipped 1 message(s) that do not decode, the first: message 1' in capsys.readouterr().err


def test_a_sqlite_bag_with_a_wrong_schema_is_not_zero_samples(tmp_path):
    path = write_bag(tmp_path / 'b', 'sqlite3', samples(5))
    db = next(path.glob('*.db3'))
    with sqlite3.connect(db) as con:
        con.execute('ALTER TABLE messages RENAME COLUMN topic_id TO topic')
    with pytest.raises(BagError) as info:
        read_all(path)
    one_line(info)


def test_a_sqlite_bag_missing_rows_says_so(tmp_path):
    path = write_bag(tmp_path / 'b', 'sqlite3', samples(10))
    db = next(path.glob('*.db3'))
    with sqlite3.connect(db) as con:
        con.execute('DELETE FROM messages WHERE id > 4')
    with pytest.raises(BagError, match='read 4 of the 10 messages'):
        read_all(path)


def test_a_ros1_topic_with_two_types_keeps_its_wrenches(tmp_path):
    path = tmp_path / 'mixed.bag'
    with Writer1(path) as writer:
        text = writer.add_connection('/wrench', 'std_msgs/msg/String', typestore=NOETIC)
        wrench = writer.add_connection('/wrench', WRENCH, typestore=NOETIC)
        writer.write(text, 1, NOETIC.serialize_ros1(NOETIC.types['std_msgs/msg/String'](data='x'),
                                                   'std_msgs/msg/String'))
        for t, frame, force, torque in samples(4):
            writer.write(wrench, t, NOETIC.serialize_ros1(make_wrench(NOETIC, t, frame, force, torque), WRENCH))
    with WrenchBag(path) as bag:
        assert bag.topics() == {'/wrench': f'std_msgs/msg/String, {WRENCH}'}
        assert bag.count == 4
        assert sum(len(c) for c in bag.chunks()) == 4


@pytest.mark.parametrize('name', ['upper.BAG', 'no_extension', 'other.dat'])
def test_a_ros1_bag_is_known_by_its_content(tmp_path, name):
    path = write_bag(tmp_path / 'b', 'ros1', samples(3))
    renamed = path.rename(tmp_path / name)
    assert read_all(renamed) == 3


def test_a_file_that_is_no_bag_at_all(tmp_path):
    junk = tmp_path / 'notes.txt'
    junk.write_text('hello\n')
    with pytest.raises(BagError, match='not a bag'):
        WrenchBag(junk)
    with pytest.raises(BagError, match='not a bag'):
        WrenchBag('/dev/zero')
