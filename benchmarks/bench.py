"""Classification benchmarks: prints a markdown table and writes benchmarks/results/latest.md.

``make bench`` (``benchmarks/bench.py``): every section, with short runs (about 11 minutes on two cores).
``make bench-long`` (``--long``): the same with the full counts, durations and repeats, and the soaks
(10 minutes of RSS, the parameter storm): about two hours.  ``--quick`` is the test suite's smoke run
(not for figures).  Every figure is a median and a 99th percentile over N timed calls; candidates and
baselines of a section run in the same process, interleaved round by round, so ratios are measured
side by side in one run.
"""

from __future__ import annotations

import argparse
from itertools import combinations
import os
from pathlib import Path
import platform
import sys
import time
from typing import Callable

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'test'))   # the LP baseline is the test suite's reference

from baselines import NaiveShapely, lp_classify  # noqa: E402

from contact_state_estimator import Situation, Task, load_task  # noqa: E402
from contact_state_estimator.engines.lazy_paper import classify_one  # noqa: E402
from contact_state_estimator.tasks.synthetic import random_contact, random_wrenches  # noqa: E402

CORNER = ROOT / 'config' / 'tasks' / 'block_in_corner.yaml'
EPS = np.array([0.0625, 0.0625, 0.0007])
RESULTS = ROOT / 'benchmarks' / 'results' / 'latest.md'


class Level:
    """How long the library sections run: the default (``make bench``) or ``--long`` (``make bench-long``)."""

    long = False

    @classmethod
    def pick(cls, default: float, long: float) -> int:
        """The count for the default run, or for the long one."""
        return int(long if cls.long else default)


def machine() -> list[str]:
    """Header lines naming the machine and the versions."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                cpu = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    import scipy
    import shapely
    versions = f'numpy {np.__version__}, shapely {shapely.__version__}, scipy {scipy.__version__}'
    try:
        from importlib.metadata import version
        versions += f', rclpy {version("ros-jazzy-rclpy")}'
    except Exception:  # noqa: BLE001 - rclpy is optional here
        pass
    return [f'- machine: {cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}',
            f'- Python {platform.python_version()}; {versions}',
            f'- date: {time.strftime("%Y-%m-%d %H:%M:%S %Z")}']


def interleaved(candidates: dict[str, Callable[[], object]], calls: int, rounds: int = 5) -> dict[str, np.ndarray]:
    """Per-call seconds of each candidate, alternating candidates round by round."""
    times: dict[str, list[float]] = {name: [] for name in candidates}
    per_round = max(1, calls // rounds)
    for fn in candidates.values():
        fn()   # warm-up (caches, lazy kernels)
    for _ in range(rounds):
        for name, fn in candidates.items():
            for _ in range(per_round):
                start = time.perf_counter()
                fn()
                times[name].append(time.perf_counter() - start)
    return {name: np.array(v) for name, v in times.items()}


def fmt_time(seconds: float) -> str:
    """Human units."""
    if seconds < 1e-3:
        return f'{seconds * 1e6:.1f} µs'
    if seconds < 1:
        return f'{seconds * 1e3:.2f} ms'
    return f'{seconds:.2f} s'


def time_rows(results: dict[str, np.ndarray], reference: str | None = None) -> list[str]:
    """Table rows: name, median, p99, N and the ratio to ``reference``'s median."""
    rows = []
    base = float(np.median(results[reference])) if reference else None
    for name, t in results.items():
        median, p99 = float(np.median(t)), float(np.percentile(t, 99))
        ratio = f'{median / base:.1f}×' if base else ''
        rows.append(f'| {name} | {fmt_time(median)} | {fmt_time(p99)} | {len(t)} | {ratio} |')
    return rows


def one_contact_task() -> Task:
    corner = load_task(CORNER)
    contact = next(c for c in corner.contacts if c.name == 'v2_floor')
    return Task('one_contact', [contact], [Situation('v2_on_floor', ('v2_floor',))])


