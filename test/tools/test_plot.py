"""``contact_state_plot`` runs headless and draws the expected panels."""

from pathlib import Path

import matplotlib.image
import pytest

from contact_state_estimator.tasks.taskfile import load_task
from contact_state_estimator.tools.plot import main, render

ROOT = Path(__file__).resolve().parents[2]
GEOMETRIC = str(ROOT / 'config' / 'tasks' / 'block_in_corner.yaml')
EXPLICIT = str(ROOT / 'config' / 'tasks' / 'block_in_corner_explicit.yaml')


def test_geometric_task_has_parts_panel_and_two_sheets_per_situation(tmp_path):
    out = tmp_path / 'all.png'
    assert render(GEOMETRIC, str(out)) == 1 + 2 * len(load_task(GEOMETRIC).situations)
    height, width, _ = matplotlib.image.imread(out).shape
    assert width > 800 and height > 2000


def test_explicit_task_has_no_parts_panel(tmp_path):
    assert render(EXPLICIT, str(tmp_path / 'e.png'), names=['seated']) == 2


def test_wrench_and_subset_through_main(tmp_path, capsys):
    out = tmp_path / 'w.png'
    assert main([GEOMETRIC, '--wrench', '0.5', '4', '0.16', '--epsilon', '0.0625', '0.0625', '0.0007',
                 '--situations', 'bottom_on_floor', 'seated', '-o', str(out)]) == 0
    assert '(5 panels)' in capsys.readouterr().out
    assert out.stat().st_size > 10_000


def test_box_containing_the_origin(tmp_path):
    assert render(EXPLICIT, str(tmp_path / 'z.png'), [0, 0, 0], [0.1, 0.1, 0.1], ['free']) == 2


def test_errors(tmp_path, capsys):
    assert main([GEOMETRIC, '--situations', 'flying', '-o', str(tmp_path / 'x.png')]) == 2
    assert "unknown ['flying']" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main([GEOMETRIC, '--wrench', '1', '2', '3', '-o', str(tmp_path / 'x.png')])
