"""The live picture's shapes: parts, contacts coloured by the minimal set, the force on its line of action."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from shapely.geometry import Point, Polygon

from contact_state_estimator import load_task
from contact_state_estimator.estimation.scene_view import ACTIVE, FORCE, INACTIVE, SceneView

ROOT = Path(__file__).resolve().parents[2]


def view(name='block_in_corner.yaml'):
    task = load_task(ROOT / 'config' / 'tasks' / name)
    return task, SceneView(task)


def flags(task, names):
    return [n in names for n in task.situation_names]


def test_parts_contacts_and_cones():
    task, v = view()
    shapes = v.shapes(flags(task, ['bottom_on_floor']), None)
    parts = [s for s in shapes if s.name == 'parts']
    assert sorted(s.key for s in parts) == ['floor', 'moving', 'step']
    contacts = {s.key: s for s in shapes if s.name == 'contacts'}
    assert set(contacts) == {c.name for c in task.contacts}
    assert contacts['v1_floor'].colour == ACTIVE and contacts['v2_floor'].colour == ACTIVE
    assert contacts['v1_wall'].colour == INACTIVE and contacts['t_left'].colour == INACTIVE
    cones = [s for s in shapes if s.name == 'cones']
    assert all(s.kind == 'line_list' and len(s.points) == 6 for s in cones)
    assert not [s for s in shapes if s.name == 'force']


def test_the_force_arrow_ends_on_its_line_of_action_at_the_part():
    task, v = view()
    wrench = (0.5, 4.0, 0.16)
    (arrow,) = [s for s in v.shapes(flags(task, []), wrench) if s.name == 'force']
    tail, head = arrow.points
    assert arrow.colour == FORCE and arrow.kind == 'arrow'
    f = np.array(wrench[:2])
    assert abs(head[0] * f[1] - head[1] * f[0] - wrench[2]) < 1e-12   # head on the line of action
    assert np.allclose(head - tail, 0.01 * f)                          # pointing along the force
    assert Polygon(task.geometry.scene.moving).exterior.distance(Point(head)) < 1e-9


def test_explicit_task_without_parts_and_no_force():
    task, v = view('block_in_corner_explicit.yaml')
    shapes = v.shapes(flags(task, ['seated']), (0.0, 0.0, 0.0))
    assert not [s for s in shapes if s.name == 'parts']
    assert all(s.colour == ACTIVE for s in shapes if s.name == 'contacts')   # seated has all four
    assert not [s for s in shapes if s.name == 'force']                        # zero force: no arrow
    (arrow,) = [s for s in v.shapes(flags(task, []), (0.0, 2.0, 0.08)) if s.name == 'force']
    assert np.allclose(arrow.points[1], [0.04, 0.0])   # no outline: the point of the line nearest O
