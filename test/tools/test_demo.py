"""``contact_state_demo`` runs the node process and feeds it a stream."""

from pathlib import Path
import sys

import pytest

from contact_state_estimator.tools.demo import main

pytestmark = pytest.mark.skipif(not (Path(sys.executable).parent / 'contact_state_estimator').exists(),
                                reason='console script not installed in this Python')


def test_demo_feeds_the_node_and_reports(capsys):
    assert main(['--per-situation', '1', '--rate', '100']) == 0
    out = capsys.readouterr().out
    assert 'summary: 16 sent, 16 received; true situation compatible in 16/16, minimal in ' in out
    assert 'the only minimal one in' in out and 'mean sizes: compatible' in out
    assert 'node exited with code 0' in out
    assert out.count(' ok   minimal:') == 16
