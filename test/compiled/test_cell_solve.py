"""The compiled configuration test of a pose cell: the same answers as the numpy solver, on every task and bound.

:func:`contact_state_estimator.compiled.cell_solve.clear_pose_exists` takes the numpy
solver's steps in one loop; the numpy solver (``use_compiled=False``) is the reference.
The poses are drawn where the answers are mixed (the parts touching or nearly), with
bounds from zero orientation (a single angle) to wide turns, on the shipped tasks and on
two awkward scenes: a triangle turning 0.3 rad against a wall (lines that turn parallel
within the bounds), and a tool tip 0.52 m from the rotation centre.
"""

from __future__ import annotations

import functools
from pathlib import Path
import zlib

import numpy as np
import pytest

from contact_state_estimator import compiled, load_task
from contact_state_estimator.compiled import cell_solve
from contact_state_estimator.tasks import configuration
from contact_state_estimator.tasks.configuration import PlanarPose, PoseBounds, compatible_at, out_of_reach, scene_at
from contact_state_estimator.tasks.enumeration import feasible_situations, reachable_contacts
from contact_state_estimator.tasks.feasibility import Scene, Uncertainty
from contact_state_estimator.tasks.geometric import parse_scene
from contact_state_estimator.tasks.taskfile import task_from_dict
from contact_state_estimator.tasks.validation import Where

ROOT = Path(__file__).resolve().parents[2]

AWKWARD = {
    'triangle_on_wall': {
        'task': 'triangle_on_wall',
        'moving': {'polygon': [[0.0, -0.02], [0.04, 0.0], [0.0, 0.02]]},
        'static': {'wall': {'polygon': [[-0.05, -0.06], [0.0, -0.06], [0.0, 0.06], [-0.05, 0.06]]}},
        'uncertainty': {'position': 0.002, 'orientation': 0.3}, 'friction': 0.4},
    'far_tool_tip': {
        'task': 'far_tool_tip',
        'moving': {'polygon': [[0.5, -0.005], [0.52, 0.0], [0.5, 0.005]]},
        'static': {'plate': {'polygon': [[0.52, -0.005], [0.6, -0.005], [0.6, 0.05], [0.52, 0.05]]},
                   'floor': {'polygon': [[0.45, -0.05], [0.6, -0.05], [0.6, -0.005], [0.45, -0.005]]}},
        'uncertainty': {'position': 0.001, 'orientation': 0.005, 'centre': [0.0, 0.0]}, 'friction': 0.3},
}


@functools.cache
def task(name: str):
    if name not in AWKWARD:
        return load_task(ROOT / 'config' / 'tasks' / f'{name}.yaml')
    data = AWKWARD[name]
    _, scene = parse_scene(data, Where(name))
    contacts, solver = reachable_contacts(scene)
    names = [c.name for c in contacts]
    data = {**data, 'basic_contacts': {c.name: {'vertex': list(c.vertex), 'edge': list(c.edge)} for c in contacts},
            'situations': {'+'.join(s) or 'free': list(s) for s in feasible_situations(solver, names, 3)}}
    return task_from_dict(data, name)


#: (task, pose spread in m and rad about the drawn pose, the bounds' position and orientation)
CASES = [('block_in_corner', 0.003, 0.03, 0.001, 0.01), ('block_in_corner', 0.002, 0.02, 0.0017, 0.0),
         ('block_in_corner', 0.01, 0.1, 0.004, 0.08), ('peg_in_hole', 0.003, 0.03, 0.0017, 0.015),
         ('peg_in_hole', 0.001, 0.01, 0.0005, 0.0), ('block_on_slope', 0.003, 0.03, 0.0017, 0.015),
         ('triangle_on_wall', 0.004, 0.3, 0.002, 0.3), ('far_tool_tip', 0.002, 0.005, 0.001, 0.005)]


@pytest.mark.heavy(15)
@pytest.mark.parametrize('name, spread, turn, position, orientation', CASES)
def test_the_compiled_cell_answers_as_the_numpy_solver(name, spread, turn, position, orientation):
    pytest.importorskip('numba')
    assert compiled.cell_loop() is not None
    t = task(name)
    situations = [s.contacts for s in t.situations]
    rng = np.random.default_rng(zlib.crc32(f'{name}:{spread}:{orientation}'.encode()))
    bounds = PoseBounds(position, orientation)
    mixed = 0
    for _ in range(30):
        pose = PlanarPose(*rng.uniform(-spread, spread, 2), float(rng.uniform(-turn, turn)))
        fast = compatible_at(t.geometry, situations, pose, bounds)
        slow = compatible_at(t.geometry, situations, pose, bounds, use_compiled=False)
        assert fast.tolist() == slow.tolist(), (pose, [t.situation_names[j] for j in np.flatnonzero(fast != slow)])
        mixed += 1 < fast.sum() < len(situations)
    assert mixed >= 5   # the poses were where contacts can hold, not only far from everything


@pytest.mark.parametrize('name', ['block_in_corner', 'triangle_on_wall'])
def test_the_loop_uncompiled_gives_the_same_answers(name):
    """The source itself (what numba compiles), run by the interpreter, against the numpy solver."""
    t = task(name)
    situations = [s.contacts for s in t.situations]
    rng = np.random.default_rng(4)
    bounds = PoseBounds(0.0017, 0.015 if name == 'block_in_corner' else 0.3)
    for _ in range(3):
        pose = PlanarPose(*rng.uniform(-0.002, 0.002, 2), float(rng.uniform(-0.02, 0.02)))
        scene, contacts = scene_at(t.geometry, pose, bounds)
        plain = configuration._compiled_answer(cell_solve.clear_pose_exists, scene, contacts,
                                               out_of_reach(scene, contacts), situations)
        assert plain is not None
        assert plain.tolist() == compatible_at(t.geometry, situations, pose, bounds, use_compiled=False).tolist()


def test_a_concave_part_is_left_to_the_numpy_solver():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    ell = np.array([[2.0, 0.0], [4.0, 0.0], [4.0, 1.0], [3.0, 1.0], [3.0, 2.0], [2.0, 2.0]])
    scene = Scene(square, {'ell': ell, 'box': square + 5.0}, {'': Uncertainty(), 'own': Uncertainty()},
                  {'ell': '', 'box': 'own'})
    assert scene.convex_arrays('') is None
    clip, parts, start = scene.convex_arrays('own')
    assert parts.tolist() == (square + 5.0).tolist() and start.tolist() == [0, 4]
    assert clip.tolist() == square.tolist()   # already counter-clockwise
    moved = scene.rigidly_moved({'ell': ell + 1.0, 'box': square}, {'': Uncertainty(0.1), 'own': Uncertainty()})
    assert moved.convex_arrays('') is None and moved.groups[''].position == 0.1