def random_200(rng: np.random.Generator) -> Task:
    contacts = [random_contact(rng, f'c{i}', kind) for i, kind in
                enumerate(['point', 'segment', 'triangle', 'point', 'segment', 'quad', 'point', 'segment',
                           'ray', 'point', 'segment'])]
    situations = [Situation('free', ())]
    for size in (1, 2, 3):
        situations += [Situation('+'.join(c), c) for c in combinations([c.name for c in contacts], size)]
    return Task('random_200', contacts, situations[:200])


def section_single(quick: bool) -> list[str]:
    rng = np.random.default_rng(1)
    corner = load_task(CORNER)
    tasks = {'1 situation, 1 contact': one_contact_task(), f'corner, {len(corner.situations)} situations': corner,
             'random, 200 situations': random_200(rng)}
    lines = ['## 1. One sample: `Task.classify`', '',
             '| task / engine | median | p99 | N | ratio to separating axis |', '|---|---|---|---|---|']
    calls = 60 if quick else Level.pick(800, 3000)
    for label, task in tasks.items():
        w = random_wrenches(rng, task, EPS, 1)[0]
        results = interleaved({
            f'{label}: separating_axis': lambda t=task, w=w: t.classify(w, EPS),
            f'{label}: paper (8)-(16), vectorised': lambda t=task, w=w: t.classify(w, EPS, engine='paper'),
            f'{label}: paper, lazy recursion with memo': lambda t=task, w=w: classify_one(t.domains, t.targets, w, EPS),
        }, calls)
        lines += time_rows(results, f'{label}: separating_axis')
    # Baselines on the corner task (slow: fewer calls).
    samples = random_wrenches(rng, corner, EPS, 8)
    naive = NaiveShapely(corner)
    state = {'i': 0}

    def next_sample() -> np.ndarray:
        state['i'] = (state['i'] + 1) % len(samples)
        return samples[state['i']]

    base = interleaved({
        'corner: separating_axis': lambda: corner.classify(next_sample(), EPS),
        'corner: naive shapely (U\' and G\' rebuilt per sample)': lambda: naive.classify(next_sample(), EPS),
        'corner: LP (scipy linprog per situation)': lambda: lp_classify(corner, next_sample(), EPS),
    }, 4 if quick else Level.pick(16, 40), rounds=2)
    lines += ['', 'Baselines, same samples, interleaved:', '',
              '| corner task | median | p99 | N | ratio to separating axis |', '|---|---|---|---|---|']
    lines += time_rows(base, 'corner: separating_axis')
    return lines


def section_batch(quick: bool) -> list[str]:
    corner = load_task(CORNER)
    rng = np.random.default_rng(2)
    lines = ['## 2. Batch: `Task.classify_batch` on the corner task', '',
             '| N | engine | median samples/s | p99 time per batch | runs |', '|---|---|---|---|---|']
    sizes = [1000, 10000] if quick else [1000, 10000, 100000] + ([1000000] if Level.long else [])
    for n in sizes:
        wrenches = random_wrenches(rng, corner, EPS, min(n, 20000))
        wrenches = np.resize(wrenches, (n, 3))
        runs = 3 if n >= 1000000 or quick else Level.pick(5, 7)
        engines = {'separating_axis': lambda w=wrenches: corner.classify_batch(w, EPS)}
        if n <= (10000 if quick or not Level.long else 100000):
            engines['paper'] = lambda w=wrenches: corner.classify_batch(w, EPS, engine='paper')
        results = interleaved(engines, runs, rounds=runs)
        for name, t in results.items():
            lines.append(f'| {n:.0e} | {name} | {n / float(np.median(t)):,.0f} | {fmt_time(float(np.percentile(t, 99)))} | '
                         f'{len(t)} |')
    return lines


