"""The benchmark script runs and writes its table (a smoke run: no timings are asserted).

Each section runs on its own (``--sections``), so that the sections spread over the test workers.
"""

from pathlib import Path
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'benchmarks'))

import bench  # noqa: E402

#: What each section's table must hold.
EXPECTED = {
    'single': ('## 1. One sample', '| corner, 16 situations: separating_axis |', 'LP (scipy linprog per situation)',
               'naive shapely'),
    'batch': ('## 2. Batch',),
    'scaling': ('## 3. Scaling',),
    'derivation': ('## 6. Geometric derivation', '| per_situation |'),
    'tracking': ('## 7. The current situation', '| filter |', '| rule |', '### Cost of one tracker step'),
    'payload': ('## 8. Payload compensation', '| ±0.3 rad, 6 pushes, seed 0 |', 'free, compensated',
                '`Payload.reading`'),
}


@pytest.mark.parametrize('section', sorted(EXPECTED))
def test_quick_benchmark_writes_a_table(tmp_path, capsys, section):
    out = tmp_path / 'latest.md'
    assert bench.main(['--quick', '--no-node', '--sections', section, '--output', str(out)]) == 0
    text = out.read_text()
    assert text.startswith('# contact_state_estimator benchmark')
    assert '- machine: ' in text and 'cores' in text and 'Python' in text
    for expected in EXPECTED[section]:
        assert expected in text
    assert text in capsys.readouterr().out


def test_every_section_is_expected():
    assert sorted(bench.SECTIONS) == sorted(EXPECTED)
