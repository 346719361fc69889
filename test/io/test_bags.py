"""Reading WrenchStamped streams from rosbag2 (sqlite3, mcap) and ROS 1 bags."""

from pathlib import Path

from bag_helpers import NOETIC, WRENCH, make_wrench, write_bag
import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Writer1

from contact_state_estimator.io.bags import BagError, WrenchBag

SHARED = Path(__file__).resolve().parents[3] / 'shared' / 'data' / 'real'
FORMATS = ['sqlite3', 'mcap', 'ros1']
SAMPLES = [(10**9 + 10**7 * i, 'block', (i, -i, 0.5), (0.1, 0.2, 0.01 * i)) for i in range(25)]


@pytest.mark.parametrize('fmt', FORMATS)
def test_reads_every_format_in_order_with_stamps(tmp_path, fmt):
    path = write_bag(tmp_path / 'b', fmt, SAMPLES)
    with WrenchBag(path) as bag:
        assert bag.topic == '/wrench' and bag.count == 25
        chunks = list(bag.chunks(size=10))
    assert [len(c) for c in chunks] == [10, 10, 5]
    force = np.vstack([c.force for c in chunks])
    torque = np.vstack([c.torque for c in chunks])
    assert force[:, 0].tolist() == list(range(25)) and torque[:, 2] == pytest.approx([0.01 * i for i in range(25)])
    assert chunks[0].sec[3] == 1 and chunks[0].nanosec[3] == 3 * 10**7
    assert chunks[0].frame_ids[0] == 'block'


@pytest.mark.parametrize('fmt', FORMATS)
def test_several_wrench_topics_need_a_choice(tmp_path, fmt):
    path = write_bag(tmp_path / 'b', fmt, SAMPLES, others={'/other': SAMPLES[:3]})
    with pytest.raises(BagError, match='several geometry_msgs/msg/WrenchStamped topics, choose one with --topic'):
        with WrenchBag(path):
            pass
    with WrenchBag(path, '/other') as bag:
        assert bag.count == 3


@pytest.mark.parametrize('fmt', FORMATS)
def test_topic_that_is_not_a_wrench_or_missing(tmp_path, fmt):
    path = write_bag(tmp_path / 'b', fmt, SAMPLES, string_topic='/chatter')
    with pytest.raises(BagError, match="topic '/chatter' is std_msgs/msg/String, not geometry_msgs"):
        with WrenchBag(path, '/chatter'):
            pass
    with pytest.raises(BagError, match="no topic '/nope'"):
        with WrenchBag(path, '/nope'):
            pass


def test_no_wrench_topic(tmp_path):
    path = write_bag(tmp_path / 'b', 'sqlite3', [], topic='/w', string_topic='/chatter')
    with WrenchBag(path) as bag:   # an empty wrench topic is still a wrench topic
        assert bag.count == 0 and list(bag.chunks()) == []


def test_missing_and_non_bag_paths(tmp_path):
    with pytest.raises(BagError, match='no such bag'):
        WrenchBag(tmp_path / 'none.bag')
    junk = tmp_path / 'junk.bag'
    junk.write_bytes(b'not a bag at all' * 10)
    with pytest.raises(BagError, match='bag'):
        with WrenchBag(junk):
            pass
    folder = tmp_path / 'empty_dir'
    folder.mkdir()
    with pytest.raises(BagError, match='not a readable bag'):
        WrenchBag(folder)


@pytest.mark.parametrize('fmt', FORMATS)
def test_truncated_bag_is_a_clear_error(tmp_path, fmt):
    path = write_bag(tmp_path / 'b', fmt, SAMPLES * 40)
    target = path if fmt == 'ros1' else next(p for p in path.iterdir() if p.suffix in ('.db3', '.mcap'))
    data = target.read_bytes()
    target.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagError):
        with WrenchBag(path) as bag:
            for _ in bag.chunks():
                pass


def test_ros1_connection_with_a_foreign_definition_is_refused(tmp_path):
    path = tmp_path / 'odd.bag'
    with Writer1(path) as writer:
        conn = writer.add_connection('/wrench', WRENCH, msgdef='float64 x\n', md5sum='0' * 32)
        writer.write(conn, 1, NOETIC.serialize_ros1(make_wrench(NOETIC, 1, '', (1, 2, 3), (4, 5, 6)), WRENCH))
    with pytest.raises(BagError, match='non-standard definition'):
        with WrenchBag(path):
            pass


def test_rosbag2_embedded_definition_is_not_trusted(tmp_path):
    from bag_helpers import JAZZY
    from rosbags.rosbag2 import Writer as Writer2
    path = tmp_path / 'lying'
    with Writer2(path, version=9) as writer:
        conn = writer.add_connection('/wrench', WRENCH, msgdef='float64 only_this\n', rihs01='RIHS01_' + '0' * 64)
        writer.write(conn, 5, JAZZY.serialize_cdr(make_wrench(JAZZY, 5, 'f', (1, 2, 3), (4, 5, 6)), WRENCH))
    with WrenchBag(path) as bag:
        (chunk,) = list(bag.chunks())
    assert chunk.force.tolist() == [[1, 2, 3]] and chunk.torque.tolist() == [[4, 5, 6]]


@pytest.mark.skipif(not SHARED.is_dir(), reason='shared real bags not present')
@pytest.mark.parametrize(('name', 'topic', 'count'), [
    ('ur3_wrench.bag', '/wrench', 7718), ('ur3_wrench_noforces.bag', '/wrench', 2462),
    ('hebi_bag.bag', 'herbie/ee_wrench', 2946)])
def test_real_bags_read_completely(name, topic, count):
    with WrenchBag(SHARED / name) as bag:
        assert bag.topic == topic and bag.count == count
        assert sum(len(c) for c in bag.chunks()) == count
