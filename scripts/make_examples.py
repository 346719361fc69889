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

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from contact_state_estimator.tasks.synthetic import labelled_samples  # noqa: E402
from contact_state_estimator.tasks.taskfile import load_task  # noqa: E402

TASK = ROOT / 'config' / 'tasks' / 'block_in_corner.yaml'
WRENCHES = ROOT / 'config' / 'examples' / 'block_in_corner_wrenches.csv'
#: The ATI Mini45 preset's epsilon (config/sensors/ati_mini45_si_145_5.yaml).
MINI45_EPS = (0.0625, 0.0625, 0.000665)
SEED = 2026


def example_wrenches() -> str:
    """Three noisy model wrenches per situation of the corner task, 10 ms apart, as CSV text."""
    task = load_task(TASK)
    rows = labelled_samples(np.random.default_rng(SEED), task, np.array(MINI45_EPS), 3)
    lines = ['t,fx,fy,tau,label']
    for i, (label, w) in enumerate(rows):
        lines.append(f'{i * 0.01:.2f},{w[0]:.6f},{w[1]:.6f},{w[2]:.6f},{label}')
    return '\n'.join(lines) + '\n'


def main(argv: list[str] | None = None) -> int:
    """Write (or with ``--check`` compare) every example file."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--check', action='store_true', help='compare with the shipped files, write nothing')
    args = parser.parse_args(argv)
    stale = []
    for path, text in ((WRENCHES, example_wrenches()),):
        if args.check:
            if not path.is_file() or path.read_text(encoding='utf-8') != text:
                stale.append(path)
        else:
            path.write_text(text, encoding='utf-8')
            print(f'wrote {path.relative_to(ROOT)}')
    for path in stale:
        print(f'stale: {path.relative_to(ROOT)} (run scripts/make_examples.py)', file=sys.stderr)
    return 1 if stale else 0


if __name__ == '__main__':
    sys.exit(main())
