"""Regenerate the pictures in docs/images (``.venv/bin/python docs/make_figures.py [OUT_DIR]``).

- ``block_in_corner_dual.png``: ``contact_state_plot`` of four corner situations and one wrench;
- ``sequence_timeline.png``: the replay timeline of the shipped labelled recording, with poses;
- ``sequence_sweep.png``: ``contact_state_tune sweep`` of the same recording against its labels.
"""

from __future__ import annotations

from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parents[1]
TASK = ROOT / 'config' / 'tasks' / 'block_in_corner.yaml'
PARAMS = ROOT / 'config' / 'params' / 'block_in_corner_mini45.yaml'
SEQUENCE = ROOT / 'config' / 'examples' / 'block_in_corner_sequence'
LABELS = ROOT / 'config' / 'examples' / 'block_in_corner_sequence_labels.csv'


def main(out: Path) -> int:
    """Write the three pictures into ``out``; return the tools' combined exit code."""
    from contact_state_estimator.tools import replay, tune
    from contact_state_estimator.tools.plot import render

    out.mkdir(parents=True, exist_ok=True)
    render(str(TASK), str(out / 'block_in_corner_dual.png'), [0.5, 4.0, 0.16], [0.0625, 0.0625, 0.000665],
           ['v2_on_floor', 'bottom_on_floor', 'seated', 'left_edge_on_step_top'])
    common = ['--params-file', str(PARAMS), '--task', str(TASK), '--topic', '/wrench']
    code = replay.main([str(SEQUENCE), *common, '--pose-topic', '/pose', '--no-progress',
                        '--plot', str(out / 'sequence_timeline.png')])
    code |= tune.main(['sweep', str(SEQUENCE), str(LABELS), *common, '--plot', str(out / 'sequence_sweep.png')])
    return code


if __name__ == '__main__':
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / 'docs' / 'images'))
