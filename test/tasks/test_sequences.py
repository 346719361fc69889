"""The sequence generator: reproducible, physical (the truth is compatible), poses where the truth holds."""

from __future__ import annotations

from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from contact_state_estimator import TaskError, load_task
from contact_state_estimator.tasks.configuration import PlanarPose, compatible_at
from contact_state_estimator.tasks.sequences import CORNER_CHAINS, MINI45_EPS, SequenceGenerator, SequenceSettings

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope='module')
def generator():
    return SequenceGenerator(load_task(ROOT / 'config' / 'tasks' / 'block_in_corner.yaml'))


@pytest.mark.parametrize('chain', list(CORNER_CHAINS))
def test_every_sample_but_the_outliers_is_compatible_with_its_truth(generator, chain):
    seq = generator.generate(CORNER_CHAINS[chain], 7)
    flags = generator.task.classify_batch(seq.wrenches, np.asarray(MINI45_EPS))
    hit = flags[np.arange(len(seq.truth)), seq.truth]
    assert hit[~seq.outliers].all()
    assert 0 < seq.outliers.sum() < 0.01 * len(seq.truth)
    assert [name for _, _, name in seq.segments] == [name for name, _ in CORNER_CHAINS[chain]]
    assert np.all(np.diff(seq.stamps) > 0) and np.all(np.diff(seq.pose_stamps) > 0)


def test_reproducible_from_the_seed(generator):
    a, b = (generator.generate(CORNER_CHAINS['via_v1'], 3) for _ in range(2))
    np.testing.assert_array_equal(a.wrenches, b.wrenches)
    np.testing.assert_array_equal(a.poses, b.poses)
    c = generator.generate(CORNER_CHAINS['via_v1'], 4)
    assert not np.array_equal(a.wrenches, c.wrenches)


def test_segment_poses_are_compatible_with_the_true_situation(generator):
    """Measured poses (noise within the bound) always allow the true situation: configuration never excludes it."""
    settings = generator.settings
    seq = generator.generate(CORNER_CHAINS['via_wall'], 5)
    situations = [s.contacts for s in generator.task.situations]
    starts = np.array([a for a, _, _ in seq.segments])
    for k in range(0, len(seq.poses), 40):
        segment = np.searchsorted(starts, seq.pose_stamps[k] + 1e-12, side='right') - 1
        truth = generator.task.situation_names.index(seq.segments[segment][2])
        ok = compatible_at(generator.geometry, situations, PlanarPose(*seq.poses[k]), settings.pose_bounds)
        assert ok[truth], (k, seq.segments[segment][2])


def test_unknown_situations_and_explicit_tasks_are_refused(generator):
    with pytest.raises(TaskError, match="no situation 'flying'"):
        generator.generate([('flying', 0.1)], 1)
    with pytest.raises(TaskError, match='need a geometric task file'):
        SequenceGenerator(load_task(ROOT / 'config' / 'tasks' / 'block_in_corner_explicit.yaml'))


def test_settings_change_the_noise(generator):
    quiet = SequenceGenerator(generator.task, SequenceSettings(noise=0.0, outlier_rate=0.0))
    seq = quiet.generate([('free', 0.05)], 1)
    assert np.abs(seq.wrenches).max() == 0.0


def test_the_shipped_examples_are_what_the_script_makes():
    proc = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'make_examples.py'), '--check'],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
