"""The benchmark script runs and writes its table (a smoke run: no timings are asserted)."""

from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'benchmarks'))

import bench  # noqa: E402


def test_quick_benchmark_writes_a_table(tmp_path, capsys):
    out = tmp_path / 'latest.md'
    assert bench.main(['--quick', '--no-node', '--output', str(out)]) == 0
    text = out.read_text()
    assert text.startswith('# contact_state_estimator benchmark')
    assert '- machine: ' in text and 'cores' in text and 'Python' in text
    for heading in ('## 1. One sample', '## 2. Batch', '## 3. Scaling'):
        assert heading in text
    assert '| corner, 16 situations: separating_axis |' in text
    assert '## 6. Geometric derivation' in text and '| per_situation |' in text
    assert '## 7. The current situation' in text and '| fused filter |' in text
    assert 'LP (scipy linprog per situation)' in text and 'naive shapely' in text
    assert text in capsys.readouterr().out
