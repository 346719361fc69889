"""Shipped sensor presets and params files are accepted by a real node."""

from pathlib import Path

import pytest
from ros_helpers import close_context, new_context

from contact_state_estimator.ros.node import ContactStateEstimatorNode

ROOT = Path(__file__).resolve().parents[2]
TASK = ROOT / 'config' / 'tasks' / 'block_in_corner.yaml'
PRESETS = sorted((ROOT / 'config' / 'sensors').glob('*.yaml'))
EXPECTED = {
    'ati_mini45_si_145_5.yaml': (1 / 16, 1 / 16, 0.000665),
    'ati_nano17_si_12_0_12.yaml': (1 / 320, 1 / 320, 1 / 64000),
    'robotiq_ft300.yaml': (0.01, 0.01, 0.001),
}


@pytest.fixture(scope='module')
def context():
    """One context for the file: nodes come and go, the DDS participant stays."""
    ctx = new_context()
    yield ctx
    close_context(ctx)


def start_with(context, *files: Path, task: str | None = str(TASK)) -> ContactStateEstimatorNode:
    args = ['--ros-args'] + (['-p', f'task_file:={task}'] if task else [])
    for f in files:
        args += ['--params-file', str(f)]
    return ContactStateEstimatorNode(context=context, cli_args=args)


def test_there_is_a_preset_for_each_listed_sensor():
    assert {p.name for p in PRESETS} == set(EXPECTED)


@pytest.mark.parametrize('preset', PRESETS, ids=lambda p: p.name)
def test_preset_is_accepted_and_documents_itself(context, preset):
    text = preset.read_text()
    assert 'Source:' in text and 'noise' in text and 'drift' in text
    node = start_with(context, preset)
    try:
        assert node.config.eps == pytest.approx(EXPECTED[preset.name])
    finally:
        node.destroy_node()


def test_example_params_file_combines_task_and_sensor(context, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)   # task_file is relative: found in the installed/source config
    node = start_with(context, ROOT / 'config' / 'params' / 'block_in_corner_mini45.yaml', task=None)
    try:
        assert node.config.task.name == 'block_in_corner'
        assert node.config.eps == pytest.approx((0.0625, 0.0625, 0.000665))
    finally:
        node.destroy_node()
