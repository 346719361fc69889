"""``contact_state_replay``: classify a recorded wrench bag offline, or republish it.

Offline, every sample goes through the same :class:`.Estimator` as the node
(sensor_pose, reaction_sign, plane, frame_id, epsilon), so the compatible
lists equal what the node would publish for the same messages.
"""

from __future__ import annotations

import argparse
import csv
from dataclasses import dataclass, field
import json
from pathlib import Path
import sys
import time
from typing import IO, Any, Sequence, TextIO

import numpy as np
from tqdm import tqdm

from ..errors import InputError, TaskError
from ..estimation.estimator import OK, STATUS_NAMES, Estimator, build_config
from ..estimation.fusion import Fusion, fusion_settings
from ..estimation.payload import forward_filled
from ..estimation.poses import planar_pose
from ..io.bags import PoseTrack, WrenchBag, WrenchChunk, read_poses
from ..io.textfiles import open_output
from . import ACCEPT_PARTIAL, check_output_path, check_picture_path, checked_params_file, exit_code
from .timeline import Timeline

OUTPUT_SUFFIXES = ('.csv', '.jsonl')
#: --output names that mean standard output.
STDOUT_NAMES = ('-', '/dev/stdout')
#: Publish mode: the accepted speed factors (a factor of 1e-300 would sleep for ever).
RATE_MIN, RATE_MAX = 1e-3, 1e3
#: Publish mode: the default of ``--delay``, seconds to wait after a subscriber appears, for
#: discovery to finish on its side (DDS matching is not symmetric: the subscriber may match this
#: publisher later than this publisher matches it, and a volatile subscriber misses what came before).
SETTLE = 0.5
#: Publish mode: seconds to stay after the last message before the wait for acknowledgements.
LINGER = 0.2


@dataclass
class ReplaySummary:
    """Counts of one replay."""

    samples: int = 0
    classified: int = 0
    skipped: dict[str, int] = field(default_factory=lambda: {name: 0 for name in STATUS_NAMES[1:]})
    empty: int = 0
    uninformative: int = 0
    poses: int = 0                 #: poses used
    bad_poses: int = 0             #: poses with NaN/inf or a zero quaternion
    configuration_used: int = 0    #: classified samples that a fresh pose filtered
    estimate_changes: int = 0


#: Columns of the CSV output (the JSON Lines keys are the same, with the stamp as an object).
CSV_COLUMNS = ('bag_time_ns', 'sec', 'nanosec', 'frame_id', 'fx', 'fy', 'tau', 'status', 'compatible',
               'minimal', 'uninformative', 'fused', 'estimate', 'estimate_probability')


@dataclass
class Row:
    """One sample's results (the fused and estimate fields are empty for a skipped sample)."""

    status: str
    compatible: list[str]
    minimal: list[str]
    uninformative: bool
    fused: list[str]
    estimate: str
    probability: float | None


class _Writer:
    """Per-sample rows to CSV (lists joined by ';') or JSON Lines."""

    def __init__(self, handle: IO[str], suffix: str) -> None:
        self.handle = handle
        self.csv = csv.writer(handle) if suffix == '.csv' else None
        if self.csv:
            self.csv.writerow(CSV_COLUMNS)

    def row(self, chunk: WrenchChunk, i: int, wrench: np.ndarray, row: Row) -> None:
        if self.csv:
            self.csv.writerow([int(chunk.bag_time[i]), int(chunk.sec[i]), int(chunk.nanosec[i]),
                               chunk.frame_ids[i], *(f'{v:.9g}' for v in wrench), row.status,
                               ';'.join(row.compatible), ';'.join(row.minimal), int(row.uninformative),
                               ';'.join(row.fused), row.estimate,
                               '' if row.probability is None else f'{row.probability:.6g}'])
        else:
            self.handle.write(json.dumps({
                'bag_time_ns': int(chunk.bag_time[i]),
                'stamp': {'sec': int(chunk.sec[i]), 'nanosec': int(chunk.nanosec[i])},
                'frame_id': chunk.frame_ids[i], 'wrench': [float(v) for v in wrench],
                'status': row.status, 'compatible': row.compatible, 'minimal': row.minimal,
                'uninformative': row.uninformative, 'fused': row.fused, 'estimate': row.estimate,
                'estimate_probability': row.probability}) + '\n')


