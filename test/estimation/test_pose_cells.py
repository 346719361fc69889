"""Cold configuration cells on the worker: the same answers as the synchronous test, the latest first."""

from __future__ import annotations

from pathlib import Path
import threading

import numpy as np
import pytest

from contact_state_estimator import load_task
from contact_state_estimator.estimation.fusion import UNSOLVED, Fusion, FusionSettings
from contact_state_estimator.estimation.pose_cells import CellSolver
from contact_state_estimator.tasks.configuration import ConfigurationTest, PlanarPose, PoseBounds, compatible_at

ROOT = Path(__file__).resolve().parents[2]
BOUNDS = PoseBounds(0.001, 0.01)


@pytest.fixture(scope='module', params=['block_in_corner', 'block_on_slope'])
def task(request):
    return load_task(ROOT / 'config' / 'tasks' / f'{request.param}.yaml')


def test_the_worker_answers_as_the_synchronous_test(task):
    rng = np.random.default_rng(8)
    situations = [s.contacts for s in task.situations]
    solved: list[tuple[PlanarPose, np.ndarray]] = []
    done = threading.Event()

    def on_solved(test, pose, flags, coarse):
        if not coarse and test.cell_of(pose) == test.cell_of(wanted[0]):
            solved.append((pose, flags))
            done.set()
    wanted = [PlanarPose(0.0, 0.0, 0.0)]
    solver = CellSolver(on_solved)
    try:
        test = ConfigurationTest(task.geometry, situations, BOUNDS)
        reference = ConfigurationTest(task.geometry, situations, BOUNDS)
        for _ in range(8):
            pose = PlanarPose(*rng.uniform(-0.02, 0.02, 2), float(rng.uniform(-0.05, 0.05)))
            if test.cached(pose) is not None:
                continue   # solved ahead already, as a neighbour
            wanted[0] = pose
            done.clear()
            flags, coarse = solver.look_up(test, pose)
            assert coarse and (flags is None or np.array_equal(flags, test.coarse.cached(pose)))
            assert done.wait(30.0)   # cold: asked of the worker, not solved here
            flags = solved[-1][1]
            assert np.array_equal(flags, reference.compatible(pose))   # the synchronous answer
            own, coarse = solver.look_up(test, pose)
            assert np.array_equal(own, flags) and not coarse         # and now a look-up
            # the coarse cell's answer is sound too: it holds the pose's own cell's
            assert not (flags & ~test.coarse.compatible(pose)).any()
            # the cell's answer allows what the exact test at the pose itself allows (it is conservative)
            exact = compatible_at(task.geometry, situations, pose, BOUNDS)
            assert not (exact & ~flags).any()
    finally:
        solver.stop()


def test_the_latest_request_goes_first_and_older_ones_are_dropped(task):
    test = ConfigurationTest(task.geometry, [s.contacts for s in task.situations], BOUNDS)
    order: list[PlanarPose] = []
    solver = CellSolver(lambda t, pose, flags, coarse: order.append(pose) if not coarse else None)
    try:
        poses = [PlanarPose(0.01 * k, 0.0, 0.0) for k in range(12)]
        for pose in poses:
            solver.request(test, pose)
        assert solver.wait_for(test, poses[-1], 60.0)
        # The worker caches a cell before it calls on_solved: wait for the call too (a CI run got here first).
        assert solver.wait_idle(60.0)
        assert order[0] == poses[-1] or test.cell_of(order[0]) == test.cell_of(poses[-1])   # the newest first
        assert solver.dropped >= len(poses) - 2 and test.cached(poses[1]) is None   # the older ones never
    finally:
        solver.stop()


def test_an_unsolved_cell_does_not_filter_a_superset_of_the_true_set(task):
    """Meanwhile the sample is fused with nothing: its fused set holds the configuration-compatible one."""
    fusion = Fusion(task, FusionSettings(bounds=BOUNDS))
    everything = np.ones(len(task.situations), dtype=bool)
    fusion.set_pose_flags(None, 1.0)
    fused, used, note, _, _ = fusion.update_one(everything, 1.01)
    assert not used and note.startswith(UNSOLVED)
    truth = fusion.configuration.compatible(PlanarPose(0.0, 0.0, 0.0))
    assert fused.all() and not (truth & ~fused).any()


def test_a_failing_solve_is_reported_and_the_worker_goes_on():
    errors: list[BaseException] = []

    class Broken:   # a test whose every solve fails
        coarse = property(lambda self: self)

        def cell_of(self, pose):
            return (0, 0, 0)

        def cached(self, pose):
            return None

        def compatible(self, pose):
            raise RuntimeError('no')

    solver = CellSolver(on_error=errors.append)
    try:
        solver.request(Broken(), PlanarPose(0.0, 0.0, 0.0))   # type: ignore[arg-type]
        assert solver.wait_idle(5.0) and len(errors) == 1
        solver.request(Broken(), PlanarPose(0.0, 0.0, 0.0))   # type: ignore[arg-type]
        assert solver.wait_idle(5.0) and len(errors) == 2
    finally:
        solver.stop()
    assert not solver._thread.is_alive()
