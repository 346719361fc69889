"""Section 7: the current situation on labelled sequences from an independent physical model, and its cost.

Sequences come from ``test/physical_sequences.py`` (its own physics, not the package's generator): three
geometric tasks, random chains that break contacts as often as they make them (several at once too),
dwells of 100-300 ms, small forces, 0.5-1 % outliers, free stretches of noise only; each sequence with
and without its pose stream.  Two methods see the same fused flags:

- **filter**: the node's tracker with its defaults (what ``contact_estimate`` publishes);
- **rule**: the memoryless rule, the unique minimal fused situation, else the previous estimate.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import time

import numpy as np
from physical_sequences import EPS, TASK_FILES, Generator, Sequence, Settings

from contact_state_estimator import load_task
from contact_state_estimator.estimation.fusion import FusionSettings
from contact_state_estimator.estimation.tracking import NONE, Tracker, TrackingSettings
from contact_state_estimator.tasks.configuration import ConfigurationTest, PlanarPose

METHODS = ('filter', 'rule')
#: A change into a situation that is decisive for this long (s) must be reached (the target).
DECISIVE_SPAN = 0.02


@dataclass
class Metrics:
    """One method's figures over sequences."""

    correct: int = 0
    total: int = 0
    decisive_correct: int = 0
    decisive: int = 0
    estimate_changes: int = 0
    true_changes: int = 0
    delays: list[float] = field(default_factory=list)
    decisive_misses: int = 0   #: changes never reached into a situation decisive for DECISIVE_SPAN or more
    accuracies: list[float] = field(default_factory=list)   #: each sequence's accuracy

    def add(self, seq: Sequence, estimate: np.ndarray, decisive: np.ndarray) -> None:
        hit = estimate == seq.truth
        self.accuracies.append(float(hit.mean()))
        self.correct += int(hit.sum())
        self.total += len(hit)
        self.decisive_correct += int(hit[decisive].sum())
        self.decisive += int(decisive.sum())
        self.estimate_changes += int(np.count_nonzero(np.diff(estimate)))
        starts = np.flatnonzero(np.diff(seq.truth)) + 1
        self.true_changes += len(starts)
        ends = [*starts[1:], len(seq.truth)]
        dt = float(np.median(np.diff(seq.stamps)))
        for start, end in zip(starts, ends):
            found = np.flatnonzero(hit[start:end])
            self.delays.append(float(seq.stamps[start + found[0]] - seq.stamps[start]) if len(found) else np.inf)
            if not len(found) and _longest_run(decisive[start:end]) * dt >= DECISIVE_SPAN:
                self.decisive_misses += 1

    @property
    def accuracy(self) -> float:
        return self.correct / max(self.total, 1)

    @property
    def decisive_accuracy(self) -> float:
        return self.decisive_correct / max(self.decisive, 1)

    @property
    def flicker(self) -> float:
        return self.estimate_changes / max(self.true_changes, 1)

    def delay(self, q: float) -> float:
        ordered = np.sort(np.array(self.delays))   # inf (never) sorts last
        return float(ordered[max(int(np.ceil(q * len(ordered))) - 1, 0)]) if len(ordered) else np.inf

    @property
    def missed(self) -> int:
        return int(np.count_nonzero(~np.isfinite(self.delays)))

    def row(self, name: str, share: float) -> str:
        def ms(v: float) -> str:
            return f'{v * 1e3:.0f} ms' if np.isfinite(v) else 'never'
        return (f'| {name} | {100 * self.accuracy:.1f} % | {100 * self.decisive_accuracy:.1f} % | '
                f'{100 * share:.1f} % | {self.flicker:.2f} | {ms(self.delay(0.5))} | {ms(self.delay(0.95))} | '
                f'{self.missed} of {len(self.delays)} ({self.decisive_misses} decisive) |')


def _longest_run(mask: np.ndarray) -> int:
    best = run = 0
    for v in mask.tolist():
        run = run + 1 if v else 0
        best = max(best, run)
    return best


def fused_flags(task, seq: Sequence, test: ConfigurationTest | None, timeout: float = 0.1) -> np.ndarray:
    """Each sample's fused flags: force (the box), and the latest pose's configuration where fresh enough."""
    force = task.classify_batch(seq.wrenches, np.asarray(EPS))
    if test is None or not len(seq.pose_stamps):
        return force
    flags = np.array([test.compatible(PlanarPose(*p)) for p in seq.poses])
    latest = np.searchsorted(seq.pose_stamps, seq.stamps, side='right') - 1
    fresh = (latest >= 0) & (seq.stamps - seq.pose_stamps[np.maximum(latest, 0)] <= timeout)
    out = force.copy()
    out[fresh] &= flags[latest[fresh]]
    return out


def minimal_of(task, fused: np.ndarray) -> np.ndarray:
    """(N, S): the minimal situations of each sample's fused set."""
    return task.minimal_flags(fused)


def memoryless(minimal: np.ndarray, start: int) -> np.ndarray:
    """The rule: the unique minimal fused situation, else the previous estimate (``start`` before any)."""
    out = np.empty(len(minimal), dtype=np.int64)
    current = start
    unique = minimal.sum(axis=1) == 1
    which = np.argmax(minimal, axis=1)
    for k in range(len(minimal)):
        if unique[k]:
            current = int(which[k])
        out[k] = current
    return out


