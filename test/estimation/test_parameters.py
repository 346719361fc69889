"""The parameter table and its validators."""

from array import array
import math

import numpy as np
import pytest

from contact_state_estimator.estimation.parameters import DEFAULTS, PARAMETERS, help_table, validate_value


def test_every_default_is_valid():
    for spec in PARAMETERS:
        assert validate_value(spec.name, spec.default) == '', spec.name


@pytest.mark.parametrize(('name', 'value'), [
    ('sensor_pose', [0, 0, 0]), ('sensor_pose', (0.0, 0.5, -1)), ('sensor_pose', array('d', [0.0, 0.0, 0.1])),
    ('sensor_pose', np.array([1.0, 2.0, 3.0])), ('epsilon.fx', 1), ('epsilon.tau', 1e-9),
    ('reaction_sign', -1), ('plane', 'zx'), ('bias.force', [1e5, -1e5, 0]), ('output.mode', 'on_change'),
    ('tare.samples', 1), ('task_file', ''), ('frame_id', 'tool0'),
])
def test_accepted(name, value):
    assert validate_value(name, value) == ''


@pytest.mark.parametrize(('name', 'value', 'reason'), [
    ('sensor_pose', [0, 0], 'sensor_pose must be a list of 3 numbers, got [0, 0]'),
    ('sensor_pose', array('d', [0.0, math.nan, 0.0]), 'sensor_pose[1] must be finite'),
    ('sensor_pose', 'abc', 'sensor_pose must be a list of 3 numbers'),
    ('sensor_pose', [0, True, 0], 'must be a list of 3 numbers'),
    ('sensor_pose', [0, 0, 1e9], 'sensor_pose[2] must be <= 1000'),
    ('epsilon.fx', 0.0, 'epsilon.fx must be > 0'),
    ('epsilon.fx', -1, 'epsilon.fx must be > 0'),
    ('epsilon.fy', 1e7, 'epsilon.fy must be <= 1e+06'),
    ('epsilon.tau', True, 'epsilon.tau must be a number'),
    ('epsilon.tau', math.nan, 'epsilon.tau must be finite'),
    ('reaction_sign', 0, 'reaction_sign must be one of 1, -1, got 0'),
    ('reaction_sign', True, 'reaction_sign must be one of 1, -1'),
    ('reaction_sign', 1.0, 'reaction_sign must be one of 1, -1'),
    ('plane', 'xz', 'plane must be one of xy, yz, zx'),
    ('task_file', 3, 'task_file must be a string'),
    ('tare.samples', 2.5, 'tare.samples must be an integer'),
    ('tare.samples', 0, 'tare.samples must be >= 1'),
    ('output.max_period', 0.0, 'output.max_period must be > 0'),
])
def test_refused_with_the_reason(name, value, reason):
    assert reason in validate_value(name, value)


def test_unknown_names_are_not_ours():
    assert validate_value('use_sim_time', 'anything') == ''


def test_help_lists_every_parameter_with_its_default_and_constraints():
    text = help_table()
    for spec in PARAMETERS:
        assert f'  {spec.name} (default' in text
    assert 'Constraints: one of xy, yz, zx.' in text
    assert 'read-only after start' in text
    assert set(DEFAULTS) == {p.name for p in PARAMETERS}