class _Poses:
    """The bag's poses, handed to the fusion in log-time order as the samples pass them."""

    def __init__(self, track: PoseTrack | None, plane: str) -> None:
        self.track = track
        self.plane = plane
        self.next = 0
        #: Each logged pose's orientation, an unusable one replaced by the latest usable before it.
        self.orientations, self.known = forward_filled(track.orientation if track is not None else np.zeros((0, 4)))

    def payload(self, estimator: Estimator, bag_time: np.ndarray) -> np.ndarray | None:
        """(N, 6): the payload's reading at each sample, from the latest pose logged before it.

        None: the estimator's own (no pose stream, or the payload does not turn with it).  Zero before the
        first pose.
        """
        if self.track is None or not estimator.config.payload.from_pose:
            return None
        k = np.searchsorted(self.track.bag_time, bag_time, side='right') - 1
        rows = np.zeros((len(bag_time), 6))
        has = k >= 0
        has[has] = self.known[k[has]]
        if has.any():
            rows[has] = estimator.config.payload.readings(self.orientations[k[has]])
        return rows

    def feed(self, fusion: Fusion, until_ns: int, summary: ReplaySummary) -> None:
        """Set every pose logged up to ``until_ns`` (the node would have received them by then)."""
        track = self.track
        if track is None:
            return
        while self.next < len(track) and track.bag_time[self.next] <= until_ns:
            k = self.next
            self.next += 1
            pose = planar_pose(track.position[k], track.orientation[k], self.plane)
            if pose is None:
                summary.bad_poses += 1
                continue
            fusion.set_pose(pose, float(track.stamp[k]))
            summary.poses += 1



def replay(bag: WrenchBag, estimator: Estimator, writer: _Writer | None, timeline: Timeline | None,
           progress: bool | None = None, fusion: Fusion | None = None, poses: PoseTrack | None = None,
           ) -> ReplaySummary:
    """Classify every sample of ``bag``'s topic, streaming, exactly as the node would.

    With ``fusion``, the fused set and (if it tracks) the estimate of each
    sample too, with the bag's ``poses`` set as the samples pass their log times.
    """
    summary = ReplaySummary()
    names = estimator.names
    feeder = _Poses(poses, estimator.config.sensor.plane)
    last_estimate = -1
    with tqdm(total=bag.count, unit='msg', disable=progress is False if progress is not None else None,
              file=sys.stderr, desc=bag.topic) as bar:
        for chunk in bag.chunks():
            batch = estimator.classify(chunk.force, chunk.torque, chunk.frame_ids,
                                       payload=feeder.payload(estimator, chunk.bag_time))
            ok = batch.status == OK
            summary.samples += len(chunk)
            summary.classified += int(ok.sum())
            summary.empty += int((ok & ~batch.compatible.any(axis=1)).sum())
            summary.uninformative += int(batch.uninformative.sum())
            for code, name in enumerate(STATUS_NAMES[1:], start=1):
                summary.skipped[name] += int((batch.status == code).sum())
            estimates = np.full(len(chunk), -1)
            fused_rows: dict[int, tuple[list[str], str, float | None]] = {}
            if fusion is not None:
                for start, stop in _pose_groups(chunk.bag_time, feeder):
                    feeder.feed(fusion, int(chunk.bag_time[start]), summary)
                    rows = start + np.flatnonzero(ok[start:stop])
                    if not len(rows):
                        continue
                    fused = fusion.update(batch.compatible[rows], chunk.stamp[rows])
                    summary.configuration_used += int(fused.configuration_used.sum())
                    for k, i in enumerate(rows.tolist()):
                        e = int(fused.estimate[k])
                        estimates[i] = e
                        if e >= 0 and e != last_estimate:
                            summary.estimate_changes += last_estimate >= 0
                            last_estimate = e
                        fused_rows[i] = ([n for n, on in zip(names, fused.fused[k]) if on],
                                         names[e] if e >= 0 else '',
                                         float(fused.posterior[k, e]) if e >= 0 else None)
            if writer:
                for i in range(len(chunk)):
                    fused_names, estimate, probability = fused_rows.get(i, ([], '', None))
                    writer.row(chunk, i, batch.wrench[i], Row(
                        STATUS_NAMES[batch.status[i]], batch.names(i, names), batch.names(i, names, 'minimal'),
                        bool(batch.uninformative[i]), fused_names, estimate, probability))
            if timeline is not None:
                timeline.add(chunk.stamp[ok], batch.compatible[ok],
                             estimates[ok] if fusion is not None and fusion.tracker is not None else None,
                             batch.minimal[ok], batch.wrench[ok])
            bar.update(len(chunk))
    return summary


