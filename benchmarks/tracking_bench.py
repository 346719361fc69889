"""Section 7: the current situation on labelled sequences (accuracy, flicker, delay) and its cost.

Sequences come from the shipped generator (contact_state_estimator.tasks.sequences): the corner
task's four chains from free to seated, three seeds each, at 1 kHz with Mini45 noise, outliers,
near-zero-force pauses and a 250 Hz pose stream; and a chain that goes to seated and back (breaking
contacts), reported apart.  Four methods see the same samples:

- minimal: the per-sample minimal set when it is a single situation (else no answer: wrong);
- force filter: the tracker on the force-compatible sets alone;
- configuration filter: the tracker on the configuration-compatible sets alone;
- fused filter: the tracker on their intersection (what the node publishes).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import time

import numpy as np

from contact_state_estimator import load_task
from contact_state_estimator.estimation.fusion import Fusion, FusionSettings
from contact_state_estimator.estimation.tracking import Tracker, TrackingSettings
from contact_state_estimator.tasks.configuration import ConfigurationTest, PlanarPose
from contact_state_estimator.tasks.sequences import CORNER_CHAINS, MINI45_EPS, LabelledSequence, SequenceGenerator

BACK_AND_FORTH = [('free', 0.4), ('v1_on_floor', 0.5), ('bottom_on_floor', 0.5), ('seated', 0.6),
                  ('bottom_on_floor', 0.5), ('free', 0.4)]
METHODS = ('minimal', 'force filter', 'configuration filter', 'fused filter')


@dataclass
class Metrics:
    correct: int = 0
    total: int = 0
    ambiguous_correct: int = 0
    ambiguous: int = 0
    estimate_changes: int = 0
    true_changes: int = 0

    def __post_init__(self) -> None:
        self.delays: list[float] = []

    def add(self, seq: LabelledSequence, estimate: np.ndarray, ambiguous: np.ndarray) -> None:
        hit = estimate == seq.truth
        self.correct += int(hit.sum())
        self.total += len(hit)
        self.ambiguous_correct += int(hit[ambiguous].sum())
        self.ambiguous += int(ambiguous.sum())
        self.estimate_changes += int(np.count_nonzero(np.diff(estimate)))
        changes = np.flatnonzero(np.diff(seq.truth)) + 1
        self.true_changes += len(changes)
        ends = [*changes[1:], len(seq.truth)]
        for start, end in zip(changes, ends):
            found = np.flatnonzero(estimate[start:end] == seq.truth[start])
            self.delays.append(float(seq.stamps[start + found[0]] - seq.stamps[start]) if len(found) else np.inf)

    def row(self, name: str) -> str:
        delays = np.array(self.delays)
        missed = int(np.count_nonzero(~np.isfinite(delays)))
        ordered = np.sort(delays)   # inf (never) sorts last; np.percentile would mix it into nan
        median_value = ordered[(len(ordered) - 1) // 2] if len(ordered) else np.inf
        median = f'{median_value * 1e3:.0f} ms' if np.isfinite(median_value) else 'never'
        p95 = ordered[max(int(np.ceil(0.95 * len(ordered))) - 1, 0)] if len(ordered) else np.inf
        p95_text = f'{p95 * 1e3:.0f} ms' if np.isfinite(p95) else 'never'
        amb = f'{100 * self.ambiguous_correct / self.ambiguous:.1f} %' if self.ambiguous else 'n/a'
        return (f'| {name} | {100 * self.correct / self.total:.2f} % | {amb} | '
                f'{self.estimate_changes / max(self.true_changes, 1):.2f} | {median} | {p95_text} | '
                f'{missed} of {len(delays)} |')


def _flags(task, seq: LabelledSequence, test: ConfigurationTest) -> tuple[np.ndarray, np.ndarray]:
    force = task.classify_batch(seq.wrenches, np.asarray(MINI45_EPS))
    poses = [test.compatible(PlanarPose(*p)) for p in seq.poses]
    latest = np.searchsorted(seq.pose_stamps, seq.stamps, side='right') - 1
    configuration = np.ones_like(force)
    have = latest >= 0
    configuration[have] = np.array(poses)[latest[have]]
    return force, configuration


def _track(task, flags: np.ndarray, stamps: np.ndarray) -> np.ndarray:
    tracker = Tracker(task, TrackingSettings())
    return np.array([tracker.step(row, float(t)) for row, t in zip(flags, stamps)])


def section_tracking(quick: bool) -> list[str]:
    task = load_task(Path(__file__).resolve().parents[1] / 'config' / 'tasks' / 'block_in_corner.yaml')
    generator = SequenceGenerator(task)
    settings = FusionSettings()
    seeds = range(1) if quick else range(3)
    sets = {'free to seated (4 chains)': [generator.generate(chain, 100 * i + s)
                                          for i, chain in enumerate(CORNER_CHAINS.values()) for s in seeds],
            'to seated and back': [generator.generate(BACK_AND_FORTH, 900 + s) for s in seeds]}
    test = ConfigurationTest(task.geometry, [s.contacts for s in task.situations], settings.bounds)
    lines = ['## 7. The current situation: labelled sequences', '',
             'Corner task, sequences from `contact_state_estimator.tasks.sequences` at 1 kHz: physical '
             'wrenches at poses inside the model, Mini45 noise (0.8 epsilon), 0.2 % outliers (20 epsilon), '
             'near-zero-force pauses of 40 ms, poses at 250 Hz with noise within the node\'s default bound '
             f'({settings.bounds.position * 1e3:g} mm, {settings.bounds.orientation:g} rad). Tracker defaults. '
             '"Ambiguous" samples are those whose per-sample minimal set is not one situation; flicker is '
             'estimate changes over true changes; delay is from a true change to the first sample that '
             'names the new situation.', '']
    solve_start = time.perf_counter()
    prepared = {name: [(seq, *_flags(task, seq, test)) for seq in seqs] for name, seqs in sets.items()}
    solve_time = time.perf_counter() - solve_start
    for name, items in prepared.items():
        samples = sum(len(seq.stamps) for seq, _, _ in items)
        lines += [f'### {name}: {len(items)} sequences, {samples:,} samples', '',
                  '| method | accuracy | on ambiguous samples | flicker | delay median | delay p95 | '
                  'transitions never detected |', '|---|---|---|---|---|---|---|']
        metrics = {m: Metrics() for m in METHODS}
        for seq, force, configuration in items:
            minimal = task.minimal_flags(force)
            single = minimal.sum(axis=1) == 1
            ambiguous = ~single
            answers = {
                'minimal': np.where(single, np.argmax(minimal, axis=1), -1),
                'force filter': _track(task, force, seq.stamps),
                'configuration filter': _track(task, configuration, seq.stamps),
                'fused filter': _track(task, force & configuration, seq.stamps),
            }
            for method, estimate in answers.items():
                metrics[method].add(seq, estimate, ambiguous)
        lines += [metrics[m].row(m) for m in METHODS] + ['']
    # Cost: the tracker per sample (the node's single-sample path), and the configuration test per pose.
    seq, force, configuration = prepared['free to seated (4 chains)'][0]
    fusion = Fusion(task, settings)
    fusion.set_pose(PlanarPose(*seq.poses[0]), float(seq.pose_stamps[0]))
    times = []
    for row, stamp in zip(force, seq.stamps):
        start = time.perf_counter()
        fusion.update_one(row, float(stamp))
        times.append(time.perf_counter() - start)
    times_us = np.array(times) * 1e6
    cold = ConfigurationTest(task.geometry, [s.contacts for s in task.situations], settings.bounds)
    per_cell = []
    for p in seq.poses[::25]:
        start = time.perf_counter()
        cold.compatible(PlanarPose(*p))
        per_cell.append(time.perf_counter() - start)
    cells = np.array(per_cell) * 1e3
    total_poses = sum(len(s.poses) for items in prepared.values() for s, _, _ in items)
    lines += ['### Cost', '',
              '| what | median | p99 | N |', '|---|---|---|---|',
              f'| tracker and fusion, one sample (`Fusion.update_one`) | {np.median(times_us):.1f} µs | '
              f'{np.percentile(times_us, 99):.1f} µs | {len(times_us)} |',
              f'| configuration test, one new pose cell (`ConfigurationTest.compatible`, cold) | '
              f'{np.median(cells):.1f} ms | {np.percentile(cells, 99):.1f} ms | {len(cells)} |', '',
              f'All sequences: {total_poses:,} poses fell in {test.solved} cells, solved in {solve_time:.1f} s '
              f'with the force classification; every other pose was a cache hit.']
    return lines
