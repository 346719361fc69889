#!/usr/bin/env python3
"""Regenerate the shipped example data in ``config/examples/`` (seeded, so reproducible).

``python scripts/make_examples.py [--check]``: ``--check`` compares instead of
writing and exits 1 when a shipped file differs from what this script makes
(the test suite runs it so, after any model change).
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from contact_state_estimator.tasks.sequences import CORNER_CHAINS, LabelledSequence, SequenceGenerator  # noqa: E402
from contact_state_estimator.tasks.synthetic import labelled_samples  # noqa: E402
from contact_state_estimator.tasks.taskfile import load_task  # noqa: E402

TASK = ROOT / 'config' / 'tasks' / 'block_in_corner.yaml'
WRENCHES = ROOT / 'config' / 'examples' / 'block_in_corner_wrenches.csv'
#: The ATI Mini45 preset's epsilon (config/sensors/ati_mini45_si_145_5.yaml).
MINI45_EPS = (0.0625, 0.0625, 0.000665)
SEED = 2026
#: The shipped labelled recording: a rosbag2 (mcap) bag with /wrench and /pose, and its labels.
SEQUENCE_BAG = ROOT / 'config' / 'examples' / 'block_in_corner_sequence'
SEQUENCE_LABELS = ROOT / 'config' / 'examples' / 'block_in_corner_sequence_labels.csv'
SEQUENCE_CHAIN, SEQUENCE_SEED = 'via_v1', 1
#: Header stamps of the recording start here (s): a plausible clock, not zero.
T0 = 1_800_000_000


def example_sequence() -> LabelledSequence:
    """The labelled sequence of the shipped recording (corner task, Mini45 epsilon, 1 kHz, poses at 250 Hz)."""
    return SequenceGenerator(load_task(TASK)).generate(CORNER_CHAINS[SEQUENCE_CHAIN], SEQUENCE_SEED)


def sequence_labels(seq: LabelledSequence) -> str:
    """Its labels CSV: start,end,situation in seconds from the first message's header stamp."""
    lines = ['start,end,situation']
    origin = float(seq.stamps[0])
    lines += [f'{a - origin:.3f},{b - origin:.3f},{name}' for a, b, name in seq.segments]
    return '\n'.join(lines) + '\n'


def _stamp(t: float) -> tuple[int, int]:
    ns = round((T0 + t) * 1e9)
    return ns // 10**9, ns % 10**9


