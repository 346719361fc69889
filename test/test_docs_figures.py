"""docs/make_figures.py makes every picture the docs show, from the shipped files."""

from pathlib import Path
import re
import subprocess
import sys

import matplotlib.image
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.heavy(9)
def test_the_docs_figures_are_made_and_every_image_the_docs_show_exists(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / 'docs' / 'make_figures.py'), str(tmp_path)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    made = {p.name for p in tmp_path.glob('*.png')}
    assert made == {'block_in_corner_dual.png', 'sequence_timeline.png', 'sequence_sweep.png', 'payload_frames.png'}
    for name in made:
        height, width, _ = matplotlib.image.imread(tmp_path / name).shape
        assert width >= 600 and height >= 300
    shown = set()
    for doc in [ROOT / 'README.md', *(ROOT / 'docs').glob('*.md')]:
        shown |= set(re.findall(r'docs/images/([\w.-]+\.png)', doc.read_text()))
    assert shown <= made and all((ROOT / 'docs' / 'images' / name).is_file() for name in shown)