def section_scaling(quick: bool) -> list[str]:
    rng = np.random.default_rng(3)
    big = random_200(rng)
    lines = ['## 3. Scaling', '', 'Time per sample against the number of situations (prefixes of the '
             'random 200-situation task). "no memo" runs the lazy recursion afresh for each situation, so '
             'shared subsets are re-tested.', '',
             '| situations | separating_axis | paper, vectorised | lazy, shared memo | lazy, no memo | memo gain |',
             '|---|---|---|---|---|---|']
    calls = 15 if quick else Level.pick(150, 600)
    for count in (1, 10, 50, 100, 200):
        task = Task('prefix', big.contacts, big.situations[:count])
        w = random_wrenches(rng, task, EPS, 1)[0]
        targets = task.targets
        results = interleaved({
            'sat': lambda t=task, w=w: t.classify(w, EPS),
            'paper': lambda t=task, w=w: t.classify(w, EPS, engine='paper'),
            'memo': lambda t=task, w=w, ks=targets: classify_one(t.domains, ks, w, EPS),
            'nomemo': lambda t=task, w=w, ks=targets: [classify_one(t.domains, [k], w, EPS) for k in ks],
        }, calls)
        med = {k: float(np.median(v)) for k, v in results.items()}
        lines.append(f'| {count} | {fmt_time(med["sat"])} | {fmt_time(med["paper"])} | {fmt_time(med["memo"])} | '
                     f'{fmt_time(med["nomemo"])} | {med["nomemo"] / med["memo"]:.1f}× |')
    lines += ['', 'Time per sample against contacts per situation (20 situations of exactly k of 6 '
              'random contacts):', '',
              '| contacts per situation | separating_axis | paper, vectorised | lazy, shared memo |',
              '|---|---|---|---|']
    contacts = [random_contact(rng, f'c{i}', kind) for i, kind in
                enumerate(['point', 'segment', 'triangle', 'segment', 'point', 'quad'])]
    for k in (1, 2, 3, 4):
        combos = list(combinations([c.name for c in contacts], k))[:20]
        task = Task(f'k{k}', contacts, [Situation('+'.join(c), c) for c in combos])
        w = random_wrenches(rng, task, EPS, 1)[0]
        results = interleaved({
            'sat': lambda t=task, w=w: t.classify(w, EPS),
            'paper': lambda t=task, w=w: t.classify(w, EPS, engine='paper'),
            'memo': lambda t=task, w=w: classify_one(t.domains, t.targets, w, EPS),
        }, calls)
        med = {name: float(np.median(v)) for name, v in results.items()}
        lines.append(f'| {k} | {fmt_time(med["sat"])} | {fmt_time(med["paper"])} | {fmt_time(med["memo"])} |')
    return lines


def section_derivation(quick: bool) -> list[str]:
    """What per_situation domains buy over the paper's per_contact ones, on physical wrenches."""
    from physical import Model
    import yaml

    from contact_state_estimator.tasks.taskfile import task_from_dict

    data = yaml.safe_load(CORNER.read_text())
    tasks = {mode: task_from_dict({**data, 'domains': mode}, mode) for mode in ('per_contact', 'per_situation')}
    model = Model(data)
    rng = np.random.default_rng(6)
    eps = np.array([0.0625, 0.0625, 0.000665])
    names = tasks['per_situation'].situation_names
    samples: list[tuple[str, np.ndarray]] = []
    unposed = []   # situations for which the sampler found no joint pose (seldom, and only in a quick run)
    for situation in tasks['per_situation'].situations:
        members = list(situation.contacts)
        attempts = 8 if quick else Level.pick(30, 80)
        poses = model.poses(members, rng, attempts=attempts) if members else [(0.0, np.zeros(2))]
        if not poses:
            unposed.append(situation.name)
            continue
        for k in range(4 if quick else Level.pick(30, 60)):
            theta, delta = poses[k % len(poses)]
            w = model.wrench(members, theta, delta, rng) if members else np.zeros(3)
            samples.append((situation.name, w + rng.uniform(-1, 1, 3) * eps))
    lines = ['## 6. Geometric derivation: per_contact (the paper) against per_situation', '',
             f'Corner task, {len(samples)} physical wrenches: joint poses inside the bounds found by the test '
             "suite's independent sampler (test/physical.py), forces in the actual cones, noise uniform within "
             'the Mini45 epsilon.' + (f' No joint pose found for {", ".join(unposed)}.' if unposed else ''), '',
             '| domains | true situation compatible | true among minimal | minimal is exactly the truth | '
             'mean compatible | mean minimal |', '|---|---|---|---|---|---|']
    for mode, task in tasks.items():
        flags = task.classify_batch(np.array([w for _, w in samples]), eps)
        minimal = task.minimal_flags(flags)
        truth = np.array([names.index(n) for n, _ in samples])
        rows = np.arange(len(samples))
        single = np.array([m.sum() == 1 and m[t] for m, t in zip(minimal, truth)])
        lines.append(f'| {mode} | {100 * flags[rows, truth].mean():.1f} % | {100 * minimal[rows, truth].mean():.1f} % | '
                     f'{100 * single.mean():.1f} % | {flags.sum(axis=1).mean():.2f} | {minimal.sum(axis=1).mean():.2f} |')
    return lines