def write_sequence_bag(seq: LabelledSequence, path: Path) -> None:
    """The sequence as a bag: WrenchStamped on /wrench (frame block), PoseStamped on /pose (frame corner)."""
    import math
    import shutil

    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    if path.exists():
        shutil.rmtree(path)
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    events = [(float(s), 'w', k) for k, s in enumerate(seq.stamps)] + \
        [(float(s), 'p', k) for k, s in enumerate(seq.pose_stamps)]
    with writer:
        wrench = writer.add_connection('/wrench', 'geometry_msgs/msg/WrenchStamped', typestore=store)
        pose = writer.add_connection('/pose', 'geometry_msgs/msg/PoseStamped', typestore=store)
        for stamp, kind, k in sorted(events):
            sec, nanosec = _stamp(stamp)
            time_msg = t['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec)
            if kind == 'w':
                fx, fy, tau = (float(v) for v in seq.wrenches[k])
                v3 = t['geometry_msgs/msg/Vector3']
                msg = t['geometry_msgs/msg/WrenchStamped'](
                    header=t['std_msgs/msg/Header'](stamp=time_msg, frame_id='block'),
                    wrench=t['geometry_msgs/msg/Wrench'](force=v3(x=fx, y=fy, z=0.0), torque=v3(x=0.0, y=0.0, z=tau)))
                writer.write(wrench, sec * 10**9 + nanosec, store.serialize_cdr(msg, 'geometry_msgs/msg/WrenchStamped'))
            else:
                x, y, yaw = (float(v) for v in seq.poses[k])
                msg = t['geometry_msgs/msg/PoseStamped'](
                    header=t['std_msgs/msg/Header'](stamp=time_msg, frame_id='corner'),
                    pose=t['geometry_msgs/msg/Pose'](
                        position=t['geometry_msgs/msg/Point'](x=x, y=y, z=0.0),
                        orientation=t['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=math.sin(yaw / 2),
                                                                      w=math.cos(yaw / 2))))
                writer.write(pose, sec * 10**9 + nanosec, store.serialize_cdr(msg, 'geometry_msgs/msg/PoseStamped'))


def _read_bag(path: Path) -> tuple[np.ndarray, np.ndarray, Any] | None:
    """A shipped bag's /wrench force and torque (N, 3) and its /pose track; None if it cannot be read."""
    from contact_state_estimator.io.bags import WrenchBag, read_poses

    try:
        with WrenchBag(path, '/wrench') as bag:
            chunks = list(bag.chunks())
        poses = read_poses(path, '/pose')
    except Exception:  # noqa: BLE001 - any problem means: regenerate
        return None
    return np.vstack([c.force for c in chunks]), np.vstack([c.torque for c in chunks]), poses


def sequence_bag_matches(seq: LabelledSequence, path: Path) -> bool:
    """Whether the shipped bag holds this sequence (compared by content: bag bytes carry library versions)."""
    read = _read_bag(path)
    if read is None:
        return False
    force, torque, poses = read
    planar = np.column_stack([force[:, 0], force[:, 1], torque[:, 2]])
    return planar.shape == seq.wrenches.shape and bool(np.allclose(planar, seq.wrenches, atol=1e-12)) and \
        len(poses) == len(seq.poses) and bool(np.allclose(poses.position[:, :2], seq.poses[:, :2], atol=1e-12))


def example_wrenches() -> str:
    """Three noisy model wrenches per situation of the corner task, 10 ms apart, as CSV text."""
    task = load_task(TASK)
    rows = labelled_samples(np.random.default_rng(SEED), task, np.array(MINI45_EPS), 3)
    lines = ['t,fx,fy,tau,label']
    for i, (label, w) in enumerate(rows):
        lines.append(f'{i * 0.01:.2f},{w[0]:.6f},{w[1]:.6f},{w[2]:.6f},{label}')
    return '\n'.join(lines) + '\n'


#: The shipped payload recording: a 1 kg tool turned by +-0.3 rad about each axis with 4 pushes, the task plane
#: vertical (zx), /wrench and /pose at 200 Hz for 6 s (docs/payload.md: contact_state_tune payload).
PAYLOAD_BAG = ROOT / 'config' / 'examples' / 'turning_payload'
PAYLOAD_SEED = 40


def payload_recording() -> Any:
    """The shipped payload recording's readings (estimation.payload_recording)."""
    from contact_state_estimator.estimation.payload import Payload
    from contact_state_estimator.estimation.payload_recording import turning_payload
    truth = Payload(1.0, (0.012, -0.008, 0.06), (0.0, 0.0, -9.81), 'pose', (0.0, 0.0, 0.0, 1.0), 'zx', 0.0)
    noise = (MINI45_EPS[0],) * 3 + (MINI45_EPS[2],) * 3
    return turning_payload(truth, (0.4, -1.1, 2.5, 0.03, -0.02, 0.011), noise, seconds=6.0, rate=200.0, pushes=4,
                           seed=PAYLOAD_SEED)


def payload_bag_matches(path: Path) -> bool:
    """Whether the shipped payload bag holds :func:`payload_recording` (by content)."""
    rec = payload_recording()
    read = _read_bag(path)
    if read is None:
        return False
    force, torque, poses = read
    return force.shape == rec.force.shape and bool(np.allclose(force, rec.force, atol=1e-12)) and \
        bool(np.allclose(torque, rec.torque, atol=1e-12)) and \
        bool(np.allclose(poses.orientation, rec.orientation, atol=1e-12))


def write_payload_bag(path: Path) -> None:
    """The payload recording as a bag (io.bag_writer)."""
    import shutil

    from contact_state_estimator.io.bag_writer import write_recording
    if path.exists():
        shutil.rmtree(path)
    rec = payload_recording()
    write_recording(path, rec.times, rec.force, rec.torque, rec.orientation, start=float(T0), mcap=True,
                    compress=True)


def main(argv: list[str] | None = None) -> int:
    """Write (or with ``--check`` compare) every example file."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--check', action='store_true', help='compare with the shipped files, write nothing')
    args = parser.parse_args(argv)
    stale = []
    seq = example_sequence()
    for path, text in ((WRENCHES, example_wrenches()), (SEQUENCE_LABELS, sequence_labels(seq))):
        if args.check:
            if not path.is_file() or path.read_text(encoding='utf-8') != text:
                stale.append(path)
        else:
            path.write_text(text, encoding='utf-8')
            print(f'wrote {path.relative_to(ROOT)}')
    if args.check:
        if not sequence_bag_matches(seq, SEQUENCE_BAG):
            stale.append(SEQUENCE_BAG)
        if not payload_bag_matches(PAYLOAD_BAG):
            stale.append(PAYLOAD_BAG)
    else:
        write_sequence_bag(seq, SEQUENCE_BAG)
        print(f'wrote {SEQUENCE_BAG.relative_to(ROOT)}')
        write_payload_bag(PAYLOAD_BAG)
        print(f'wrote {PAYLOAD_BAG.relative_to(ROOT)}')
    for path in stale:
        print(f'stale: {path.relative_to(ROOT)} (run scripts/make_examples.py)', file=sys.stderr)
    return 1 if stale else 0


if __name__ == '__main__':
    sys.exit(main())