def _pose_groups(bag_time: np.ndarray, feeder: _Poses) -> list[tuple[int, int]]:
    """Runs of a chunk's samples between two logged poses: one fusion update each."""
    track = feeder.track
    if track is None or feeder.next >= len(track):
        return [(0, len(bag_time))]
    cut = np.searchsorted(bag_time, track.bag_time[feeder.next:], side='left')
    edges = sorted({0, len(bag_time), *(int(c) for c in cut if 0 < c < len(bag_time))})
    return list(zip(edges[:-1], edges[1:]))


def publish(bag: WrenchBag, topic: str, rate: float | None, wait: float, out: TextIO,
            delay: float = SETTLE) -> int:
    """Republish the bag's messages on ``topic``, paced by log time (``rate`` None: no pacing).

    Waits up to ``wait`` seconds for a subscriber and then ``delay`` seconds more; at the end,
    :data:`LINGER` seconds, then up to ``wait`` seconds (at least 1) until every reliable subscriber
    has acknowledged every message.
    """
    from geometry_msgs.msg import WrenchStamped  # noqa: PLC0415
    import rclpy  # noqa: PLC0415 - only publish mode needs ROS
    from rclpy.duration import Duration  # noqa: PLC0415
    from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: PLC0415

    from ..ros.messages import wrench_msg  # noqa: PLC0415
    from ..ros.shutdown import interrupted_when_shut_down, shut_down  # noqa: PLC0415

    rclpy.init()
    sent = 0
    try:
        with interrupted_when_shut_down():
            node = rclpy.create_node('contact_state_replay')
            pub = node.create_publisher(WrenchStamped, topic,
                                        QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
            deadline = time.monotonic() + wait
            while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
                time.sleep(0.05)
            if pub.get_subscription_count() == 0:
                print(f'warning: nobody subscribes to {topic!r}; publishing anyway', file=out)
            else:
                time.sleep(delay)   # the subscriber may match this publisher later than we match it
            start_wall: float | None = None
            start_bag = 0
            for chunk in bag.chunks():
                for i in range(len(chunk)):
                    if rate is not None:
                        if start_wall is None:
                            start_wall, start_bag = time.monotonic(), int(chunk.bag_time[i])
                        due = start_wall + (int(chunk.bag_time[i]) - start_bag) * 1e-9 / rate
                        pause = due - time.monotonic()
                        if pause > 0:
                            time.sleep(pause)
                    pub.publish(wrench_msg(chunk.force[i], chunk.torque[i], chunk.frame_ids[i],
                                           int(chunk.sec[i]), int(chunk.nanosec[i])))
                    sent += 1
            subscribers = pub.get_subscription_count()
            # A best-effort subscriber acknowledges nothing, so the wait below ends at once for it: the
            # last messages may still be on their way out, and leaving now loses them (the last one was lost
            # in 9 of 15 runs without this pause).
            time.sleep(LINGER)
            ack_wait = max(wait, 1.0)
            ack_deadline = time.monotonic() + ack_wait
            acked = False   # in short waits, so that Ctrl-C still ends the tool at once
            while not acked and time.monotonic() < ack_deadline:
                acked = pub.wait_for_all_acked(Duration(seconds=0.1))
            node.destroy_node()
    finally:
        shut_down()   # (a Ctrl-C's own shutdown may race this one)
    print(f'published {sent} messages from {bag.topic!r} on {topic!r}', file=out)
    if not acked:
        print(f'warning: not every subscriber ({subscribers}) acknowledged every message '
              f'within {ack_wait:g} s', file=out)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``contact_state_replay``."""
    parser = argparse.ArgumentParser(
        prog='contact_state_replay',
        description='Classify the WrenchStamped messages of a bag (rosbag2 sqlite3/mcap or ROS 1) '
                    'offline, as the node would; or republish them on a topic.')
    parser.add_argument('bag', help='rosbag2 folder (or .mcap/.db3 bag) or ROS 1 .bag file')
    parser.add_argument('--task', help='task YAML file (overrides task_file from --params-file)')
    parser.add_argument('--params-file', help='ROS params file for the node (epsilon, sensor_pose, ...)')
    parser.add_argument('--topic', help='WrenchStamped topic (needed when the bag has several)')
    parser.add_argument('--accept-partial', action='store_true', help=ACCEPT_PARTIAL)
    parser.add_argument('--pose-topic', metavar='TOPIC',
                        help='PoseStamped topic of the bag with the moving part\'s measured pose: the '
                             'configuration test narrows each sample\'s compatible set (the fused column)')
    parser.add_argument('--no-tracking', action='store_true',
                        help='no tracker: the estimate columns stay empty (the fused set is still given)')
    parser.add_argument('--output', help='per-sample results: OUT.csv or OUT.jsonl, or - (or /dev/stdout) for '
                                         'standard output with --format (the summary then goes to standard error)')
    parser.add_argument('--format', choices=('csv', 'jsonl'),
                        help='the format of --output (default: from its suffix; needed for - and /dev/stdout)')
    parser.add_argument('--plot', help='timeline PNG: situations against time')
    parser.add_argument('--progress', action=argparse.BooleanOptionalAction, default=None,
                        help='progress bar (default: when standard error is a terminal)')
    parser.add_argument('--publish', nargs='?', const='wrench', metavar='TOPIC',
                        help='instead of classifying, publish the messages on TOPIC (default: wrench)')
    pace = parser.add_mutually_exclusive_group()
    pace.add_argument('--rate', type=float, default=1.0,
                      help='publish speed factor (default 1: recorded pace)')
    pace.add_argument('--as-fast-as-possible', action='store_true', help='publish without pacing')
    parser.add_argument('--wait', type=float, default=5.0,
                        help='publish: seconds to wait for a subscriber, and at the end for its acknowledgements')
    parser.add_argument('--delay', type=float, default=SETTLE,
                        help=f'publish: seconds to wait after a subscriber has appeared, before the first message, '
                             f'so that it has matched this publisher too (default {SETTLE:g})')
    return parser


def check_topic(name: str) -> str:
    """``name`` if it is a valid ROS topic name, else InputError with rclpy's reason."""
    from rclpy.exceptions import InvalidTopicNameException  # noqa: PLC0415 - only publish mode needs ROS
    from rclpy.validate_topic_name import validate_topic_name  # noqa: PLC0415

    try:
        validate_topic_name(name)
    except InvalidTopicNameException as exc:
        reason = str(exc).splitlines()[0].removeprefix('Invalid topic name: ').rstrip(':')
        raise InputError(f'--publish: {name!r} is not a valid topic name: {reason}') from None
    return name


def run(args: argparse.Namespace) -> int:
    """The tool, from parsed arguments; raises BagError, InputError or TaskError."""
    if args.publish is not None:
        if not (RATE_MIN <= args.rate <= RATE_MAX):   # also refuses nan
            raise InputError(f'--rate must be between {RATE_MIN:g} and {RATE_MAX:g} (a speed factor), '
                             f'got {args.rate:g}')
        if not (0 <= args.wait <= 3600):
            raise InputError(f'--wait must be between 0 and 3600 s, got {args.wait:g}')
        if not (0 <= args.delay <= 3600):
            raise InputError(f'--delay must be between 0 and 3600 s, got {args.delay:g}')
        check_topic(args.publish)
        with WrenchBag(args.bag, args.topic, accept_partial=args.accept_partial) as bag:
            return publish(bag, args.publish, None if args.as_fast_as_possible else args.rate, args.wait,
                           sys.stdout, delay=args.delay)
    values: dict[str, Any] = checked_params_file(args.params_file) if args.params_file else {}
    if args.task:
        values['task_file'] = args.task
    if not values.get('task_file'):
        raise TaskError('no task: give --task or a params file with task_file')
    if args.no_tracking:
        values['tracking.enabled'] = False
    estimator = Estimator(build_config(values))
    fusion = Fusion(estimator.config.task, fusion_settings(estimator.config.values))
    to_stdout = args.output in STDOUT_NAMES
    suffix = f'.{args.format}' if args.format else (Path(args.output).suffix if args.output and not to_stdout else '')
    if args.output and suffix not in OUTPUT_SUFFIXES:
        raise InputError(f'--output: {args.output!r} must end in .csv or .jsonl' if not to_stdout else
                         f'--output {args.output}: give --format csv or --format jsonl')
    if args.plot:
        check_picture_path(args.plot, '--plot')   # before the work, not after it
    if args.output and not to_stdout:
        check_output_path(args.output, '--output')
    report = sys.stderr if to_stdout else sys.stdout   # (standard output holds the rows)
    timeline = Timeline(estimator.config.task.situation_names) if args.plot else None
    poses = read_poses(args.bag, args.pose_topic, args.accept_partial) if args.pose_topic else None
    with WrenchBag(args.bag, args.topic, accept_partial=args.accept_partial) as bag:
        if to_stdout:
            summary = replay(bag, estimator, _Writer(sys.stdout, suffix), timeline, args.progress, fusion, poses)
        elif args.output:
            with open_output(args.output, 'per-sample results', newline='') as handle:
                summary = replay(bag, estimator, _Writer(handle, suffix), timeline, args.progress, fusion, poses)
        else:
            summary = replay(bag, estimator, None, timeline, args.progress, fusion, poses)
        topic = bag.topic
    if timeline is not None:
        timeline.plot(args.plot, f'{Path(args.bag).name} {topic}: {estimator.config.task.name}')
    print(f'{args.bag} {topic}: {summary.samples} samples, {summary.classified} classified, '
          f'{summary.skipped["non_finite"]} non-finite, '
          f'{summary.skipped["frame_mismatch"]} in another frame, '
          f'{summary.empty} with no compatible situation, {summary.uninformative} uninformative', file=report)
    if poses is not None:
        print(f'{args.pose_topic}: {summary.poses} poses used, {summary.bad_poses} not finite; '
              f'configuration filtered {summary.configuration_used} samples', file=report)
    payload = estimator.config.payload
    if payload.active:
        print(f'payload: {payload.describe(poses is not None or not payload.from_pose)}'
              + ('' if poses is not None or not payload.from_pose else
                 ' (give --pose-topic: its orientations turn the payload)'), file=report)
    if fusion.tracker is not None:
        tracker = fusion.tracker
        print(f'estimate: {summary.estimate_changes} changes; at the end '
              f'{tracker.estimate_name or "none (no situation compatible)"} '
              f'(probability {tracker.probability:.3f})', file=report)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; exit code 2 for a bad bag, task, params file or argument."""
    args = build_parser().parse_args(argv)
    return exit_code(lambda: run(args))


if __name__ == '__main__':
    sys.exit(main())