def _tracking() -> Callable[[bool], list[str]]:
    from tracking_bench import section_tracking
    return section_tracking


def _payload() -> Callable[[bool], list[str]]:
    from payload_bench import section_payload
    return section_payload


#: The library sections, by the name ``--sections`` takes (each a function of ``quick``, made on demand).
SECTIONS: dict[str, Callable[[], Callable[[bool], list[str]]]] = {
    'single': lambda: section_single, 'batch': lambda: section_batch, 'scaling': lambda: section_scaling,
    'derivation': lambda: section_derivation, 'tracking': _tracking, 'payload': _payload}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='fewer calls (a smoke run, not for figures)')
    parser.add_argument('--long', action='store_true',
                        help='full counts, durations and repeats, and the soaks (RSS over 10 minutes, the parameter '
                             'storm): make bench-long')
    parser.add_argument('--sections', nargs='+', choices=list(SECTIONS), default=list(SECTIONS),
                        help='the library sections to run (default: all)')
    parser.add_argument('--no-node', action='store_true', help='skip the node benchmark')
    parser.add_argument('--node-duration', type=float, default=None,
                        help='seconds per node run (default 5, or 30 with --long)')
    parser.add_argument('--node-repeats', type=int, default=None, help='runs per node case (default 1, or 3 with --long)')
    from node_bench import CASES, LONG_CASES, Harness
    parser.add_argument('--node-cases', nargs='+', default=None, choices=CASES,
                        help='node cases (see benchmarks/node_bench.py; default all but the soaks, '
                             f'{", ".join(LONG_CASES)}, which --long adds)')
    parser.add_argument('--rss-seconds', type=float, default=600.0, help='seconds of the node RSS run (--long)')
    parser.add_argument('--output', type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    Level.long = args.long
    duration = args.node_duration if args.node_duration is not None else (30.0 if args.long else 5.0)
    repeats = args.node_repeats if args.node_repeats is not None else (3 if args.long else 1)
    cases = args.node_cases or [c for c in CASES if args.long or c not in LONG_CASES]
    if not args.long:   # short runs: the harness's waits too (no figure depends on them)
        Harness.warm_up_period, Harness.idle, Harness.settle = 0.03, 2.0, 0.3
    lines = ['# contact_state_estimator benchmark', '', *machine(),
             f'- run: {"make bench-long (--long)" if args.long else "make bench"}; node runs of {duration:g} s, '
             f'{repeats} a case', '']
    for name in args.sections:
        section = SECTIONS[name]()
        lines += section(args.quick) + ['']
        print(f'done: {section.__name__}', file=sys.stderr)
    if not args.no_node:
        from node_bench import section_node
        lines += section_node(duration, repeats=repeats, cases=tuple(cases), long=args.rss_seconds,
                              ab_rates=None if args.long else (1000.0,)) + ['']   # (the A/B cases at 1 kHz)
    text = '\n'.join(lines)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(text, encoding='utf-8')
    print(text)
    print(f'\nwritten to {args.output}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