def track(task, fused: np.ndarray, stamps: np.ndarray, settings: TrackingSettings) -> np.ndarray:
    tracker = Tracker(task, settings)
    return np.array([tracker.step(row, float(t)) for row, t in zip(fused, stamps)])


def evaluate(task, seq: Sequence, test: ConfigurationTest | None, settings: TrackingSettings) -> dict[str, object]:
    """Both methods on one sequence: their estimates and the decisive samples."""
    fused = fused_flags(task, seq, test)
    minimal = minimal_of(task, fused)
    rows = np.arange(len(seq.truth))
    decisive = (minimal.sum(axis=1) == 1) & minimal[rows, seq.truth]
    return {'filter': track(task, fused, seq.stamps, settings),
            'rule': memoryless(minimal, task.situation_names.index('free')),
            'decisive': decisive}


def section_tracking(quick: bool) -> list[str]:
    from bench import Level
    seeds = range(1) if quick else range(Level.pick(6, 16))
    settings = FusionSettings()
    lines = ['## 7. The current situation: labelled sequences from an independent physical model', '',
             'From `test/physical_sequences.py`: joint poses from the independent least-squares sampler, forces in '
             'the actual cones at the actual points, noise within epsilon '
             f'({", ".join(f"{e:g}" for e in EPS)}), 0.5-1 % outliers of 5-40 epsilon, random chains breaking '
             'contacts as often as making them (several at once too), dwells of 100-300 ms, a quarter of the '
             'contacts carrying small forces, free stretches of noise only; poses at 500 Hz with noise within the '
             'node\'s default bounds. Tracker defaults. "Decisive": the truth is the only minimal fused situation; '
             '"rule share" is the share of samples where it is; flicker is estimate changes over true changes; '
             'delay is from a true change to the first sample that names it; a missed change is never named in its '
             f'segment ("decisive": into a situation decisive for {DECISIVE_SPAN * 1e3:.0f} ms or more).', '']
    costs: dict[str, tuple[float, float]] = {}
    for name in (['block_on_slope'] if quick else TASK_FILES):   # (a quick run: the smallest task, one seed)
        task = load_task(TASK_FILES[name])
        generator = Generator(name, Settings(segments=6) if quick else None)
        start = time.perf_counter()
        sequences = [generator.generate(100 + s) for s in seeds]
        made = time.perf_counter() - start
        test = ConfigurationTest(task.geometry, [s.contacts for s in task.situations], settings.bounds)
        for poses in (True, False):
            metrics = {m: Metrics() for m in METHODS}
            share_num = share_den = 0
            for seq in sequences:
                result = evaluate(task, seq if poses else seq.without_poses(), test if poses else None,
                                  TrackingSettings(eps=EPS))
                decisive = result['decisive']
                share_num += int(decisive.sum())
                share_den += len(decisive)
                for m in METHODS:
                    metrics[m].add(seq, result[m], decisive)
            samples = sum(len(s.stamps) for s in sequences)
            lines += [f'### {name}, {"with" if poses else "without"} poses: {len(sequences)} sequences, '
                      f'{samples:,} samples ({len(task.situations)} situations; made in {made:.0f} s)', '',
                      '| method | accuracy | where decisive | rule share | flicker | delay median | delay p95 | '
                      'changes missed |', '|---|---|---|---|---|---|---|---|']
            lines += [metrics[m].row(m, share_num / max(share_den, 1)) for m in METHODS] + ['']
            margins = [100 * (f - r) for f, r in zip(metrics['filter'].accuracies, metrics['rule'].accuracies)]
            lines += [f'Per sequence, the filter\'s accuracy is at or above the rule\'s in '
                      f'{sum(d >= 0 for d in margins)} of {len(margins)} (filter minus rule: '
                      f'{min(margins):+.1f} to {max(margins):+.1f} points).', '']
        costs[f'{name} ({len(task.situations)} situations)'] = _step_cost(task)
    lines += ['### Cost of one tracker step', '', '| task | compiled | numpy |', '|---|---|---|']
    for label, (fast, slow) in costs.items():
        lines.append(f'| {label} | {fast:.1f} µs | {slow:.1f} µs |')
    return lines


def _step_cost(task) -> tuple[float, float]:
    """Median µs of one Tracker.step, compiled and numpy."""
    rng = np.random.default_rng(0)
    flags = rng.uniform(size=(2000, len(task.situations))) < 0.4
    out = []
    for compiled in (True, False):
        tracker = Tracker(task, TrackingSettings(eps=EPS))
        if not compiled:
            tracker.loops = None
        times = []
        for k, row in enumerate(flags):
            t = time.perf_counter()
            tracker.step(row, k * 1e-3)
            times.append(time.perf_counter() - t)
        out.append(float(np.median(times[100:])) * 1e6)
    return out[0], out[1]


def _unused(estimate: np.ndarray) -> np.ndarray:   # (NONE is a wrong answer: no situation index equals it)
    return estimate == NONE
